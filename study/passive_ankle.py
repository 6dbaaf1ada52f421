"""The study's passive-ankle section: hybrid zero dynamics where the fully actuated controllers need the ankle.

The paper concludes that CTM and SMC "become unable to finish even a single
step" once the ankle torque is limited, and names a controller for the
underactuated walker as future work. This section measures one: HZD
(:class:`kneewalker.control.HybridZeroDynamics`) on a passive-ankle gait with
virtual constraints (``optimize_gait(passive_ankle=True, virtual_constraint_degree=6)``).

* HZD walks with the ankle limited to 0 N m (its ankle torque is identically
  0 anyway), over the paper's steps and the long runs, and with the plant's
  masses at 90% and 110%; CTM, SMC and the QP at 0 N m come from the ankle
  sweep, extended down to 0.
* Stability twice: the restricted Poincaré map of the zero dynamics
  (:func:`kneewalker.control.zero_dynamics_orbit`, whose fixed point is checked
  against the gait's periodic state) and the Floquet multipliers of the full
  1 kHz closed loop.
* The basin: walks started off the orbit, faster or slower and off the
  constraint manifold, and whether they return to the periodic walk.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from kneewalker.study.controllers import HZD
from kneewalker.study.records import Condition, FloquetRecord, HZDRun, mass_condition
from kneewalker.study.scenarios import run_scenario
from kneewalker.walker.settings import Backend, WalkSettings

#: The basin's starts: ds/dt after the impact relative to the orbit's, and a rotation of the swing leg (rad:
#: both swing links' absolute angles offset, the swing knee unchanged) off the constraint manifold.
BASIN_SPEEDS = (0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4)
BASIN_OFFSETS = (0.0, 0.025, 0.05, 0.075, 0.1)
#: A start has converged when its distance to the periodic walk's state shrank by this factor (or below
#: :data:`SETTLED`) over the walk.
CONTRACTION = 0.1
#: rad (and rad/s), a start whose distance to the periodic walk falls below this has settled.
SETTLED = 1e-4


def zero_ankle_mass(scale: float) -> Condition:
    """The plant with masses and inertias at ``scale`` and the ankle limited to 0 N m."""
    base = mass_condition(scale)
    return Condition(f"{base.name}_ankle_zero", f"{base.title}, no ankle torque", 0.0, scale)


def plan_hzd_gait(urdf: str, backend: Backend = "auto") -> dict:
    """The default HZD gait of the walker at ``urdf`` as a gait dictionary (a picklable task for a worker).

    A one-step walk on ``backend`` follows, so that a compiled HZD loop is built (and cached) while the
    rest of the study runs, not when the HZD runs need it.
    """
    from kneewalker.planning import DEFAULT_HZD_DEGREE, GaitOptions, optimize_gait
    from kneewalker.study.scenarios import StudyContext
    from kneewalker.walker.biped import Biped

    biped = Biped.from_urdf(urdf)
    gait = optimize_gait(biped, GaitOptions.similar(biped), passive_ankle=True,
                         virtual_constraint_degree=DEFAULT_HZD_DEGREE)
    run_scenario(StudyContext(biped, gait, WalkSettings(backend)), HZD, steps=1, ankle_limit=0.0)
    return gait.to_dict()


@dataclass(frozen=True)
class OrbitSummary:
    """The zero dynamics' periodic orbit (:class:`kneewalker.control.ZeroDynamicsOrbit`) beside the gait's own.

    Attributes:
        multiplier, exists, s_dot_start, s_dot_end, impact_ratio, flow, step_time, min_s_dot, invariance_error:
            the orbit's (see :func:`kneewalker.control.zero_dynamics_orbit`; rates in 1/s, times in s).
        gait_s_dot_start: 1/s, the gait's phase rate after its impact.
        gait_step_time: s.
        fixed_point_vs_gait: the orbit's post-impact phase rate against the gait's, relative.
    """

    multiplier: float
    exists: bool
    s_dot_start: float
    s_dot_end: float
    impact_ratio: float
    flow: tuple[float, ...]
    step_time: float
    min_s_dot: float
    invariance_error: float
    gait_s_dot_start: float
    gait_step_time: float
    fixed_point_vs_gait: float

    def to_dict(self) -> dict:
        """As results.json stores it."""
        return {**asdict(self), "flow": list(self.flow)}


def orbit_summary(biped, gait) -> OrbitSummary:
    """The zero dynamics' orbit and restricted Poincaré map, beside the gait's own periodic phase rate."""
    from kneewalker.control import zero_dynamics_orbit

    vc = gait.virtual_constraints

    def impact(q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        after = biped.impact(q, v)
        return after.q, after.v

    orbit = zero_dynamics_orbit(biped.dynamics_model("absolute"), vc, impact)
    gait_rate = float(vc.phase_weights @ gait.grid_v[0]) / vc.span
    return OrbitSummary(orbit.multiplier, orbit.exists, orbit.s_dot_start, orbit.s_dot_end, orbit.impact_ratio,
                        tuple(orbit.flow), orbit.step_time, orbit.min_s_dot, orbit.invariance_error, gait_rate,
                        gait.step_time, abs(orbit.s_dot_start - gait_rate) / gait_rate)


#: The outputs (stance thigh, swing thigh, swing shank) a swing-leg rotation moves.
SWING_LEG = np.array([0.0, 1.0, 1.0])


def basin_start(constraints, s_dot: float, speed_scale: float, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """A start at ``speed_scale`` times the orbit's phase rate ``s_dot`` (1/s), the swing leg ``offset`` rad off.

    The phase and the stance leg stay on the orbit's post-impact configuration.
    """
    q, v = constraints.manifold_state(0.0, s_dot * speed_scale)
    return q + constraints.configuration(0.0, offset * SWING_LEG), v


@dataclass(frozen=True)
class BasinStart:
    """One start of the basin probe: how far it began from the periodic walk and how far it ended (8-vector norms
    of the absolute post-impact state), after how many steps, and whether it converged."""

    speed_scale: float
    offset: float
    steps_completed: int
    failure: str | None
    start_distance: float
    end_distance: float
    converged: bool

    def to_dict(self) -> dict:
        """The start as a JSON-ready dictionary."""
        return asdict(self)


@dataclass(frozen=True)
class HZDGaitSummary:
    """The passive-ankle gait: its virtual constraints' Bézier degree and dictionary, its mesh (segments after
    refinements), replay error (rad), planning time (s) and IPOPT iterations over every pass, peak torques (N m)."""

    degree: int
    segments: int
    refinements: int
    replay_error: float
    seconds: float
    iterations_total: int
    peak_torque: tuple[float, ...]
    virtual_constraints: dict[str, Any]


@dataclass(frozen=True)
class HZDSection:
    """The passive-ankle section of the study: the HZD gait, its walks, its orbit and stability, the basin.

    Attributes:
        omega_n: rad/s, HZD's output bandwidth.
        basin_steps: the steps each basin start walks.
    """

    gait: HZDGaitSummary
    omega_n: float
    runs: tuple[HZDRun, ...]
    orbit: OrbitSummary
    floquet: FloquetRecord
    basin: tuple[BasinStart, ...]
    basin_steps: int

    def to_dict(self) -> dict:
        """The section as JSON-ready dictionaries."""
        return {"gait": asdict(self.gait), "omega_n": self.omega_n, "runs": [r.to_dict() for r in self.runs],
                "orbit": self.orbit.to_dict(), "floquet": self.floquet.to_dict(),
                "basin": [b.to_dict() for b in self.basin], "basin_steps": self.basin_steps}


def basin_task(context, speed_scale: float, offset: float, steps: int, s_dot: float,
               fixed_point: list[float]) -> BasinStart:
    """One start of the basin probe (a worker task): walk ``steps`` steps, compare with the periodic walk."""
    q0, v0 = basin_start(context.gait.virtual_constraints, s_dot, speed_scale, offset)
    r = run_scenario(context, HZD, steps=steps, ankle_limit=0.0, q0=q0, v0=v0)
    x_star = np.asarray(fixed_point, dtype=float)
    start = float(np.linalg.norm(np.concatenate((q0, v0)) - x_star))
    walked = r.steps_completed >= steps
    end = float(np.linalg.norm(np.concatenate((r.q[-1], r.v[-1])) - x_star)) if walked else float("nan")
    converged = bool(walked and (end <= CONTRACTION * start or end < SETTLED))
    return BasinStart(speed_scale, offset, r.steps_completed, None if r.failure is None else r.failure.reason, start,
                      end, converged)


def render_section(section: HZDSection, steps: int, long_steps: int,
                   cost_of_transport: dict[str, float]) -> list[str]:
    """The report's passive-ankle section (markdown lines), with each nominal walk's cost of transport (the
    paper's controllers over ``steps``, HZD over ``long_steps``)."""
    g, orbit, floquet = section.gait, section.orbit, section.floquet
    lines = ["## Walking with a passive ankle: hybrid zero dynamics", "",
             f"Gait: passive ankle (torque fixed at 0 in the NLP), virtual constraints of Bézier degree "
             f"{g.degree} in the hip-over-foot phase; {g.segments} segments after {g.refinements} "
             f"refinements, replay error {g.replay_error:.1e} rad, planned in {g.seconds:.2f} s "
             f"({g.iterations_total} IPOPT iterations over every pass); peak torques "
             f"{' / '.join(f'{x:.1f}' for x in g.peak_torque)} N m. HZD enforces the constraints by input-output "
             f"linearization (output omega_n {section.omega_n:.0f} rad/s); its ankle torque is identically 0 and "
             "every HZD run below also limits it to 0 N m.", "",
             "| run | steps | failure | largest output y, rad | max torque N m | energy per step J |",
             "|---|---|---|---|---|---|"]
    for row in section.runs:
        lines.append(f"| {row.title}, {row.steps_requested} steps | {row.steps_completed} | "
                     f"{row.failure or '-'} | {row.max_output:.2e} | "
                     f"{' / '.join(f'{x:.1f}' for x in row.max_abs_torque)} | {row.energy_per_step:.1f} |")
    lines += ["", "Stability of the periodic walk:", "",
              f"- restricted Poincaré map of the zero dynamics: multiplier **{orbit.multiplier:.3f}** "
              f"({'stable' if orbit.multiplier < 1 and orbit.exists else 'not stable'}); impact ratio of the "
              f"phase rate {orbit.impact_ratio:.3f}; fixed point ds/dt = {orbit.s_dot_start:.4f} 1/s after "
              f"the impact against the gait's {orbit.gait_s_dot_start:.4f} (relative difference "
              f"{orbit.fixed_point_vs_gait:.1e}); orbit step time {orbit.step_time:.4f} s against the gait's "
              f"{orbit.gait_step_time:.2f} s; impact invariance error {orbit.invariance_error:.1e}.",
              f"- full closed loop at 1 kHz: largest Floquet multiplier **{floquet.max_modulus:.3f}** "
              f"(next {', '.join(f'{m:.3f}' for m in floquet.multipliers_abs[1:4])}; fixed-point residual "
              f"{floquet.fixed_point_residual:.1e}). The zero dynamics' multiplier is the limit of fast output "
              "dynamics on a fast clock; the 1 kHz zero-order hold moves the closed loop's away from it.", ""]
    basin = section.basin
    speeds = sorted({b.speed_scale for b in basin})
    offsets = sorted({b.offset for b in basin})
    cell = {(b.speed_scale, b.offset): b for b in basin}
    converged = sum(b.converged for b in basin)
    lines += [f"Basin: {converged} of {len(basin)} starts return to the periodic walk within {section.basin_steps} "
              f"steps (their distance to it shrinks at least {1 / CONTRACTION:.0f}-fold). Starts: ds/dt after the "
              "impact scaled from the orbit's (columns), the swing leg rotated off the constraint manifold (rows, rad; "
              "the swing knee unchanged). "
              "Cells: steps walked, * when converged.", "",
              "| offset \\ ds/dt scale | " + " | ".join(f"{x:.2f}" for x in speeds) + " |",
              "|---|" + "---|" * len(speeds)]
    for off in offsets:
        lines.append(f"| {off:+.3f} | " + " | ".join(
            f"{cell[(sp, off)].steps_completed}{'*' if cell[(sp, off)].converged else ''}" for sp in speeds)
            + " |")
    if cost_of_transport:
        lines += ["", "Cost of transport (positive actuator work per weight and distance, nominal walks: the paper's "
                  f"controllers over {steps} steps unlimited, HZD over {long_steps} steps): "
                  + ", ".join(f"{c.upper()} {v:.3f}" for c, v in cost_of_transport.items()) + ".", ""]
    return lines
