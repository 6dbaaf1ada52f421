"""The paper's future work, measured: feet that slip, and a second-order sliding mode for the passive ankle.

``reproduce --future-work`` adds this section to the study (it does not fit the 10 s of the paper's own):

* the smallest floor friction mu (mu_k = mu) each controller needs to walk the long runs' steps, by bisection
  like the ankle thresholds: CTM, SMC and QP on the paper's gait, HZD and the second-order sliding mode
  (``hzd-smc``) on the passive-ankle gait, and CTM, SMC and QP on a gait planned inside the cone at
  :data:`PLANNED_FRICTION`;
* the same walks on floors of :data:`FLOORS`: steps walked, slides, slip and the energy friction took;
* the second-order sliding mode beside HZD on plants with mass errors (:data:`MASS_ERRORS`, rolling foot): steps,
  the virtual constraints' largest output, peak torques and chatter; and the paper's first-order SMC with the
  ankle at 0 N m, where both would apply.

Every walk is one task on the study's worker pool.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from kneewalker.study.controllers import CONTROLLERS, HZD, HZD_SMC
from kneewalker.study.parallel import Payload, call_with_context, map_tasks
from kneewalker.study.scenarios import bisect_walking, run_scenario

#: The floors every controller walks on (mu = mu_k), in the report's table.
FLOORS = (1.0, 0.6, 0.4, 0.3, 0.2)
#: The scan of floors behind the figure and the claim: whether a walk holds on every floor from some mu up.
SCAN = tuple(round(0.05 * k, 2) for k in range(13))
#: The cone the friction-aware gait is planned inside (``kneewalker gait --friction 0.3``).
PLANNED_FRICTION = 0.3
#: The bisection's upper bracket and its width.
FRICTION_HIGH, FRICTION_TOLERANCE = 1.5, 0.01
#: Plant mass scales of the second-order sliding mode's comparison with HZD (rolling foot).
MASS_ERRORS = (0.8, 0.9, 1.0, 1.1, 1.2)
#: Which gait each walk tracks: the paper's, the passive-ankle one, or the one planned inside the cone.
PAPER_GAIT, PASSIVE_GAIT, PLANNED_GAIT = "paper", "passive ankle", f"planned at mu {PLANNED_FRICTION:g}"
PASSIVE = (HZD, HZD_SMC)


@dataclass(frozen=True)
class FloorRun:
    """One walk on a floor: steps, why it stopped, and how much the stance foot slid.

    Attributes:
        controller, gait: who walked which gait (:data:`PAPER_GAIT`, :data:`PASSIVE_GAIT`, :data:`PLANNED_GAIT`).
        friction: mu (= mu_k).
        slides: the stance foot's slides (see :class:`kneewalker.walker.Metrics`).
        slip_distance: m, their total slip.
        sliding_energy: J, the work friction took.
        sliding_impacts: heel strikes that slid.
        max_error: rad, the largest tracking error of any joint.
    """

    controller: str
    gait: str
    friction: float
    steps_requested: int
    steps_completed: int
    failure: str | None
    slides: int
    slip_distance: float
    sliding_energy: float
    sliding_impacts: int
    max_error: float


@dataclass(frozen=True)
class FrictionThreshold:
    """The smallest mu (by bisection) at which a controller walks all the steps.

    The bisection assumes that a floor below the bracket fails; whether mu = 0 walks is measured apart
    (``walks_without_friction``): the ankle torque, as in the paper's model, acts on the stance shank from the
    ground, so it stays available while the foot slides, and a controller that uses it may walk on ice yet not
    where stick-slip sets in.

    Attributes:
        walks_at: a mu that walks (None when even :data:`FRICTION_HIGH` does not).
        fails_at: a mu below it, by at most ``tolerance``, that does not (None when every floor the bisection
            tried walked, down to mu = 0).
        walks_without_friction: whether the walk completes on a frictionless floor.
        evaluations: walks run.
    """

    controller: str
    gait: str
    steps: int
    walks_at: float | None
    fails_at: float | None
    tolerance: float
    walks_without_friction: bool
    evaluations: int


@dataclass(frozen=True)
class SecondOrderRun:
    """One passive-ankle walk on a plant with a mass error (rolling foot).

    Attributes:
        max_output: rad, the virtual constraints' largest |y| over the walk.
        max_abs_torque: N m per joint; chatter: N m/s per joint (total variation per second).
    """

    controller: str
    mass_scale: float
    steps_requested: int
    steps_completed: int
    failure: str | None
    max_output: float
    max_abs_torque: tuple[float, ...]
    chatter: tuple[float, ...]


@dataclass(frozen=True)
class ZeroAnkleRun:
    """The paper's first-order SMC with the ankle at 0 N m on the paper's gait: steps and why it stopped."""

    controller: str
    steps_requested: int
    steps_completed: int
    failure: str | None


@dataclass(frozen=True)
class PlannedGaitSummary:
    """The gait planned inside the friction cone, beside the paper's.

    Attributes:
        max_friction_ratio: its largest |F_t| / F_n; min_normal_force: N, its smallest normal force.
        peak_torque: N m per joint; status: IPOPT's.
        paper_max_friction_ratio: the paper's gait's largest |F_t| / F_n.
    """

    max_friction_ratio: float
    min_normal_force: float
    peak_torque: tuple[float, ...]
    status: str
    paper_max_friction_ratio: float


@dataclass(frozen=True)
class FutureWorkSettings:
    """What the section ran with: the bisection's bracket and start (mu), the plants' mass errors, the scanned
    floors (mu), and whether mu_k = mu."""

    tolerance: float
    high: float
    mass_errors: tuple[float, ...]
    scan: tuple[float, ...]
    kinetic_equals_static: bool


@dataclass(frozen=True)
class FutureWorkSection:
    """The section's records (``results["future_work"]``)."""

    steps: int
    floors: tuple[float, ...]
    planned_friction: float
    planned_gait: PlannedGaitSummary
    thresholds: tuple[FrictionThreshold, ...]
    floor_runs: tuple[FloorRun, ...]
    second_order: tuple[SecondOrderRun, ...]
    first_order_zero_ankle: ZeroAnkleRun
    settings: FutureWorkSettings

    def to_dict(self) -> dict[str, Any]:
        """The section as JSON-ready dictionaries."""
        return asdict(self)


# ---------------------------------------------------------------------------------------------- tasks
def floor_task(context, controller: str, gait: str, friction: float, steps: int) -> FloorRun:
    """One walk on a floor of mu = mu_k = ``friction``."""
    result = run_scenario(context.on_floor(friction), controller, steps=steps, ankle_limit=_ankle(controller))
    m = result.metrics()
    return FloorRun(controller, gait, friction, steps, m.steps_completed, m.failure, m.slides, m.slip_distance,
                    m.sliding_energy, sum(e.sliding for e in result.impacts), max(m.max_abs_error))


def friction_threshold_task(context, controller: str, gait: str, steps: int, high: float = FRICTION_HIGH,
                            tolerance: float = FRICTION_TOLERANCE) -> FrictionThreshold:
    """Bisection on mu (= mu_k) in [0, ``high``] for walking ``steps`` steps."""
    evaluations = 0

    def walks(mu: float) -> bool:
        nonlocal evaluations
        evaluations += 1
        return run_scenario(context.on_floor(mu), controller, steps=steps,
                            ankle_limit=_ankle(controller)).steps_completed >= steps

    on_ice = walks(0.0)
    if not walks(high):
        return FrictionThreshold(controller, gait, steps, None, high, tolerance, on_ice, evaluations)
    lo, hi = bisect_walking(walks, 0.0, high, tolerance)
    if lo == 0.0 and on_ice:  # every floor tried walked
        return FrictionThreshold(controller, gait, steps, 0.0, None, tolerance, on_ice, evaluations)
    return FrictionThreshold(controller, gait, steps, hi, lo, tolerance, on_ice, evaluations)


def second_order_task(context, controller: str, mass_scale: float, steps: int) -> SecondOrderRun:
    """A passive-ankle walk (the ankle at 0 N m) on a plant with masses scaled by ``mass_scale``."""
    result = run_scenario(context, controller, steps=steps, ankle_limit=0.0, mass_scale=mass_scale)
    m = result.metrics()
    y = np.abs(context.gait.virtual_constraints.output(result.q, result.v)[0]).max()
    return SecondOrderRun(controller, mass_scale, steps, m.steps_completed, m.failure, float(y), m.max_abs_torque,
                          m.chatter)


def zero_ankle_task(context, controller: str, steps: int) -> ZeroAnkleRun:
    """The paper's first-order SMC (or CTM) with the ankle at 0 N m on the paper's gait."""
    m = run_scenario(context, controller, steps=steps, ankle_limit=0.0).metrics()
    return ZeroAnkleRun(controller, steps, m.steps_completed, m.failure)


# ---------------------------------------------------------------------------------------------- the section
def future_work(biped, paper: Payload, passive: Payload, settings: Any, pool: Executor | None,
                progress: Callable[[str], None] | None = None) -> FutureWorkSection:
    """Run the section: friction thresholds and floors (three gaits), the second-order sliding mode's comparison.

    Args:
        paper, passive: the payloads of the paper's gait and of the passive-ankle gait.
        settings: the study's :class:`kneewalker.study.paper.StudySettings` (its long-run steps, fit, backend).
    """
    from kneewalker.planning import GaitOptions, optimize_gait
    from kneewalker.study.parallel import ProgressBar

    steps = settings.long_steps
    if progress:
        progress(f"[+] beyond the paper: planning a gait inside the cone mu {PLANNED_FRICTION:g}; friction "
                 f"thresholds and floors {', '.join(f'{f:g}' for f in FLOORS)}; the second-order sliding mode "
                 "under mass error")
    planned_gait = optimize_gait(biped, GaitOptions.similar(biped), fit=settings.fit, friction=PLANNED_FRICTION)
    planned = replace(paper, gait=planned_gait.to_dict())
    sets = ((PAPER_GAIT, paper, CONTROLLERS), (PASSIVE_GAIT, passive, PASSIVE), (PLANNED_GAIT, planned, CONTROLLERS))
    tasks: list[dict[str, Any]] = []
    for gait, payload, controllers in sets:
        for c in controllers:
            tasks.append(_task(friction_threshold_task, payload, controller=c, gait=gait, steps=steps))
            tasks += [_task(floor_task, payload, controller=c, gait=gait, friction=f, steps=steps)
                      for f in sorted({*FLOORS, *SCAN})]
    tasks += [_task(second_order_task, passive, controller=c, mass_scale=s, steps=steps)
              for c in PASSIVE for s in MASS_ERRORS]
    tasks.append(_task(zero_ankle_task, paper, controller="smc", steps=settings.steps))
    bar = ProgressBar("      walks and bisections") if progress is not None else None
    done = map_tasks(call_with_context, tasks, workers=1 if pool is None else None, pool=pool, progress=bar)
    c = planned_gait.checks
    return FutureWorkSection(
        steps, FLOORS, PLANNED_FRICTION,
        PlannedGaitSummary(c.max_friction_ratio, c.min_normal_force,
                           tuple(np.abs(planned_gait.grid_T).max(axis=0).tolist()), planned_gait.solver.status,
                           _gait_ratio(paper)),
        tuple(x for x in done if isinstance(x, FrictionThreshold)),
        tuple(x for x in done if isinstance(x, FloorRun)),
        tuple(x for x in done if isinstance(x, SecondOrderRun)),
        next(x for x in done if isinstance(x, ZeroAnkleRun)),
        FutureWorkSettings(FRICTION_TOLERANCE, FRICTION_HIGH, tuple(MASS_ERRORS), tuple(SCAN), True))


def walks_from(section: FutureWorkSection, controller: str, gait: str) -> float | None:
    """The smallest scanned mu from which every scanned floor (and 1.0) walks all the steps (None: not even 1.0)."""
    runs = sorted((r for r in section.floor_runs if r.controller == controller and r.gait == gait),
                  key=lambda r: r.friction)
    start = None
    for r in reversed(runs):
        if r.steps_completed < section.steps:
            break
        start = r.friction
    return start


def _ankle(controller: str) -> float | None:
    """The passive-ankle controllers walk with the ankle at 0 N m, as in the study's HZD section."""
    return 0.0 if controller in PASSIVE else None


def _task(function: Callable[..., Any], payload: Payload, **kwargs: Any) -> dict[str, Any]:
    return {"function": function, "payload": payload, "kwargs": kwargs}


def _gait_ratio(payload: Payload) -> float:
    """The friction ratio the gait's plan needs (its checks, as stored in the payload's gait)."""
    from kneewalker.planning import Gait

    return float(Gait.from_dict(payload.gait).checks.max_friction_ratio)


# ---------------------------------------------------------------------------------------------- report
def report_lines(section: FutureWorkSection) -> list[str]:
    """The report's section (markdown)."""
    n = section.steps
    g = section.planned_gait
    lines = ["", "## Beyond the paper: feet that slip, and a second-order sliding mode", "",
             f"The stance foot rolls while the reaction it needs stays inside the Coulomb cone |F_t| <= mu F_n "
             f"(mu_k = mu) and slides otherwise. The paper's gait needs a friction ratio of "
             f"{g.paper_max_friction_ratio:.2f} at its worst; the gait planned inside the cone at "
             f"{section.planned_friction:g} needs {g.max_friction_ratio:.2f} (peak torque "
             f"{max(g.peak_torque):.1f} N m).", "",
             f"Smallest friction that walks {n} steps (bisection, bracket {section.settings.tolerance:g}):", "",
             "| controller | gait | walks at mu | fails at mu | on a frictionless floor | walks run | "
             "every scanned floor walks from |", "|---|---|---|---|---|---|---|"]
    for t in section.thresholds:
        walks = "not at 1.5" if t.walks_at is None else f"{t.walks_at:.3f}"
        ice = "walks" if t.walks_without_friction else "fails"
        start = walks_from(section, t.controller, t.gait)
        fails = "none found" if t.fails_at is None else f"{t.fails_at:.3f}"
        lines.append(f"| {t.controller.upper()} | {t.gait} | {walks} | {fails} | {ice} | "
                     f"{t.evaluations} | {'none' if start is None else f'mu {start:g}'} |")
    lines += ["", "The bisection assumes the floors below its bracket fail. The ankle torque, as in the paper's "
                  "model, acts on the stance shank from the ground, not through the contact force, so it stays "
                  "available while the foot slides: a controller that uses it can walk on a frictionless floor "
                  "(its horizontal momentum then constant) and still fail where stick-slip sets in. The last column "
                  "reads the scan of floors mu = " + ", ".join(f"{f:g}" for f in section.settings.scan)
                  + " and 1: the smallest mu from which every floor walks (`fig_friction_floors.png`)."]
    floors = section.floors
    lines += ["", f"Steps walked of {n} and slip (mm) on each floor:", "",
              "| controller | gait | " + " | ".join(f"mu {f:g}" for f in floors) + " |",
              "|---|---|" + "---|" * len(floors)]
    runs: dict[tuple[str, str], dict[float, FloorRun]] = {}
    for r in section.floor_runs:
        runs.setdefault((r.controller, r.gait), {})[r.friction] = r
    for (controller, gait), by_floor in runs.items():
        cells = []
        for f in floors:
            r = by_floor[f]
            cells.append(f"{r.steps_completed}, {1000 * r.slip_distance:.2f} mm"
                         + ("" if r.failure is None else f" ({r.failure})"))
        lines.append(f"| {controller.upper()} | {gait} | " + " | ".join(cells) + " |")
    lines += ["", f"The second-order sliding mode beside HZD, ankle at 0 N m, {n} steps on plants with mass "
                  "errors (rolling foot):", "",
              "| plant | controller | steps | max abs y rad | peak torque N m | chatter N m/s |",
              "|---|---|---|---|---|---|"]
    for r in section.second_order:
        lines.append(f"| {100 * r.mass_scale:.0f}% | {r.controller} | {r.steps_completed} | "
                     f"{r.max_output:.1e} | {max(r.max_abs_torque):.0f} | {sum(r.chatter):,.0f} |")
    z = section.first_order_zero_ankle
    lines += ["", f"The paper's first-order SMC with the ankle at 0 N m: {z.steps_completed} of "
                  f"{z.steps_requested} steps ({z.failure or 'no failure'}): it needs its ankle, so it has no "
                  "common ground with the passive-ankle controllers."]
    return lines
