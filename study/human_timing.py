"""Human-like timing: the two-domain step (double support, then single support) beside the one-domain gait and the
normative speed class.

The one-domain walker passes its weight from foot to foot in an instant; a person at the very slow speed spends 36%
of the cycle in double support. Planned over two domains (:mod:`kneewalker.planning.two_domain_nlp`) with the
class's share of double support, the step can follow the class's curves in time as well as in phase. This module
plans the comparison and tabulates it: per gait the double-support share, the gait profile score time- and
phase-normalised (deg), the hip and knee moments' RMS deviation from the class (N m/kg), the torque effort and the
peak stance-knee torque per kg.
"""

from __future__ import annotations

from dataclasses import dataclass

from kneewalker.planning import Gait, GaitOptions, gait_profile
from kneewalker.planning.human import NormativeClass, normative_class, torque_effort
from kneewalker.planning.two_domain_gait import TwoDomainGait
from kneewalker.planning.two_domain_nlp import TwoDomainOptions, optimize_two_domain_gait
from kneewalker.walker import Biped

#: The weight of the time-normalised human cost in the comparison's two-domain gait (the one-domain default,
#: 0.03, is tuned for the phase-normalised cost and leaves the two-domain step far from the class in time).
TIMING_HUMAN_WEIGHT = 1.0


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


def human_timing(biped: Biped, one_domain: Gait, speed_class: str = "very_slow",
                 weight: float = TIMING_HUMAN_WEIGHT) -> tuple[NormativeClass, list[TimingRow], TwoDomainGait]:
    """Plan the two-domain steps with the class's double support from ``one_domain`` (torque cost, then the
    time-normalised human cost at ``weight``) and compare the three gaits; returns the class, the rows and the
    human two-domain step."""
    norm = normative_class(speed_class)
    options = GaitOptions(step_time=one_domain.step_time, step_length=one_domain.step_length)
    torque = optimize_two_domain_gait(biped, TwoDomainOptions(options, norm.double_support_fraction),
                                      initial_guess=one_domain)
    human_options = GaitOptions(step_time=one_domain.step_time, step_length=one_domain.step_length, cost="human",
                                human_weight=weight, human_class=speed_class)
    human = optimize_two_domain_gait(biped, TwoDomainOptions(human_options, norm.double_support_fraction),
                                     initial_guess=one_domain)
    rows = [timing_row(f"one domain ({one_domain.cost} cost)", one_domain, biped, speed_class),
            timing_row("two domains, torque cost", torque, biped, speed_class),
            timing_row(f"two domains, human cost (weight {weight:g}, time-normalised)", human, biped, speed_class)]
    return norm, rows, human


def timing_table(norm: NormativeClass, rows: list[TimingRow]) -> str:
    """The comparison as a Markdown table, the class's own double support first."""
    lines = [f"The {norm.name.replace('_', ' ')} class spends {100 * norm.double_support_fraction:.1f}% of the cycle "
             "in double support.", "",
             "| gait | double support (% of cycle) | GPS time (deg) | GPS phase (deg) | knee moment RMS (N m/kg) "
             "| hip moment RMS (N m/kg) | torque effort (N² m²) | peak stance knee (N m/kg) |",
             "|---|---|---|---|---|---|---|---|"]
    lines += [f"| {r.label} | {100 * r.double_support:.0f} | {r.gps_time:.2f} | {r.gps_phase:.2f} | "
              f"{r.knee_moment:.3f} | {r.hip_moment:.3f} | {r.torque_effort:.4g} | {r.peak_knee_per_kg:.2f} |"
              for r in rows]
    return "\n".join(lines)
