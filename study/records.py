"""Typed records of the study: conditions, scenarios and their outcomes.

A :class:`Scenario` is one controller under one :class:`Condition` for a
number of steps; its :class:`Outcome` is the summary of the run. In
``results.json`` outcomes are stored under ``Scenario.key``
(``"ctm/unlimited/4"``), a serialisation detail that nothing else parses.
"""

from __future__ import annotations

import types
import typing
from dataclasses import asdict, dataclass, field, fields, is_dataclass
from typing import Any, TypeVar

import numpy as np

from kneewalker.walker.result import SimResult

#: rad/s, the paper's SMC boundary layer epsilon (section III.B).
PAPER_SMC_EPSILON = 0.5


@dataclass(frozen=True)
class Condition:
    """What a scenario changes with respect to the nominal, unlimited walk.

    Attributes:
        name: stable identifier (results.json keys and figure names).
        title: human-readable, for the report.
        ankle_fraction: ankle torque limit as a fraction of the controller's own
            unlimited peak ankle torque; None = no limit (unless ``ankle_limit`` is set).
        mass_scale: the plant's masses and inertias relative to the controller's model.
        ankle_limit: N m, an absolute ankle torque limit, the same for every controller (the paper's
            "99" read as N m); used instead of ``ankle_fraction`` when set.
    """

    name: str
    title: str
    ankle_fraction: float | None = None
    mass_scale: float = 1.0
    ankle_limit: float | None = None

    def limit_for(self, peak: float) -> float | None:
        """The ankle limit (N m) for a controller whose unlimited peak ankle torque is ``peak`` (N m)."""
        if self.ankle_limit is not None:
            return float(self.ankle_limit)
        if self.ankle_fraction is None:
            return None
        return 0.0 if self.ankle_fraction == 0.0 else self.ankle_fraction * peak


def mass_condition(scale: float) -> Condition:
    """The plant with every mass and inertia scaled by ``scale`` (named ``mass_090`` for 0.9)."""
    return Condition(f"mass_{round(100 * scale):03d}", f"plant masses at {100 * scale:.0f}%", mass_scale=scale)


def ankle_condition(fraction: float) -> Condition:
    """The ankle limited to ``fraction`` of the unlimited peak (named ``ankle_0.95`` for 0.95)."""
    return Condition(f"ankle_{fraction:.2f}", f"ankle limit {100 * fraction:.0f}% of peak", ankle_fraction=fraction)


UNLIMITED = Condition("unlimited", "no torque limit")
#: The paper's "99 N m" limit relative to its ~100 N m unlimited peak.
PAPER_LIMIT_FRACTION = 0.99
#: The paper's "95 N m or below" relative to its ~100 N m peak.
PAPER_NO_STEP_FRACTION = 0.95
#: N m, the paper's two ankle limits as it wrote them.
PAPER_LIMIT_NM, PAPER_NO_STEP_NM = 99.0, 95.0
#: The plants of the uncertainty experiment: masses and inertias at 90% and 110%.
MASS_SCALES = (0.9, 1.1)
#: The paper's "99" and "95" read as fractions of each controller's own unlimited peak ankle torque (the default).
ANKLE_LIMITED = Condition("ankle_limited", "ankle limit near the peak", ankle_fraction=PAPER_LIMIT_FRACTION)
ANKLE_NO_STEP = Condition("ankle_no_step", "ankle limit below the paper's one-step bound",
                          ankle_fraction=PAPER_NO_STEP_FRACTION)
#: The same two limits read as the paper's N m.
ANKLE_LIMITED_NM = Condition("ankle_limited", f"ankle limit {PAPER_LIMIT_NM:.0f} N m", ankle_limit=PAPER_LIMIT_NM)
ANKLE_NO_STEP_NM = Condition("ankle_no_step", f"ankle limit {PAPER_NO_STEP_NM:.0f} N m",
                             ankle_limit=PAPER_NO_STEP_NM)
MASS_LOW, MASS_HIGH = (mass_condition(s) for s in MASS_SCALES)
#: The ankle limited to 0 N m: an unpowered ankle.
ZERO_ANKLE = Condition("ankle_zero", "no ankle torque (limit 0 N m)", ankle_fraction=0.0)


@dataclass(frozen=True)
class Scenario:
    """One controller under one condition for ``steps`` steps."""

    controller: str
    condition: Condition
    steps: int

    @property
    def key(self) -> str:
        """Where the outcome is stored in ``results.json``."""
        return f"{self.controller}/{self.condition.name}/{self.steps}"


#: The walk's :class:`kneewalker.walker.Metrics` an :class:`Outcome` keeps, as they are (tuples as lists).
METRICS_KEPT = ("steps_completed", "steps_requested", "failure", "failure_time", "max_abs_error", "rms_error",
                "max_abs_torque", "chatter", "energy_per_step", "min_normal_force", "max_friction_ratio",
                "stance_foot_pulled", "wall_time")


@dataclass(frozen=True)
class Outcome:
    """The summary of one run kept by sweeps and the report (per-joint lists: ankle, stance knee, hip, swing knee).

    Errors in rad, torques in N m, chatter in N m/s, energies in J, forces in N, times in s.
    ``per_step_early_error`` and ``per_step_late_error`` are the largest error norms
    in the first 20% and the last 10% of each step: the rise after an impact and the decay.
    ``saturated_samples`` counts the control periods in which the simulator clipped the
    commanded torques to their limits. ``max_abs_torque_after_impact`` and ``max_abs_torque_mid_step``
    split ``max_abs_torque`` into the first 20 ms of each step (the impact's kick: each step starts at a
    touchdown) and the rest (:meth:`kneewalker.walker.SimResult.peak_torques`).
    """

    steps_completed: int
    steps_requested: int
    failure: str | None
    failure_time: float | None
    failure_detail: str | None
    max_abs_error: list[float]
    rms_error: list[float]
    max_abs_torque: list[float]
    chatter: list[float]
    energy_per_step: float
    min_normal_force: float
    max_friction_ratio: float
    stance_foot_pulled: bool
    wall_time: float
    simulated_time: float
    saturated_samples: int
    per_step_max_error: list[float]
    per_step_early_error: list[float]
    per_step_late_error: list[float]
    impacts: list[dict[str, Any]]
    max_abs_torque_after_impact: list[float] = field(default_factory=list)
    max_abs_torque_mid_step: list[float] = field(default_factory=list)

    @classmethod
    def of(cls, result: SimResult) -> Outcome:
        """Summarize a simulated walk."""
        metrics = result.metrics()
        steps = result.step_slices()
        error = result.error
        magnitude = np.abs(error)
        norm = np.linalg.norm(error, axis=1)  # row by row: each step's rows are its slice's norms
        norms = [norm[s] for s in steps]
        peaks = result.peak_torques()
        kept = {name: list(value) if isinstance(value, tuple) else value
                for name in METRICS_KEPT for value in (getattr(metrics, name),)}
        return cls(
            **kept, failure_detail=None if result.failure is None else result.failure.detail,
            simulated_time=result.duration, saturated_samples=int(result.info.saturated_samples),
            per_step_max_error=[float(magnitude[s].max()) for s in steps],
            per_step_early_error=[float(n[: max(1, len(n) // 5)].max()) for n in norms],
            per_step_late_error=[float(n[-max(1, len(n) // 10):].max()) for n in norms],
            impacts=[{"time": e.time, "energy_lost": e.energy_lost, "impulse": list(e.impulse)}
                     for e in result.impacts],
            max_abs_torque_after_impact=list(peaks.after_impact), max_abs_torque_mid_step=list(peaks.mid_step))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Outcome:
        """From :meth:`to_dict` output (as stored in results.json); extra keys are ignored, and the peak split
        of files written before it existed is left empty."""
        return cls(**{f.name: data[f.name] for f in fields(cls) if f.name in data})

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return asdict(self)

    @property
    def max_error(self) -> float:
        """rad, the largest tracking error over every joint."""
        return max(self.max_abs_error)


# ---------------------------------------------------------------------------------------------- serialisation
R = TypeVar("R")


def record_from_dict(kind: type[R], data: Any) -> R:
    """A record rebuilt from its JSON-ready form, field by field from its type hints (the inverse of ``to_dict``).

    Nested records, ``dict[str, X]``, ``list[X]``, ``tuple[X, ...]`` and ``X | None`` are rebuilt; a record class
    that defines its own ``from_dict`` (a custom layout in the file) is rebuilt by it. Keys the record does not
    have are ignored and fields missing from the data keep their defaults (files written before the field
    existed). Numbers are kept as stored: a non-finite float was written as None and is read back as None.

    Example:
        >>> from kneewalker.study.records import ThresholdRecord, record_from_dict
        >>> record_from_dict(ThresholdRecord, {"walks_at": 31.0, "fails_at": 30.75, "tolerance": 0.25,
        ...                                    "evaluations": 9, "fraction_of_peak": 0.31})
        ThresholdRecord(walks_at=31.0, fails_at=30.75, tolerance=0.25, evaluations=9, fraction_of_peak=0.31)
    """
    return _from_plain(kind, data)


def _from_plain(kind: Any, data: Any) -> Any:
    if data is None:
        return None
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in args if a is not type(None)]
        return _from_plain(options[0], data) if len(options) == 1 else data
    if origin is dict:
        return {key: _from_plain(args[1], value) for key, value in data.items()}
    if origin is list or (origin is tuple and len(args) == 2 and args[1] is Ellipsis):
        return origin(_from_plain(args[0], value) for value in data)
    if origin is tuple and args:
        return tuple(_from_plain(a, value) for a, value in zip(args, data, strict=True))
    if isinstance(kind, type) and is_dataclass(kind):
        if "from_dict" in vars(kind):
            return kind.from_dict(data)
        return build_record(kind, data)
    return data


def build_record(kind: type[R], data: dict[str, Any]) -> R:
    """``kind`` from a dictionary of its fields' JSON-ready values (for a ``from_dict`` over a custom layout)."""
    hints = _type_hints(kind)
    return kind(**{f.name: _from_plain(hints[f.name], data[f.name]) for f in fields(kind)
                   if f.init and f.name in data})


_HINTS: dict[type, dict[str, Any]] = {}


def _type_hints(kind: type) -> dict[str, Any]:
    if kind not in _HINTS:
        _HINTS[kind] = typing.get_type_hints(kind)
    return _HINTS[kind]


# ---------------------------------------------------------------------------------------------- study sections
def _plain(obj: Any) -> Any:
    """A record's JSON-ready form: dataclasses and tuples unfolded (what results.json stores)."""
    if hasattr(obj, "to_dict"):
        return obj.to_dict()
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    return obj


@dataclass(frozen=True)
class ThresholdRecord:
    """An ankle threshold (:class:`kneewalker.study.Threshold`) in N m, with the walking limit over the peak."""

    walks_at: float
    fails_at: float
    tolerance: float
    evaluations: int
    fraction_of_peak: float

    def to_dict(self) -> dict[str, Any]:
        """The record as JSON-ready dictionaries."""
        return asdict(self)


@dataclass(frozen=True)
class ControllerThresholds:
    """One controller's ankle thresholds: the limit that still walks one step, and the one that walks them all."""

    one_step: ThresholdRecord
    all_steps: ThresholdRecord

    def to_dict(self) -> dict[str, Any]:
        """The record as JSON-ready dictionaries."""
        return asdict(self)


@dataclass(frozen=True)
class ClockThresholds:
    """Each controller's unlimited peak ankle torque (N m) and its thresholds for one step and all the steps."""

    clock: str
    peak: dict[str, float]
    thresholds: dict[str, ControllerThresholds]

    def to_dict(self) -> dict[str, Any]:
        """The record as JSON-ready dictionaries."""
        return {"clock": self.clock, "peak": dict(self.peak), "thresholds": _plain(self.thresholds)}


@dataclass(frozen=True)
class SweepCell:
    """One controller at one ankle limit (N m) of the sweep."""

    limit: float
    steps_completed: int
    failure: str | None
    max_error: float

    def to_dict(self) -> dict[str, Any]:
        """The record as JSON-ready dictionaries."""
        return asdict(self)


@dataclass(frozen=True)
class SweepRow:
    """The sweep at one ankle limit, a fraction of each controller's own unlimited peak."""

    fraction: float
    cells: dict[str, SweepCell]

    def to_dict(self) -> dict[str, Any]:
        """The record as JSON-ready dictionaries (the cells beside the fraction, keyed by controller)."""
        return {"fraction": self.fraction, **_plain(self.cells)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SweepRow:
        """The row from :meth:`to_dict`'s dictionary."""
        return cls(data["fraction"], {c: build_record(SweepCell, cell) for c, cell in data.items() if c != "fraction"})


@dataclass(frozen=True)
class AnkleSection:
    """The ankle-limit experiments: peaks and limits (N m), the sweep, the thresholds on both clocks.

    Attributes:
        peak: N m, each controller's unlimited peak ankle torque.
        limited_fraction, no_step_fraction: the paper's "99" and "95" as fractions of the peak.
        limited_limit, no_step_limit: N m, those limits per controller.
        sweep: the steps walked at each fraction of the peak.
        thresholds: per controller, its thresholds for one step and for all the steps.
        other_clock: the peaks and thresholds on the other control clock (None in files written before it).
    """

    peak: dict[str, float]
    limited_fraction: float
    limited_limit: dict[str, float]
    no_step_fraction: float
    no_step_limit: dict[str, float]
    sweep: tuple[SweepRow, ...]
    thresholds: dict[str, ControllerThresholds]
    other_clock: ClockThresholds | None = None

    def to_dict(self) -> dict[str, Any]:
        """The record as JSON-ready dictionaries."""
        data = {"peak": dict(self.peak), "limited_fraction": self.limited_fraction,
                "limited_limit": dict(self.limited_limit), "no_step_fraction": self.no_step_fraction,
                "no_step_limit": dict(self.no_step_limit), "sweep": _plain(self.sweep),
                "thresholds": _plain(self.thresholds)}
        if self.other_clock is not None:
            data["other_clock"] = self.other_clock.to_dict()
        return data

    def row_at(self, fraction: float) -> SweepRow | None:
        """The sweep's row at ``fraction`` of the peaks (None when the sweep did not try it)."""
        return next((row for row in self.sweep if row.fraction == fraction), None)


@dataclass(frozen=True)
class FloquetRecord:
    """A closed loop's Floquet multipliers (:class:`kneewalker.study.Floquet`), as results.json keeps them."""

    max_modulus: float
    fixed_point_residual: float
    epsilon: float
    multipliers_abs: tuple[float, ...]
    fixed_point: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        """The record as JSON-ready dictionaries."""
        return {**asdict(self), "multipliers_abs": list(self.multipliers_abs), "fixed_point": list(self.fixed_point)}


@dataclass(frozen=True)
class HZDRun:
    """One HZD walk: its condition, steps, the largest virtual-constraint output (rad), torques (N m), energy (J)."""

    title: str
    steps_requested: int
    steps_completed: int
    failure: str | None
    max_output: float
    max_abs_torque: list[float]
    energy_per_step: float
    max_ankle_torque: float

    def to_dict(self) -> dict[str, Any]:
        """The record as JSON-ready dictionaries."""
        return asdict(self)
