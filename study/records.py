"""Typed records of the study: conditions, scenarios and their outcomes.

A :class:`Scenario` is one controller under one :class:`Condition` for a
number of steps; its :class:`Outcome` is the summary of the run. In
``results.json`` outcomes are stored under ``Scenario.key``
(``"ctm/unlimited/4"``), a serialisation detail that nothing else parses.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from kneewalker.walker.result import SimResult


@dataclass(frozen=True)
class Condition:
    """What a scenario changes with respect to the nominal, unlimited walk.

    Attributes:
        name: stable identifier (results.json keys and figure names).
        title: human-readable, for the report.
        ankle_fraction: ankle torque limit as a fraction of the controller's own
            unlimited peak ankle torque; None = no limit.
        mass_scale: the plant's masses and inertias relative to the controller's model.
    """

    name: str
    title: str
    ankle_fraction: float | None = None
    mass_scale: float = 1.0


def mass_condition(scale: float) -> Condition:
    """The plant with every mass and inertia scaled by ``scale`` (named ``mass_090`` for 0.9)."""
    return Condition(f"mass_{round(100 * scale):03d}", f"plant masses at {100 * scale:.0f}%", mass_scale=scale)


def ankle_condition(fraction: float) -> Condition:
    """The ankle limited to ``fraction`` of the unlimited peak (named ``ankle_0.95`` for 0.95)."""
    return Condition(f"ankle_{fraction:.2f}", f"ankle limit {100 * fraction:.0f}% of peak", ankle_fraction=fraction)


UNLIMITED = Condition("unlimited", "no torque limit")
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


@dataclass(frozen=True)
class Outcome:
    """The summary of one run kept by sweeps and the report (per-joint lists: ankle, stance knee, hip, swing knee).

    Errors in rad, torques in N m, chatter in N m/s, energies in J, forces in N, times in s.
    ``per_step_early_error`` and ``per_step_late_error`` are the largest error norms
    in the first 20% and the last 10% of each step: the rise after an impact and the decay.
    ``saturated_samples`` counts the control periods in which the simulator clipped the
    commanded torques to their limits.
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

    @classmethod
    def of(cls, result: SimResult) -> Outcome:
        """Summarize a simulated walk."""
        m = result.metrics()
        steps = result.step_slices()
        norms = [np.linalg.norm(result.error[s], axis=1) for s in steps]
        return cls(
            steps_completed=m["steps_completed"], steps_requested=m["steps_requested"], failure=m["failure"],
            failure_time=m["failure_time"], failure_detail=None if result.failure is None else result.failure.detail,
            max_abs_error=m["max_abs_error"], rms_error=m["rms_error"], max_abs_torque=m["max_abs_torque"],
            chatter=m["chatter"], energy_per_step=m["energy_per_step"], min_normal_force=m["min_normal_force"],
            max_friction_ratio=m["max_friction_ratio"], stance_foot_pulled=m["stance_foot_pulled"],
            wall_time=m["wall_time"], simulated_time=result.duration,
            saturated_samples=int(result.info.get("saturated_samples", 0)),
            per_step_max_error=[float(np.abs(result.error[s]).max()) for s in steps],
            per_step_early_error=[float(n[: max(1, len(n) // 5)].max()) for n in norms],
            per_step_late_error=[float(n[-max(1, len(n) // 10):].max()) for n in norms],
            impacts=[{"time": e.time, "energy_lost": e.energy_lost, "impulse": list(e.impulse)}
                     for e in result.impacts])

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Outcome:
        """From :meth:`to_dict` output (as stored in results.json); extra keys are ignored."""
        return cls(**{f.name: data[f.name] for f in fields(cls)})

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return asdict(self)

    @property
    def max_error(self) -> float:
        """rad, the largest tracking error over every joint."""
        return max(self.max_abs_error)


class StudyResults:
    """Typed read access to a results dictionary (the content of ``results.json``)."""

    def __init__(self, results: dict[str, Any]):
        self.raw = results
        self.steps: int = results["settings"]["steps"]
        self.long_steps: int = results["settings"]["long_steps"]

    def outcome(self, controller: str, condition: Condition, steps: int | None = None) -> Outcome:
        """The outcome of ``controller`` under ``condition`` for ``steps`` (default: the paper's number)."""
        scenario = Scenario(controller, condition, self.steps if steps is None else steps)
        return Outcome.from_dict(self.raw["scenarios"][scenario.key])
