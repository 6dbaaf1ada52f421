"""Swing-up of example-robot-data's double pendulum with kneewalker's collocation core.

The same pieces that plan the walker's gait, used on another Pinocchio model:
:class:`kneewalker.planning.SymbolicModel` transcribes the model's RNEA into CasADi,
:func:`kneewalker.planning.transcribe` builds Hermite-Simpson defects of the implicit
dynamics ``RNEA(q, v, a) = B u``, and IPOPT minimizes the integral of u^2.
Both joints are actuated here (``--acrobot`` actuates the second one only).

Run: ``python examples/pendulum_swingup.py [--duration 2.0] [--segments 40] [--acrobot]``.
"""

from __future__ import annotations

import argparse
import importlib.metadata as md
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin

from kneewalker.planning import SymbolicModel, transcribe


def double_pendulum() -> pin.Model:
    """example-robot-data's double pendulum (two revolute joints about x)."""
    robots = Path(md.distribution("example-robot-data").locate_file("cmeel.prefix/share/example-robot-data/robots"))
    return pin.buildModelFromUrdf(str(robots / "double_pendulum_description/urdf/double_pendulum.urdf"))


@dataclass
class SwingUp:
    """Result: node times (s), q, v, a (rad, rad/s, rad/s^2), u (N m), solver status and iterations."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    u: np.ndarray
    status: str
    iterations: int
    target: np.ndarray


def swing_up(model: pin.Model, *, duration: float = 2.0, segments: int = 40, torque_limit: float = 5.0,
             acrobot: bool = False) -> SwingUp:
    """From hanging at rest to upright at rest in ``duration`` seconds with |u| <= torque_limit."""
    sym = SymbolicModel(model)
    data = model.createData()
    candidates = [np.zeros(2), np.array([np.pi, 0.0])]
    heights = [pin.computePotentialEnergy(model, data, c) for c in candidates]
    start, target = (candidates[0], candidates[1]) if heights[1] > heights[0] else (candidates[1], candidates[0])
    B = np.array([[0.0], [1.0]]) if acrobot else np.eye(2)
    nu = B.shape[1]
    q, v, a, u = ca.SX.sym("q", 2), ca.SX.sym("v", 2), ca.SX.sym("a", 2), ca.SX.sym("u", nu)
    residual = ca.Function("residual", [q, v, a, u], [sym.rnea(q, v, a) - ca.DM(B) @ u])
    col = transcribe(2, nu, segments, duration, "hermite-simpson", residual)
    g = [col.defects, col.q[0] - start, col.v[0], col.q[-1] - target, col.v[-1]]
    problem = {"x": col.x, "f": col.quadrature([ca.sumsqr(ui) for ui in col.u]), "g": ca.vertcat(*g)}
    n = col.x.shape[0]
    lbx, ubx = np.full(n, -np.inf), np.full(n, np.inf)
    for rows in col.index["u"]:
        lbx[rows], ubx[rows] = -torque_limit, torque_limit
    s = col.times / duration
    guess_q = start + np.outer(0.5 - 0.5 * np.cos(np.pi * s), target - start)
    guess_v = np.outer(0.5 * np.pi / duration * np.sin(np.pi * s), target - start)
    guess_a = np.outer(0.5 * (np.pi / duration) ** 2 * np.cos(np.pi * s), target - start)
    x0 = col.pack(col.times, guess_q, guess_v, guess_a, np.zeros((len(s), nu)))
    solver = ca.nlpsol("swingup", "ipopt", problem, {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"})
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
    nodes = col.unpack(np.array(sol["x"]).ravel())
    stats = solver.stats()
    return SwingUp(nodes["t"], nodes["q"], nodes["v"], nodes["a"], nodes["u"], stats["return_status"],
                   stats["iter_count"], target)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="s")
    parser.add_argument("--segments", type=int, default=40)
    parser.add_argument("--torque-limit", type=float, default=5.0, help="N m")
    parser.add_argument("--acrobot", action="store_true", help="actuate the second joint only")
    args = parser.parse_args()
    model = double_pendulum()
    result = swing_up(model, duration=args.duration, segments=args.segments, torque_limit=args.torque_limit,
                      acrobot=args.acrobot)
    data = model.createData()
    worst = max(np.abs(pin.rnea(model, data, q, v, a) - (u if not args.acrobot else np.array([0.0, u[0]]))).max()
                for q, v, a, u in zip(result.q, result.v, result.a, result.u, strict=True))
    print(f"IPOPT: {result.status} after {result.iterations} iterations")
    print(f"final q = {np.round(result.q[-1], 6)} rad (target {np.round(result.target, 6)}), "
          f"peak |u| = {np.abs(result.u).max():.3f} N m")
    print(f"largest |RNEA(q, v, a) - B u| over the nodes, by Pinocchio: {worst:.2e} N m")


if __name__ == "__main__":
    main()
