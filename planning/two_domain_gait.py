"""A planned step over two contact domains (double support, then single support): its record and its checks.

The record holds each domain's collocation nodes (relative coordinates, SI units, times from the step's start),
the strike that ends the step and the planner's report; every check recomputes from them with the numeric walker
(Pinocchio): each segment replayed in its own domain, the step closed through the numeric strike into double
support, the trailing foot kept on the ground.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from kneewalker.planning.collocation import METHODS, Method
from kneewalker.planning.gait import REPLAY_SUBSTEPS, Gait, SolverReport, hermite_interpolate
from kneewalker.walker import Biped, coordinates
from kneewalker.walker.domains import (
    DOUBLE_SUPPORT,
    LIFTOFF_MARGIN,
    ROLLING,
    ContactDomain,
    DoubleSupport,
    domain_class,
)
from kneewalker.walker.errors import DataFileError
from kneewalker.walker.files import check_format, read_json, write_text_atomic
from kneewalker.walker.rk4 import rk4_step_in_time

FORMAT = "kneewalker-two-domain-gait"
VERSION = 1


@dataclass(frozen=True)
class DomainNodes:
    """One domain's collocation nodes of a planned step.

    Attributes:
        domain: the registered domain (:data:`kneewalker.walker.domains.graph.DOMAINS`): "double support" or "rolling".
        t: (n,) s from the step's start.
        q, v, a: (n, 4) relative coordinates, rad, rad/s, rad/s^2.
        torque: (n, 4) N m, or (n, 5) in double support (the fifth the trailing foot's ankle: the push-off).
        forces: (n, 2) (F_t, F_n) on the stance foot, N; (n, 4) in double support, then the trailing foot's.
    """

    domain: str
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    torque: np.ndarray
    forces: np.ndarray

    @property
    def duration(self) -> float:
        """s."""
        return float(self.t[-1] - self.t[0])

    def torque_integral(self) -> float:
        """The integral of the squared torques over the domain, N^2 m^2 s (the trapezoid rule on the nodes, as
        :func:`kneewalker.planning.human.torque_effort` on a one-domain gait's grid)."""
        return float(np.trapezoid(np.sum(self.torque**2, axis=1), self.t))

    def to_dict(self) -> dict[str, Any]:
        """The nodes as JSON-ready lists."""
        return {"domain": self.domain, **{k: getattr(self, k).tolist() for k in ("t", "q", "v", "a", "torque",
                                                                                 "forces")}}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DomainNodes:
        """Nodes from :meth:`to_dict`'s dictionary."""
        domain = domain_class(str(data["domain"]))
        arrays = {k: np.asarray(data[k], dtype=float) for k in ("t", "q", "v", "a", "torque", "forces")}
        n = arrays["t"].shape[0]
        torques = 5 if domain is DoubleSupport else 4
        shapes = {"t": (n,), "q": (n, 4), "v": (n, 4), "a": (n, 4), "torque": (n, torques),
                  "forces": (n, 2 * len(domain.feet))}
        for key, shape in shapes.items():
            if arrays[key].shape != shape or not np.all(np.isfinite(arrays[key])):
                raise ValueError(f"{domain.name} '{key}' must be {shape} finite numbers, got {arrays[key].shape}")
        return cls(domain.name, **arrays)


@dataclass(frozen=True)
class TwoDomainChecks:
    """What the numeric walker says of a two-domain step.

    Attributes:
        replay_error_double, replay_error_single: rad, the largest |q| miss at a knot of a segment replayed in its
            domain under the collocation's torque interpolation (RK4 on Pinocchio; :func:`replay_error`).
        periodicity_error: the largest miss of the double support's start by the numeric strike into double
            support at the step's end (rad, rad/s).
        trailing_height, trailing_speed: m and m/s, the largest height of the trailing foot and speed of its
            contact point at the double support's nodes (0 for a foot that rolls on the ground).
        min_trailing_force, min_stance_force: N, the smallest normal forces (>= 0: the feet are pushed).
        max_friction_ratio: the largest ``|F_t| / F_n`` at a node of either foot or in the new stance foot's strike
            impulse (a foot unloaded to within :data:`UNLOADED` N needs none; inf where it would need a pull).
        strike_separation: m/s, how fast a single-support strike would lift the trailing foot at the step's end
            (it stays on the ground below :data:`kneewalker.walker.domains.double_support.SEPARATION_SPEED`).
    """

    replay_error_double: float
    replay_error_single: float
    periodicity_error: float
    trailing_height: float
    trailing_speed: float
    min_trailing_force: float
    min_stance_force: float
    max_friction_ratio: float
    strike_separation: float


@dataclass(frozen=True)
class TwoDomainGait:
    """One periodic step over double support, then single support.

    Attributes:
        step_time: s; step_length: m, foot-centre to foot-centre at touchdown.
        double_support, single_support: each domain's nodes (:class:`DomainNodes`).
        strike_velocity: (6,) the floating model's velocity just after the strike (before the relabeling).
        impulse: (4,) N s, the strike's (tangential, normal) impulse on the new stance foot, then on the trailing one.
        method: the collocation method.
        solver: how it was solved.
        urdf, body: the walker it was planned for (path and :func:`~kneewalker.walker.fingerprint.body_fingerprint`).
    """

    step_time: float
    step_length: float
    double_support: DomainNodes
    single_support: DomainNodes
    strike_velocity: np.ndarray
    impulse: np.ndarray
    method: Method
    solver: SolverReport = field(default_factory=SolverReport)
    urdf: str = ""
    body: str = ""

    @property
    def double_support_fraction(self) -> float:
        """The share of the step (and of the gait cycle, which has two double supports) in double support."""
        return self.double_support.duration / self.step_time

    def torque_cost(self) -> float:
        """The torque effort, N^2 m^2: the integral of the squared torques (all five in double support) over the
        step, divided by the step time (the trapezoid rule on the nodes, as a one-domain gait's
        :func:`kneewalker.planning.human.torque_effort`)."""
        return (self.double_support.torque_integral() + self.single_support.torque_integral()) / self.step_time

    def peak_torques(self) -> dict[str, float]:
        """N m, the largest |torque| of each joint over the step, the push-off (trailing ankle) on its own."""
        ds, ss = np.abs(self.double_support.torque), np.abs(self.single_support.torque)
        peaks = np.maximum(ds[:, :4].max(axis=0), ss.max(axis=0))
        return {"ankle": float(peaks[0]), "stance knee": float(peaks[1]), "hip": float(peaks[2]),
                "swing knee": float(peaks[3]), "push-off": float(ds[:, 4].max())}

    @property
    def liftoff_time(self) -> float:
        """s from the step's start, when the plan lifts the trailing foot (the double support's end)."""
        return float(self.double_support.t[-1])

    def double_support_torque(self, t: float) -> np.ndarray:
        """The plan's five torques (N m; the fifth the trailing foot's ankle) at t s into double support (linear
        between the nodes, t clamped to the double support)."""
        nodes = self.double_support
        t = min(max(float(t), float(nodes.t[0])), float(nodes.t[-1]))
        return np.array([np.interp(t, nodes.t, nodes.torque[:, j]) for j in range(5)])

    def double_support_force(self, t: float) -> np.ndarray:
        """The plan's trailing-foot reaction (F_t, F_n) in N at t s into double support (linear between the nodes,
        t clamped to the double support)."""
        nodes = self.double_support
        t = min(max(float(t), float(nodes.t[0])), float(nodes.t[-1]))
        return np.array([np.interp(t, nodes.t, nodes.forces[:, j]) for j in (2, 3)])

    @property
    def walking_speed(self) -> float:
        """m/s, step length over step time."""
        return self.step_length / self.step_time

    @functools.cached_property
    def _absolute_nodes(self) -> tuple[tuple[DomainNodes, np.ndarray, np.ndarray, np.ndarray], ...]:
        """Each domain's nodes (double support, then single support) with their absolute q, v and a, computed
        once: the interpolations' inputs, which a walk's reference evaluates every control period."""
        out = []
        for nodes in (self.double_support, self.single_support):
            q_abs, v_abs = coordinates.to_absolute(nodes.q, nodes.v)
            out.append((nodes, q_abs, v_abs, nodes.a @ coordinates.A_MATRIX.T))
        return tuple(out)

    def _states(self, times: np.ndarray) -> tuple[np.ndarray, list[np.ndarray], np.ndarray, np.ndarray]:
        """``times`` clamped to the step, which of them fall in each domain, and absolute q, v there (cubic
        Hermite through that domain's nodes); the domains without a time are not evaluated."""
        times = np.clip(np.asarray(times, float).reshape(-1), 0.0, self.step_time)
        q, v = np.empty((len(times), 4)), np.empty((len(times), 4))
        inside = times < self.double_support.t[-1] - LIFTOFF_MARGIN  # the lift-off instant is single support's
        masks = [inside, ~inside]
        for (nodes, q_abs, v_abs, _), where in zip(self._absolute_nodes, masks, strict=True):
            if np.any(where):
                q[where], v[where], _ = hermite_interpolate(nodes.t, q_abs, v_abs, times[where])
        return times, masks, q, v

    def interpolate(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The nodes between them at ``times`` (s, clamped to the step), each time in its own domain (the lift-off
        instant, to :data:`~kneewalker.walker.domains.double_support.LIFTOFF_MARGIN`, in single support's):
        absolute q (rad) and v (rad/s) by cubic Hermite interpolation, the chain's 4 torques (N m) linearly (the
        push-off is in :attr:`double_support`); three (len(times), 4) arrays, as
        :meth:`kneewalker.planning.Gait.interpolate`."""
        times, masks, q, v = self._states(times)
        T = np.empty((len(times), 4))
        for (nodes, *_), where in zip(self._absolute_nodes, masks, strict=True):
            if np.any(where):
                T[where] = np.column_stack([np.interp(times[where], nodes.t, nodes.torque[:, j]) for j in range(4)])
        return q, v, T

    def q(self, t: float) -> np.ndarray:
        """Absolute angles (4,) in rad at time t (s) from the nodes (:meth:`interpolate`)."""
        return self._states(np.array([t]))[2][0]

    def v(self, t: float) -> np.ndarray:
        """Absolute rates (4,) in rad/s at time t (s) from the nodes (:meth:`interpolate`)."""
        return self._states(np.array([t]))[3][0]

    def a(self, t: float) -> np.ndarray:
        """Absolute accelerations (4,) in rad/s^2 at time t (s) from the nodes (:meth:`sample`)."""
        return self.sample(np.array([t]))[2][0]

    def desired(self, t: float) -> np.ndarray:
        """(12,) absolute q, v, a at time t (s): the step as a :class:`kneewalker.control.Reference`."""
        q, v, a = self.sample(np.array([t]))
        return np.concatenate((q[0], v[0], a[0]))

    def start_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Absolute (q, v) at the step's start: just after the strike into double support."""
        return self.q(0.0), self.v(0.0)

    def sample(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Absolute q, v and a at ``times`` (s) from the nodes (:meth:`interpolate`; a linearly between nodes)."""
        times, masks, q, v = self._states(times)
        a = np.empty((len(times), 4))
        for (nodes, _, _, a_abs), where in zip(self._absolute_nodes, masks, strict=True):
            if np.any(where):
                a[where] = np.column_stack([np.interp(times[where], nodes.t, a_abs[:, j]) for j in range(4)])
        return q, v, a

    def check(self, biped: Biped, substeps: int = REPLAY_SUBSTEPS) -> TwoDomainChecks:
        """The numeric walker's checks of the step (:class:`TwoDomainChecks`)."""
        ds, ss = self.double_support, self.single_support
        end = biped.impact(ss.q[-1], ss.v[-1], "relative", into="double")
        single = biped.impact(ss.q[-1], ss.v[-1], "relative")
        periodicity = max(np.abs(end.q - ds.q[0]).max(), np.abs(end.v - ds.v[0]).max())
        data = biped.create_data()
        residuals = [DoubleSupport.constraint_residual(biped, data, np.concatenate((q, v)))
                     for q, v in zip(ds.q, ds.v, strict=True)]
        return TwoDomainChecks(
            replay_error(biped, DOUBLE_SUPPORT, ds, self.method, substeps),
            replay_error(biped, ROLLING, ss, self.method, substeps), float(periodicity),
            max(abs(float(h)) for h, _ in residuals), max(float(np.abs(u).max()) for _, u in residuals),
            float(ds.forces[:, 3].min()), float(min(ds.forces[:, 1].min(), ss.forces[:, 1].min())),
            max(friction_ratio(t, n) for t, n in (*ds.forces[:, :2], *ds.forces[:, 2:], *ss.forces,
                                                  self.impulse[:2])),
            float(np.hypot(*single.liftoff_velocity)))

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (versioned)."""
        return {"format": FORMAT, "version": VERSION, "step_time": self.step_time, "step_length": self.step_length,
                "method": self.method, "urdf": self.urdf, "body": self.body,
                "double_support": self.double_support.to_dict(), "single_support": self.single_support.to_dict(),
                "strike_velocity": self.strike_velocity.tolist(), "impulse": self.impulse.tolist(),
                "solver": self.solver.to_dict()}

    def save(self, path: str | Path) -> Path:
        """Write the step as JSON atomically (a failed write leaves no partial file)."""
        return write_text_atomic(path, json.dumps(self.to_dict(), indent=1))

    @classmethod
    def load(cls, path: str | Path) -> TwoDomainGait:
        """Read a two-domain gait file (DataFileError naming the file if it is not one, or is malformed)."""
        return cls.from_dict(read_json(path, "two-domain gait"), source=str(path))

    @classmethod
    def from_dict(cls, data: Any, source: str = "two-domain gait") -> TwoDomainGait:
        """Rebuild a step from :meth:`to_dict` output; ``source`` names it in error messages."""
        check_format(data, source, FORMAT, VERSION, "two-domain gait")
        try:
            if data["method"] not in METHODS:
                raise ValueError(f"method {data['method']!r} is not one of {', '.join(METHODS)}")
            strike, impulse = (np.asarray(data[k], dtype=float) for k in ("strike_velocity", "impulse"))
            if strike.shape != (6,) or impulse.shape != (4,):
                raise ValueError("strike_velocity must hold 6 numbers and impulse 4")
            return cls(float(data["step_time"]), float(data["step_length"]),
                       DomainNodes.from_dict(data["double_support"]), DomainNodes.from_dict(data["single_support"]),
                       strike, impulse, data["method"], SolverReport.from_dict(data.get("solver", {})),
                       str(data.get("urdf", "")), str(data.get("body", "")))
        except (KeyError, TypeError, ValueError) as exc:
            raise DataFileError(f"{source}: malformed two-domain gait ({exc})") from exc


#: N (or N s), a load this small is no load: a foot unloaded to it needs no friction (the lift-off's 0, to rounding).
UNLOADED = 1e-6


def friction_ratio(tangential: float, normal: float) -> float:
    """|F_t| / F_n, the friction a load needs: 0 for an unloaded foot (both within :data:`UNLOADED`), inf for one
    that would be pulled."""
    if abs(tangential) <= UNLOADED and normal <= UNLOADED:
        return 0.0
    return abs(float(tangential)) / float(normal) if normal > 0.0 else math.inf


def load_gait_file(path: str | Path) -> Gait | TwoDomainGait:
    """A gait file of either kind: a one-domain :class:`~kneewalker.planning.Gait` or a :class:`TwoDomainGait` (by
    its format; DataFileError naming the file otherwise)."""
    data = read_json(path, "gait")
    if isinstance(data, dict) and data.get("format") == FORMAT:
        return TwoDomainGait.from_dict(data, source=str(path))
    return Gait.from_dict(data, source=str(path))


def replay_error(biped: Biped, domain: ContactDomain, nodes: DomainNodes, method: Method,
                 substeps: int = REPLAY_SUBSTEPS) -> float:
    """rad, how far the segments of one domain, each replayed from its first knot with the numeric walker in
    ``domain`` under the collocation's torque interpolation (quadratic through the knots and midpoint for
    Hermite-Simpson, linear for trapezoid), land from their last knots at worst (the largest |q| difference).

    It measures the transcription's accuracy in that domain: the collocation defects themselves vanish at the
    solution by construction.
    """
    stride = 2 if method == "hermite-simpson" else 1
    data = biped.create_data()
    worst = 0.0
    for start in range(0, len(nodes.t) - 1, stride):
        end = start + stride
        t0, h = nodes.t[start], nodes.t[end] - nodes.t[start]
        T0, T1 = nodes.torque[start], nodes.torque[end]
        Tm = nodes.torque[start + 1] if stride == 2 else 0.5 * (T0 + T1)

        def rate(t: float, y: np.ndarray, T0=T0, Tm=Tm, T1=T1, t0=t0, h=h) -> np.ndarray:
            s = (t - t0) / h
            torque = T0 * (1 - s) * (1 - 2 * s) + Tm * 4 * s * (1 - s) + T1 * s * (2 * s - 1)
            return domain.rates(biped, data, y, torque)

        y = domain.lift(biped, np.concatenate((nodes.q[start], nodes.v[start])))
        dt = h / substeps
        for j in range(substeps):
            y = rk4_step_in_time(rate, t0 + j * dt, y, dt)
        worst = max(worst, float(np.abs(domain.lower(biped, y)[:4] - nodes.q[end]).max()))
    return worst

