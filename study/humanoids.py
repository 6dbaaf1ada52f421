"""Real bodies walking the paper's gait: humanoids and a human reduced to the walker, planned and tracked.

For each robot (example-robot-data's ``human``, ``talos``, ``g1``, ``romeo``, ``icub``, or any humanoid URDF),
:func:`humanoid_walk` reduces it to the planar walker (:func:`kneewalker.walker.humanoid.reduce_humanoid`), plans
its gait with the default gait's options scaled to its legs (:meth:`kneewalker.planning.GaitOptions.similar`),
walks 4 steps with CTM and SMC (no limits), then with the torque QP held to the robot's own hip, knee and ankle
effort limits, and sets each controller's peak torques against those limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kneewalker.planning import optimize_gait
from kneewalker.planning.gait_nlp import GaitOptions
from kneewalker.study.scenarios import make_controller
from kneewalker.walker import Biped, Simulator
from kneewalker.walker.humanoid import ReducedBody, reduce_humanoid

#: The robots of the docs' table, by example-robot-data name.
HUMANOIDS = ("human", "talos", "g1", "romeo", "icub")


@dataclass(frozen=True)
class ControllerWalk:
    """One controller's walk of a reduced body.

    Attributes:
        controller: "ctm", "smc" or "qp" (the QP within the robot's effort limits).
        steps: steps completed of those asked; failure: why it stopped, or None.
        max_abs_error: rad, the largest tracking error.
        peak_torques: N m, (ankle, stance knee, hip, swing knee).
        within_limits: whether every peak is within the robot's effort limit of that joint.
    """

    controller: str
    steps: int
    failure: str | None
    max_abs_error: float
    peak_torques: tuple[float, float, float, float]
    within_limits: bool


@dataclass(frozen=True)
class HumanoidWalk:
    """A robot reduced to the walker, its gait and the walks of CTM, SMC and the limited QP.

    Attributes:
        robot: its name (or its URDF's stem); body: the reduction; urdf: the walker URDF written.
        step_length, step_time: m and s, the scaled defaults its gait was planned with.
        gait_peaks: N m, the plan's peak torques per joint.
        walks: CTM's, SMC's and the QP's, in that order.
    """

    robot: str
    body: ReducedBody
    urdf: Path
    step_length: float
    step_time: float
    gait_peaks: tuple[float, float, float, float]
    walks: tuple[ControllerWalk, ...]


def humanoid_walk(urdf: str | Path, output: str | Path, *, name: str | None = None, steps: int = 4,
                  joints: tuple[str, str, str] | None = None, foot_radius: float | None = None) -> HumanoidWalk:
    """Reduce the humanoid of ``urdf`` to the walker (written to ``output``), plan its gait and walk it.

    Raises:
        URDFError: a model without recognisable legs.
        GaitOptimizationError: IPOPT found no gait for the reduced body.
    """
    body = reduce_humanoid(urdf, joints=joints, foot_radius=foot_radius)
    path = body.write_urdf(output)
    biped = Biped.from_urdf(path)
    options = GaitOptions.similar(biped)
    gait = optimize_gait(biped, options)
    limits = np.array(body.torque_limits)
    walks = []
    for kind in ("ctm", "smc", "qp"):
        bounded = limits if kind == "qp" else None
        result = Simulator(biped, make_controller(kind, biped, gait, torque_limits=bounded),
                           torque_limits=bounded).run(steps)
        metrics = result.metrics()
        peaks = tuple(float(x) for x in metrics.max_abs_torque)
        walks.append(ControllerWalk(kind, result.steps_completed, None if result.failure is None else
                                    result.failure.reason, float(max(metrics.max_abs_error)), peaks,
                                    bool(np.all(np.asarray(peaks) <= limits * (1 + 1e-9)))))
    return HumanoidWalk(name or Path(urdf).stem, body, path, options.step_length, options.step_time,
                        tuple(float(x) for x in np.abs(gait.grid_T).max(axis=0)), tuple(walks))


def humanoid_table(walks: list[HumanoidWalk]) -> str:
    """The walks as a markdown table: each robot's body, its limits, and each controller's walk and peaks."""
    rows = ["| robot | mass kg | leg m (thigh + shank) | HAT kg | foot R m | effort limits N m (ankle, knee, hip) | "
            "gait | controller | steps | largest error rad | peak torques N m (ankle, st. knee, hip, sw. knee) | "
            "within limits |", "|" + "---|" * 12]
    for w in walks:
        b = w.body
        ankle, knee, hip, _ = b.torque_limits
        first = True
        for walk in w.walks:
            head = (f"| {w.robot} | {b.total_mass:.1f} | {b.leg_length:.3f} ({b.thigh.length:.3f} + "
                    f"{b.shank.length:.3f}) | {b.hip_mass:.1f} | {b.foot_radius:.3f} | {_limit(ankle)}, "
                    f"{_limit(knee)}, {_limit(hip)} | {w.step_length:.3f} m in {w.step_time:.3f} s |") if first \
                else "| | | | | | | |"
            first = False
            label = {"ctm": "CTM", "smc": "SMC", "qp": "QP within the limits"}[walk.controller]
            peaks = ", ".join(f"{p:.0f}" for p in walk.peak_torques)
            rows.append(f"{head} {label} | {walk.steps} | {walk.max_abs_error:.1e} | {peaks} | "
                        f"{'yes' if walk.within_limits else 'no'} |")
    return "\n".join(rows)


def _limit(x: float) -> str:
    return "none" if not math.isfinite(x) else f"{x:g}"
