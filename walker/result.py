"""What a simulated walk produced: time series, impact events, failure, metrics, JSON files."""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import MISSING, asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from kneewalker.walker.errors import DataFileError
from kneewalker.walker.files import check_format, read_json, write_text_atomic
from kneewalker.walker.tracking import TrackingMetrics
from kneewalker.walker.validate import MAX_STEPS

if TYPE_CHECKING:
    from kneewalker.walker.audit import AuditReport, ReplayPath
    from kneewalker.walker.biped import Biped

FORMAT = "kneewalker-simulation"
VERSION = 1
#: The joints, in the order of every per-joint tuple and column: the torques T and the relative coordinates.
JOINTS = ("ankle", "stance knee", "hip", "swing knee")

#: s, the part of each step counted as its impact's: the first 20 ms after the touchdown it starts with.
IMPACT_WINDOW = 0.02
#: The per-sample arrays a result file holds, by name.
ARRAYS = ("t", "step", "q", "v", "T", "q_desired", "contact", "x_offset", "sliding", "slip_rate")
#: The arrays a walk with double support adds (see :class:`SimResult`).
DOUBLE_SUPPORT_ARRAYS = ("push_off", "trailing_contact")


def column_peaks(x: np.ndarray) -> tuple[float, ...]:
    """The largest magnitude in each column of an (n, k) array, one column at a time.

    Exactly ``np.abs(x).max(axis=0)`` (a maximum does not round, so the order is free; a NaN gives NaN), and
    about ten times faster on a walk's narrow, long arrays, where numpy's reduction over the long axis is slow.
    """
    return tuple(float(np.abs(x[:, j]).max()) for j in range(x.shape[1]))


@dataclass(frozen=True)
class PeakTorques:
    """Where a walk's largest torques occur, per joint (:data:`JOINTS` order), N m.

    Attributes:
        after_impact: largest |T| in the first ``window`` s of each step, just after the touchdown that
            starts it (the first step starts from the orbit's post-impact state): the impact's kick.
        mid_step: largest |T| in the rest of every step.
        window: s.

    Example:
        >>> from kneewalker.control import ComputedTorque
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped, Simulator
        >>> biped = Biped.default()
        >>> result = Simulator(biped, ComputedTorque(biped.dynamics_model(), optimize_gait(biped))).run(steps=2)
        >>> peaks = result.peak_torques()
        >>> len(peaks.after_impact), len(peaks.mid_step), peaks.window  # per joint, N m; the impact's window, s
        (4, 4, 0.02)
    """

    after_impact: tuple[float, ...]
    mid_step: tuple[float, ...]
    window: float


@dataclass(frozen=True)
class Failure:
    """Why a walk stopped early.

    Attributes:
        reason: one of :data:`kneewalker.walker.failures.FAILURE_REASONS`.
        time: s since the start of the run.
        step: index of the step in progress (0 = first).
        detail: a human-readable sentence with the offending value.

    Example:
        A walk that falls is a result, not an exception:

        >>> import numpy as np
        >>> from kneewalker.control import ComputedTorque
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped, Simulator
        >>> biped = Biped.default()
        >>> controller = ComputedTorque(biped.dynamics_model(), optimize_gait(biped))
        >>> result = Simulator(biped, controller, torque_limits=np.array([0.0, 40.0, 40.0, 40.0])).run(steps=2)
        >>> from kneewalker.walker.failures import FAILURE_REASONS
        >>> result.steps_completed, isinstance(result.failure, Failure), result.failure.reason in FAILURE_REASONS
        (0, True, True)
    """

    reason: str
    time: float
    step: int
    detail: str


@dataclass(frozen=True)
class ImpactEvent:
    """One heel strike.

    Attributes:
        time: s, touchdown time.
        step: index of the step it ended.
        impulse: (tangential, normal) N s on the new stance foot.
        energy_lost: J.
        liftoff_velocity: (x, z) m/s of the trailing foot just after impact.
        touchdown_height: m, swing-foot height at the located touchdown (should be ~0).
        touchdown_speed: m/s, swing-foot descent speed just before impact.
        pre_q, pre_v: absolute pre-impact state (rad, rad/s).
        sliding: whether the strike slid (its sticking impulse fell outside the floor's friction cone).
        pre_slip_rate: m/s, the old stance foot's slip rate just before the strike (0 if it rolled).

    Example:
        >>> from kneewalker.control import ComputedTorque
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped, Simulator
        >>> biped = Biped.default()
        >>> result = Simulator(biped, ComputedTorque(biped.dynamics_model(), optimize_gait(biped))).run(steps=1)
        >>> strike = result.impacts[0]
        >>> strike.step, bool(strike.energy_lost > 0.0), bool(strike.impulse[1] > 0.0)  # J; N s, (tangential, normal)
        (0, True, True)
    """

    time: float
    step: int
    impulse: tuple[float, float]
    energy_lost: float
    liftoff_velocity: tuple[float, float]
    touchdown_height: float
    touchdown_speed: float
    pre_q: tuple[float, ...]
    pre_v: tuple[float, ...]
    sliding: bool = False
    pre_slip_rate: float = 0.0


@dataclass(frozen=True)
class SlideEvent:
    """One slide of the stance foot (on a floor with friction).

    Attributes:
        start, end: s, when the foot left the cone (or a strike slid) and when its slip rate came back to zero
            (or the step or the walk ended).
        step: index of the step it belongs to.
        distance: m, the foot's slip (+ forward).
        energy_lost: J, the work friction took from the walker (>= 0).

    Example:
        >>> from kneewalker.control import ComputedTorque
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped, Simulator, WalkSettings
        >>> biped = Biped.default()
        >>> controller = ComputedTorque(biped.dynamics_model(), optimize_gait(biped))
        >>> result = Simulator(biped, controller, WalkSettings(friction=0.2)).run(steps=2)  # a slippery floor
        >>> bool(result.slides), all(s.end >= s.start and s.energy_lost >= 0.0 for s in result.slides)
        (True, True)
    """

    start: float
    end: float
    step: int
    distance: float
    energy_lost: float


@dataclass(frozen=True)
class DoubleSupportEvent:
    """Both feet on the ground: from a strike into double support to the trailing foot's lift-off.

    Attributes:
        start, end: s.
        step: index of the step it begins.
        trailing_impulse: (tangential, normal) N s on the trailing foot at the strike (negative normal: a pull
            within the separation threshold, see :data:`kneewalker.walker.domains.double_support.SEPARATION_SPEED`).
        separation_speed: m/s, how fast the trailing foot would have left the ground in a single-support strike
            (0 where the strike pushes it).
        liftoff_delay: s, how much later than planned the trailing foot left the ground (its normal force reached
            0; negative: earlier).

    Example:
        >>> event = DoubleSupportEvent(start=0.88, end=1.195, step=1)  # s: a strike, then the trailing foot's lift-off
        >>> round(event.end - event.start, 3)  # s both feet on the ground
        0.315
    """

    start: float
    end: float
    step: int
    trailing_impulse: tuple[float, float] = (0.0, 0.0)
    separation_speed: float = 0.0
    liftoff_delay: float = 0.0


@dataclass(frozen=True)
class Metrics(TrackingMetrics):
    """A walk's summary figures: the tracking ones (:class:`TrackingMetrics`) and the walker's; per-joint tuples
    are in :data:`JOINTS` order.

    Attributes:
        steps_completed, steps_requested: steps walked and asked for.
        failure, failure_time: the failure's reason and time (s), or None.
        energy_per_step: J of positive actuator work per completed step (or per step begun).
        energy_lost_per_impact: J, the mean kinetic energy an impact takes.
        min_normal_force: N, the smallest stance normal force.
        max_friction_ratio: the largest ``|F_t| / F_n`` needed.
        stance_foot_pulled: whether the normal force ever went below 0.
        slip_distance: m, the stance feet's total slip |s|; sliding_energy: J friction took; slides: how many.

    Example:
        >>> from kneewalker.control import ComputedTorque
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped, Simulator
        >>> biped = Biped.default()
        >>> m = Simulator(biped, ComputedTorque(biped.dynamics_model(), optimize_gait(biped))).run(steps=2).metrics()
        >>> m.steps_completed, m.failure, len(m.max_abs_torque), bool(max(m.max_abs_error) < 0.05)  # rad
        (2, None, 4, True)
    """

    steps_completed: int
    steps_requested: int
    failure: str | None
    failure_time: float | None
    energy_per_step: float
    energy_lost_per_impact: float
    min_normal_force: float
    max_friction_ratio: float
    stance_foot_pulled: bool
    slip_distance: float = 0.0
    sliding_energy: float = 0.0
    slides: int = 0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (tuples as lists), in the order the walker's files have always held them."""
        data = asdict(self)
        return {k: list(data[k]) if isinstance(data[k], tuple) else data[k] for k in _METRICS_ORDER}


#: The order of a walk's metrics in its files (the tracking figures sit among the walker's, as before the split).
_METRICS_ORDER = ("steps_completed", "steps_requested", "failure", "failure_time", "max_abs_error", "rms_error",
                  "max_abs_torque", "chatter", "energy_per_step", "energy_lost_per_impact", "min_normal_force",
                  "max_friction_ratio", "stance_foot_pulled", "wall_time", "real_time_factor", "slip_distance",
                  "sliding_energy", "slides")


@dataclass(frozen=True)
class WalkInfo:
    """How a walk was run, recorded beside it (a result file's ``info``).

    Attributes:
        control_rate: Hz; step_time: s, the nominal step (no touchdown within two is a failure).
        torque_limits: N m per joint (None: unlimited), as applied by the simulator.
        plant_urdf, model_urdf: the walker simulated and the controller's model; plant_body, model_body: their
            body fingerprints (:func:`kneewalker.walker.fingerprint.body_fingerprint`).
        controller: the controller's class name.
        positive_work: J, the joints' positive work over the walk (push-off included).
        saturated_samples: control periods in which a torque sat on a bound.
        backend: the path that ran ("compiled", "virtual machine" or "python"); setup_seconds: s, getting the
            closed loop (generating and compiling it the first time), which the wall time leaves out.
        clock: "event" or "fixed"; substeps: RK4 steps per control period.
        friction: the floor's coefficients ``{"static": mu, "kinetic": mu_k}``; None: the rolling foot.
        controller_kind, mass_scale, ankle_limit: what the study's scenario was (its registered controller name, the
            plant's mass scale and the ankle limit in N m); None for a walk run without the study.

    Example:
        >>> WalkInfo.from_dict({"backend": "compiled", "clock": "event"}).backend
        'compiled'
    """

    control_rate: float = 1000.0
    torque_limits: tuple[float | None, ...] = (None, None, None, None)
    plant_urdf: str = ""
    model_urdf: str = ""
    plant_body: str = ""
    model_body: str = ""
    controller: str = ""
    positive_work: float = 0.0
    saturated_samples: int = 0
    step_time: float = 0.0
    backend: str = "python"
    setup_seconds: float = 0.0
    clock: str = "event"
    substeps: int = 1
    friction: dict[str, float] | None = None
    controller_kind: str | None = None
    mass_scale: float | None = None
    ankle_limit: float | None = None

    #: The study's fields: a file holds them for a walk of the study's scenarios (``controller_kind`` set) only.
    SCENARIO: ClassVar[tuple[str, ...]] = ("controller_kind", "mass_scale", "ankle_limit")

    def to_dict(self) -> dict[str, Any]:
        """The record as a result file's ``info`` (JSON-ready): ``friction`` only on a floor with friction, the
        scenario's fields only for a walk of the study."""
        out = asdict(self)
        out["torque_limits"] = list(self.torque_limits)
        if self.friction is None:
            del out["friction"]
        if self.controller_kind is None:
            for name in self.SCENARIO:
                del out[name]
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> WalkInfo:
        """From a result file's ``info`` (keys it does not know are ignored; missing ones take the defaults)."""
        data = dict(data or {})
        known = {f.name for f in fields(cls)}
        values = {k: v for k, v in data.items() if k in known}
        if "torque_limits" in values:
            values["torque_limits"] = tuple(values["torque_limits"])
        return cls(**values)


@dataclass
class SimResult:
    """A simulated walk, sampled at the control rate.

    Arrays (n samples): ``t`` (s), ``step`` (index), ``q``/``v`` absolute
    angles and rates (rad, rad/s), ``T`` applied torques (N m; ankle, stance
    knee, hip, swing knee), ``q_desired`` (rad), ``error = q - q_desired``
    (rad), ``contact`` (tangential, normal) ground force (N), ``x_offset``
    (m, world x of the step frame's origin, for drawing the walk; it carries a sliding foot's slip),
    ``sliding`` (the stance foot's mode over the period a sample starts: 0 rolling, +1 sliding forward, -1
    back) and ``slip_rate`` (m/s, the sliding foot's slip rate; 0 while it rolls).
    ``slides`` lists the stance foot's slides on a floor with friction, ``double_supports`` the spans with both
    feet on the ground (a two-domain walk or a gait's replay; empty for a walk in single support). In double
    support ``push_off`` (n,) holds the trailing foot's ankle torque (N m) and ``trailing_contact`` (n, 2) its
    (tangential, normal) ground force (N); both are 0 in single support, and files hold them only for a walk with
    double support.

    Example:
        >>> from kneewalker.control import ComputedTorque
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped, Simulator
        >>> biped = Biped.default()
        >>> result = Simulator(biped, ComputedTorque(biped.dynamics_model(), optimize_gait(biped))).run(steps=2)
        >>> result.steps_completed, result.q.shape[1], len(result.impacts), round(result.duration, 2)
        (2, 4, 2, 1.76)
    """

    t: np.ndarray
    step: np.ndarray
    q: np.ndarray
    v: np.ndarray
    T: np.ndarray
    q_desired: np.ndarray
    contact: np.ndarray
    x_offset: np.ndarray
    impacts: list[ImpactEvent]
    steps_requested: int
    steps_completed: int
    failure: Failure | None
    wall_time: float
    info: WalkInfo = field(default_factory=WalkInfo)
    slides: list[SlideEvent] = field(default_factory=list)
    sliding: np.ndarray | None = None
    slip_rate: np.ndarray | None = None
    #: The metrics a result file recorded (None for a walk just simulated): what :meth:`audit` compares.
    recorded_metrics: dict[str, Any] | None = None
    double_supports: list[DoubleSupportEvent] = field(default_factory=list)
    push_off: np.ndarray | None = None
    trailing_contact: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.t)
        if self.push_off is None:
            self.push_off = np.zeros(n)
        if self.trailing_contact is None:
            self.trailing_contact = np.zeros((n, 2))
        if self.sliding is None:  # a walk on a floor without friction: the foot always rolls
            self.sliding = np.zeros(n, dtype=int)
        if self.slip_rate is None:
            self.slip_rate = np.zeros(n)

    @property
    def error(self) -> np.ndarray:
        """Tracking error q - q_desired (rad), (n, 4)."""
        return self.q - self.q_desired

    @property
    def duration(self) -> float:
        """Simulated time, s."""
        return float(self.t[-1] - self.t[0]) if len(self.t) > 1 else 0.0

    @property
    def succeeded(self) -> bool:
        """True if every requested step was completed."""
        return self.failure is None and self.steps_completed >= self.steps_requested

    def metrics(self) -> Metrics:
        """The walk's summary figures (:class:`Metrics`)."""
        err = self.error
        n = len(self.t)
        duration = self.duration
        chatter = (np.abs(np.diff(self.T, axis=0)).sum(axis=0) / duration) if n > 1 and duration > 0 else \
            np.zeros(4)
        normal = self.contact[:, 1] if n else np.zeros(1)
        tangential = self.contact[:, 0] if n else np.zeros(1)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(normal > 0, np.abs(tangential) / normal, np.inf)
        steps_for_energy = max(self.steps_completed, 1)
        zeros = (0.0,) * 4
        return Metrics(
            steps_completed=self.steps_completed, steps_requested=self.steps_requested,
            failure=None if self.failure is None else self.failure.reason,
            failure_time=None if self.failure is None else self.failure.time,
            max_abs_error=column_peaks(err) if n else zeros,
            rms_error=tuple(np.sqrt((err**2).mean(axis=0)).tolist()) if n else zeros,
            max_abs_torque=column_peaks(self.T) if n else zeros,
            chatter=tuple(chatter.tolist()),
            energy_per_step=float(self.info.positive_work) / steps_for_energy,
            energy_lost_per_impact=float(np.mean([e.energy_lost for e in self.impacts])) if self.impacts else 0.0,
            min_normal_force=float(normal.min()) if n else 0.0,
            max_friction_ratio=float(ratio.max()) if n else 0.0,
            stance_foot_pulled=bool(np.any(normal < 0)) if n else False,
            wall_time=self.wall_time,
            real_time_factor=duration / self.wall_time if self.wall_time > 0 else float("inf"),
            slip_distance=float(sum(abs(e.distance) for e in self.slides)),
            sliding_energy=float(sum(e.energy_lost for e in self.slides)), slides=len(self.slides))

    def audit(self, plant: Biped | None = None, *, replay: ReplayPath = "auto") -> AuditReport:
        """Check every record of this walk against the plant, replayed by the other simulator path.

        See :mod:`kneewalker.walker.audit` for the checks, what they prove and what they do not.

        Args:
            plant: the walker simulated (default: the URDF ``info.plant_urdf`` names, checked by its body).
            replay: "auto" (the other path than the walk's), "python" (Pinocchio) or "symbolic" (CasADi).

        Example:
            >>> report = result.audit()  # doctest: +SKIP
            >>> report.passed, report.check("energy").worst < 1e-6  # doctest: +SKIP
            (True, True)
        """
        from kneewalker.walker.audit import audit_walk  # Pinocchio's: a result file is read without it

        return audit_walk(self, plant, replay=replay, recorded_metrics=self.recorded_metrics)

    def peak_torques(self, window: float = IMPACT_WINDOW) -> PeakTorques:
        """The largest |T| per joint split into the first ``window`` s (default 20 ms) of each step and the rest.

        A step's start is its first sample: the touchdown that began it (or t = 0). The record a completed walk
        ends with, the state just after its last touchdown, holds the last step's torques and counts with that
        step. A class with no samples has peaks of 0.
        """
        after = np.zeros(len(self.t), bool)
        parts = self.step_slices()
        if len(parts) > 1 and parts[-1].stop - parts[-1].start == 1 and self.impacts \
                and self.t[parts[-1].start] == self.impacts[-1].time:
            parts = parts[:-1]
        for part in parts:
            after[part] = self.t[part] - self.t[part.start] < window

        def peak(mask: np.ndarray) -> tuple[float, ...]:
            return column_peaks(self.T[mask]) if mask.any() else (0.0,) * 4

        return PeakTorques(peak(after), peak(~after), float(window))

    def step_slices(self) -> list[slice]:
        """Sample ranges of each step begun, in the order of the step index."""
        step = self.step
        starts = np.flatnonzero(step[1:] != step[:-1]) + 1
        if not np.all(step[starts] > step[starts - 1]):  # not in step order (a hand-made record): by value
            out = []
            for k in np.unique(step):
                idx = np.flatnonzero(step == k)
                out.append(slice(int(idx[0]), int(idx[-1]) + 1))
            return out
        bounds = [0, *starts.tolist(), len(step)] if len(step) else []
        return [slice(a, b) for a, b in itertools.pairwise(bounds)]

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary: summary, metrics, events and arrays."""
        return {
            "format": FORMAT, "version": VERSION,
            "steps_requested": self.steps_requested, "steps_completed": self.steps_completed,
            "failure": None if self.failure is None else asdict(self.failure),
            "wall_time": self.wall_time, "info": self.info.to_dict(), "metrics": self.metrics().to_dict(),
            "impacts": [asdict(e) for e in self.impacts], "slides": [asdict(e) for e in self.slides],
            **({"double_supports": [asdict(e) for e in self.double_supports]} if self.double_supports else {}),
            "arrays": {k: getattr(self, k).tolist() for k in ARRAYS + (DOUBLE_SUPPORT_ARRAYS if self.double_supports
                                                                       else ())},
        }

    def save(self, path: str | Path) -> Path:
        """Write JSON atomically (nothing half-written on failure)."""
        return write_text_atomic(path, json.dumps(self.to_dict()))

    @classmethod
    def load(cls, path: str | Path) -> SimResult:
        """Read a result file written by :meth:`save`.

        Raises:
            DataFileError: missing, not JSON, another kind or version, or malformed.
        """
        return cls.from_dict(read_json(path, "result"), source=str(path))

    @classmethod
    def from_dict(cls, data: Any, source: str = "result") -> SimResult:
        """Rebuild a result from :meth:`to_dict` output; ``source`` names it in error messages."""
        path = source
        check_format(data, source, FORMAT, VERSION, "simulation result")
        try:
            arr = data["arrays"]
            n = len(arr["t"])
            # Files from before the stance mode was recorded: the foot rolled throughout (no friction).
            arrays = {k: np.asarray(arr[k] if k in arr or k not in ("sliding", "slip_rate") else np.zeros(n),
                                    dtype=float) for k in ARRAYS}
            for k, width in (("q", 4), ("v", 4), ("T", 4), ("q_desired", 4), ("contact", 2)):
                if arrays[k].shape != (n, width):
                    raise ValueError(f"array '{k}' has shape {arrays[k].shape}, expected ({n}, {width})")
            for k in ("x_offset", "step", "sliding", "slip_rate"):
                if arrays[k].shape != (n,):
                    raise ValueError(f"array '{k}' has shape {arrays[k].shape}, expected ({n},)")
            for k, a in arrays.items():
                if not np.isfinite(a).all():
                    raise ValueError(f"array '{k}' holds non-finite numbers")
            if n and np.any(np.diff(arrays["t"]) < 0):
                raise ValueError("array 't' must not decrease")
            if np.any(np.abs(arrays["step"]) > MAX_STEPS):
                raise ValueError(f"array 'step' must hold step indices from 0 to {MAX_STEPS}")
            step = arrays["step"].astype(int)
            if np.any(step != arrays["step"]) or np.any(step < 0):
                raise ValueError("array 'step' must hold step indices (whole numbers >= 0)")
            if not np.isin(arrays["sliding"], (-1.0, 0.0, 1.0)).all():
                raise ValueError("array 'sliding' must hold -1, 0 or 1 (back, rolling, forward)")
            failure = Failure(**_record(data["failure"], Failure)) if data.get("failure") else None
            impacts = [ImpactEvent(**{k: tuple(float(x) for x in v) if isinstance(v, list) else v
                                      for k, v in _record(e, ImpactEvent).items()}) for e in data["impacts"]]
            slides = [SlideEvent(**_record(e, SlideEvent)) for e in data.get("slides", [])]
            double = [DoubleSupportEvent(**{k: tuple(float(x) for x in v) if isinstance(v, list) else v
                                            for k, v in _record(e, DoubleSupportEvent).items()})
                      for e in data.get("double_supports", [])]
            extra = {k: np.asarray(arr[k], dtype=float) for k in DOUBLE_SUPPORT_ARRAYS if k in arr}
            for k, shape in (("push_off", (n,)), ("trailing_contact", (n, 2))):
                if k in extra and (extra[k].shape != shape or not np.isfinite(extra[k]).all()):
                    raise ValueError(f"array '{k}' must be {shape} finite numbers, got shape {extra[k].shape}")
            counts = [data["steps_requested"], data["steps_completed"]]
            if any(isinstance(c, bool) or not isinstance(c, int) or not 0 <= c <= MAX_STEPS for c in counts):
                raise ValueError(f"step counts must be whole numbers from 0 to {MAX_STEPS}, got {counts}")
            return cls(arrays["t"], step, arrays["q"], arrays["v"], arrays["T"],
                       arrays["q_desired"], arrays["contact"], arrays["x_offset"], impacts,
                       counts[0], counts[1], failure, float(data["wall_time"]), WalkInfo.from_dict(data.get("info")),
                       slides,
                       arrays["sliding"].astype(int), arrays["slip_rate"], data.get("metrics"), double,
                       extra.get("push_off"), extra.get("trailing_contact"))
        except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
            raise DataFileError(f"{path}: malformed result file ({exc})") from exc


def _record(entry: Any, kind: type) -> dict[str, Any]:
    """A stored event as a dict with exactly ``kind``'s fields, numbers finite (ValueError/TypeError otherwise)."""
    names = [f.name for f in fields(kind)]
    required = [f.name for f in fields(kind) if f.default is MISSING]  # files from before a field was added
    if not isinstance(entry, dict) or not set(required) <= set(entry) <= set(names):
        raise TypeError(f"a {kind.__name__} entry must have the fields {', '.join(names)}, got {entry!r:.80}")
    for key, value in entry.items():
        values = value if isinstance(value, list) else [value]
        if any(isinstance(x, float) and not math.isfinite(x) for x in values):
            raise ValueError(f"{kind.__name__} field '{key}' is not finite")
    return entry
