"""Human-like timing: the two-domain step (double support, then single support) beside the one-domain gaits and
the normative speed class, and the paper's controllers tracking it.

The one-domain walker passes its weight from foot to foot in an instant; a person at the very slow speed spends 36%
of the cycle in double support. Planned over two domains (:mod:`kneewalker.planning.two_domain_nlp`) with the
class's share of double support, the step can follow the class's curves in time as well as in phase. This module
plans the comparison and tabulates it: per gait the double-support share, the gait profile score time- and
phase-normalised (deg), the hip and knee moments' RMS deviation from the class (N m/kg), the torque effort and the
peak stance-knee torque per kg; then CTM, SMC and the QP walk the human two-domain step on the 90%, 100% and 110%
plants (:class:`TrackingRow`). ``kneewalker reproduce --human-timing`` runs it as a section of the study, with its
claim rows; the site's method page shows the same tables.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from kneewalker.planning import Gait, GaitOptions, gait_profile, optimize_gait
from kneewalker.planning.human import normative_class, torque_effort
from kneewalker.planning.two_domain_gait import TwoDomainGait
from kneewalker.planning.two_domain_nlp import TwoDomainOptions, optimize_two_domain_gait
from kneewalker.study.scenarios import StudyContext, run_scenario
from kneewalker.walker import Biped

#: The weight of the time-normalised human cost in the comparison's two-domain gait (the one-domain default,
#: 0.03, is tuned for the phase-normalised cost and leaves the two-domain step far from the class in time).
TIMING_HUMAN_WEIGHT = 10.0
#: The floor's friction coefficient both feet's forces are planned within.
TIMING_FRICTION = 1.0
#: Who tracks the human two-domain step, and on which plants (masses and inertias relative to the model).
TRACKING_CONTROLLERS: tuple[str, ...] = ("ctm", "smc", "qp")
TRACKING_MASS_SCALES: tuple[float, ...] = (0.9, 1.0, 1.1)
#: deg, the time-normalised gait profile score the human two-domain step is to reach at most.
GPS_TARGET = 6.0


@dataclass(frozen=True)
class TimingRow:
    """One gait against the class.

    Attributes:
        label: which gait.
        double_support: the share of the cycle with both feet down.
        gps_time, gps_phase: deg, the gait profile score time- and phase-normalised.
        knee_moment, hip_moment: N m/kg, the RMS deviation of the moments from the class's mean, phase-normalised.
        torque_effort: N^2 m^2, the mean squared torque over the step (all five torques in double support).
        peak_knee_per_kg: N m/kg, the stance knee's peak torque.
    """

    label: str
    double_support: float
    gps_time: float
    gps_phase: float
    knee_moment: float
    hip_moment: float
    torque_effort: float
    peak_knee_per_kg: float


@dataclass(frozen=True)
class TrackingRow:
    """One controller walking the human two-domain step on one plant.

    Attributes:
        controller: "ctm", "smc" or "qp".
        mass_scale: the plant's masses and inertias relative to the controller's model.
        steps_requested, steps_completed: steps asked for and walked.
        failure: why the walk ended early (None if it did not).
        double_supports: how many double supports the walk went through (each strike's into one, but a strike that
            lifts the trailing foot faster than the separation threshold).
        max_error: rad, the largest tracking error.
        peak_torque: N m, the largest joint torque; peak_push_off: N m, the trailing ankle's largest.
        liftoff_delay: s, the largest |lift-off time - planned| over the double supports (0 if none).
    """

    controller: str
    mass_scale: float
    steps_requested: int
    steps_completed: int
    failure: str | None
    double_supports: int
    max_error: float
    peak_torque: float
    peak_push_off: float
    liftoff_delay: float

    @property
    def walked(self) -> bool:
        """Every requested step walked."""
        return self.failure is None and self.steps_completed >= self.steps_requested


@dataclass(frozen=True)
class HumanTiming:
    """The human-like timing section: the gaits against the class, and the tracking of the human two-domain step.

    Attributes:
        speed_class: the normative class compared with; class_double_support: its share of the cycle.
        weight: the human cost's weight of the two-domain human step; friction: the floor's mu it is planned on.
        rows: the gaits (:class:`TimingRow`), the two-domain human step last.
        tracking: the walks (:class:`TrackingRow`).
    """

    speed_class: str
    class_double_support: float
    weight: float
    friction: float
    rows: tuple[TimingRow, ...]
    tracking: tuple[TrackingRow, ...] = field(default_factory=tuple)

    @property
    def human(self) -> TimingRow:
        """The two-domain human step's row."""
        return self.rows[-1]

    def baseline(self) -> TimingRow:
        """Today's human-like gait: the one-domain gait with the human cost."""
        return next(r for r in self.rows if r.double_support == 0.0 and "human" in r.label)

    def to_dict(self) -> dict[str, Any]:
        """The section as JSON-ready dictionaries."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> HumanTiming:
        """A section from :meth:`to_dict`'s dictionary."""
        return cls(data["speed_class"], float(data["class_double_support"]), float(data["weight"]),
                   float(data["friction"]), tuple(TimingRow(**r) for r in data["rows"]),
                   tuple(TrackingRow(**r) for r in data.get("tracking", [])))


def timing_row(label: str, gait: Gait | TwoDomainGait, biped: Biped, speed_class: str) -> TimingRow:
    """:class:`TimingRow` of a one- or two-domain gait against ``speed_class``."""
    time_profile = gait_profile(gait, biped, "time", speed_class)
    phase_profile = gait_profile(gait, biped, "phase", speed_class)
    if isinstance(gait, TwoDomainGait):
        share, effort, knee = gait.double_support_fraction, gait.torque_cost(), gait.peak_torques()["stance knee"]
    else:
        share, effort, knee = 0.0, torque_effort(gait), float(abs(gait.grid_T[:, 1]).max())
    return TimingRow(label, share, time_profile.gps, phase_profile.gps, phase_profile.moments[1].rms,
                     phase_profile.moments[0].rms, effort, knee / biped.total_mass)


def tracking_rows(biped: Biped, gait: TwoDomainGait, steps: int = 4,
                  controllers: tuple[str, ...] = TRACKING_CONTROLLERS,
                  mass_scales: tuple[float, ...] = TRACKING_MASS_SCALES) -> tuple[TrackingRow, ...]:
    """Each controller walking ``gait`` ``steps`` steps on each plant (the Python path: a two-domain walk's)."""
    context = StudyContext(biped, gait)
    rows = []
    for controller in controllers:
        for scale in mass_scales:
            result = run_scenario(context, controller, steps=steps, mass_scale=scale)
            delays = [abs(e.liftoff_delay) for e in result.double_supports]
            rows.append(TrackingRow(controller, scale, steps, result.steps_completed,
                                    None if result.failure is None else result.failure.reason,
                                    len(result.double_supports), float(np.abs(result.error).max()),
                                    float(np.abs(result.T).max()), float(np.abs(result.push_off).max()),
                                    max(delays, default=0.0)))
    return tuple(rows)


def human_timing(biped: Biped, one_domain: Gait, speed_class: str = "very_slow", *,
                 weight: float = TIMING_HUMAN_WEIGHT, friction: float = TIMING_FRICTION, steps: int = 4,
                 progress: Callable[[str], None] | None = None) -> tuple[HumanTiming, TwoDomainGait]:
    """Plan the comparison's gaits from ``one_domain`` and walk the human two-domain step.

    The gaits: ``one_domain``; the one-domain gait with the human cost at ``weight``; the two-domain steps with the
    class's double support, torque cost and human cost (time-normalised) at ``weight``, both feet within
    ``friction``. Returns the section and the human two-domain step.
    """
    def say(message: str) -> None:
        if progress is not None:
            progress(message)

    norm = normative_class(speed_class)
    share = norm.double_support_fraction
    base = dict(step_time=one_domain.step_time, step_length=one_domain.step_length, friction=friction)
    say(f"      planning the two-domain steps ({100 * share:.0f}% of the cycle in double support) ...")
    torque = optimize_two_domain_gait(biped, TwoDomainOptions(GaitOptions(**base), share), initial_guess=one_domain)
    human_options = GaitOptions(**base, cost="human", human_weight=weight, human_class=speed_class)
    one_human = optimize_gait(biped, human_options)
    human = optimize_two_domain_gait(biped, TwoDomainOptions(human_options, share), initial_guess=one_human)
    rows = (timing_row(f"one domain ({one_domain.cost} cost)", one_domain, biped, speed_class),
            timing_row(f"one domain, human cost (weight {weight:g})", one_human, biped, speed_class),
            timing_row("two domains, torque cost", torque, biped, speed_class),
            timing_row(f"two domains, human cost (weight {weight:g}, time-normalised)", human, biped, speed_class))
    say(f"      CTM, SMC and the QP walking it {steps} steps on the "
        f"{', '.join(f'{100 * s:.0f}%' for s in TRACKING_MASS_SCALES)} plants ...")
    tracking = tracking_rows(biped, human, steps)
    return HumanTiming(speed_class, share, weight, friction, rows, tracking), human


def timing_table(section: HumanTiming) -> str:
    """The gaits against the class as a Markdown table, the class's own double support first."""
    lines = [f"The {section.speed_class.replace('_', ' ')} class spends {100 * section.class_double_support:.1f}% "
             "of the cycle in double support.", "",
             "| gait | double support (% of cycle) | GPS time (deg) | GPS phase (deg) | knee moment RMS (N m/kg) "
             "| hip moment RMS (N m/kg) | torque effort (N² m²) | peak stance knee (N m/kg) |",
             "|---|---|---|---|---|---|---|---|"]
    lines += [f"| {r.label} | {100 * r.double_support:.0f} | {r.gps_time:.2f} | {r.gps_phase:.2f} | "
              f"{r.knee_moment:.3f} | {r.hip_moment:.3f} | {r.torque_effort:.4g} | {r.peak_knee_per_kg:.2f} |"
              for r in section.rows]
    return "\n".join(lines)


def tracking_table(section: HumanTiming) -> str:
    """The walks of the human two-domain step as a Markdown table."""
    lines = ["| controller | plant | steps | double supports | max error (rad) | peak torque (N m) "
             "| peak push-off (N m) | lift-off vs plan (ms) |", "|---|---|---|---|---|---|---|---|"]
    for r in section.tracking:
        steps = f"{r.steps_completed} of {r.steps_requested}" + ("" if r.failure is None else f" ({r.failure})")
        lines.append(f"| {r.controller.upper()} | {100 * r.mass_scale:.0f}% | {steps} | {r.double_supports} | "
                     f"{r.max_error:.4f} | {r.peak_torque:.0f} | {r.peak_push_off:.0f} | "
                     f"{1000 * r.liftoff_delay:.1f} |")
    return "\n".join(lines)


def report_lines(section: HumanTiming) -> list[str]:
    """The section of the study's report (Markdown lines)."""
    human, baseline = section.human, section.baseline()
    walked = sum(r.walked for r in section.tracking)
    return ["## Human-like timing (beyond the paper)", "",
            f"A step over two contact domains, double support then single support, with the "
            f"{section.speed_class.replace('_', ' ')} class's share of double support, the human cost time-"
            f"normalised at weight {section.weight:g}, both feet within mu {section.friction:g}. Its gait profile "
            f"score is {human.gps_time:.2f} deg time-normalised against {baseline.gps_time:.2f} deg for the "
            f"one-domain human-like gait (target {GPS_TARGET:g}); its knee moment deviates by {human.knee_moment:.3f} "
            f"N m/kg RMS (the one-domain gait's {baseline.knee_moment:.3f}). {walked} of {len(section.tracking)} "
            "walks below complete every step.", "", timing_table(section), "", tracking_table(section), ""]
