"""``kneewalker reproduce``: the paper's section IV rerun from the URDF alone, and our numbers beside its.

Experiments, each with computed torque, sliding mode and the torque QP:

1. no torque limit (paper Figs. 2-5), over ``steps`` and ``long_steps`` steps;
2. ankle torque limit: a sweep from the unlimited peak ankle torque P down,
   the limit P x 0.99 over ``long_steps`` (error growth, Figs. 6-7), and by
   bisection the thresholds below which not one step, and not all
   ``steps`` steps, are completed;
3. plant masses and inertias at 90% and 110% of the controller's model (Figs. 8-11);
4. limit-cycle stability: Floquet multipliers of each controller's step-to-step map;
5. beyond the paper, walking with a passive ankle: hybrid zero dynamics on its own gait, beside the
   three at an ankle limit of 0 N m (:mod:`kneewalker.study.passive_ankle`);
6. the ankle thresholds again on the other control clock (event or fixed);
7. with ``ensemble``, the headline figures and every claim again over an ensemble of admissible numerical
   choices (:mod:`kneewalker.study.ensemble`): each figure with its spread, each claim robust or fragile.

Everything is written to the output folder: ``results.json`` (every number),
``report.md`` (tables and the paper's claims, each marked agrees/differs with
the figure that decides it), ``gait.json`` and the figures. The verdicts are
computed from ``results.json``'s content by :func:`evaluate_claims`.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable
from concurrent.futures import Executor, Future
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from kneewalker.planning.gait import FITS, Fit
from kneewalker.study.claims import (
    ClaimRobustnessNote,
    evaluate_claims,
    future_work_claims,
    human_timing_claims,
)
from kneewalker.study.controllers import CONTROLLERS, HZD, controller_entry
from kneewalker.study.ensemble import StudyChoices
from kneewalker.study.parallel import (
    Job,
    Payload,
    ProgressBar,
    Workers,
    dask_client,
    run_calls,
    run_jobs,
    worker_pool,
)
from kneewalker.study.passive_ankle import (
    BASIN_OFFSETS,
    BASIN_SPEEDS,
    HZDGaitSummary,
    HZDSection,
    basin_task,
    orbit_summary,
    plan_hzd_gait,
    render_section,
    zero_ankle_mass,
)
from kneewalker.study.records import (
    ANKLE_LIMITED,
    ANKLE_NO_STEP,
    MASS_HIGH,
    MASS_LOW,
    MASS_SCALES,
    PAPER_LIMIT_FRACTION,
    PAPER_NO_STEP_FRACTION,
    UNLIMITED,
    ZERO_ANKLE,
    AnkleSection,
    ClockThresholds,
    Condition,
    ControllerThresholds,
    FloquetRecord,
    HZDRun,
    Outcome,
    Scenario,
    SweepCell,
    SweepRow,
    ThresholdRecord,
    ankle_condition,
    mass_condition,
)
from kneewalker.study.result import GaitSummary, RunSettings, StudyResult, WalkerSummary
from kneewalker.study.scenarios import (
    Threshold,
    torque_threshold,
    walker_floquet,
)
from kneewalker.walker import validate
from kneewalker.walker.biped import Biped
from kneewalker.walker.defaults import DEFAULT_CONTROL_RATE, shown_path
from kneewalker.walker.errors import InvalidArgumentError
from kneewalker.walker.files import write_text_atomic
from kneewalker.walker.result import IMPACT_WINDOW, SimResult
from kneewalker.walker.settings import Backend, Clock, WalkSettings

#: Ankle limits of the sweep, as fractions of the unlimited peak ankle torque.
SWEEP_FRACTIONS = (1.0, 0.99, 0.97, 0.95, 0.9, 0.85, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1, 0.0)
@dataclass(frozen=True)
class StudySettings:
    """What :func:`reproduce` runs (the one place for its options; the defaults are the full study).

    Attributes:
        steps: the paper's number of steps (4).
        long_steps: the longer runs that show whether a walk is stable (20).
        sweep_fractions: ankle limits of the sweep, as fractions of the unlimited peak.
        threshold_tolerance: N m, bisection bracket of the thresholds.
        floquet_settle_steps: steps walked to reach each controller's periodic walk.
        fit: the gait's polynomial fit (:data:`kneewalker.planning.gait.FITS`; the paper's least squares).
        backend: the simulator path of every walk (see :class:`kneewalker.walker.Simulator`).
        clock: the controllers' clock, "event" or "fixed"; the ankle thresholds are also measured on the other.
        basin_speeds, basin_offsets: the HZD basin probe's starts (see :mod:`kneewalker.study.passive_ankle`).
        html: also write the standalone HTML animation of the SMC walk.
        friction, kinetic_friction: the floor of every walk (None: the paper's rolling foot; see
            :class:`kneewalker.walker.Simulator`).
        ensemble: configurations to rerun the headline figures and claims over (the first is compared with the
            others; :func:`kneewalker.study.ensemble.ensemble_design` makes the standard one); None: none.
        future_work: also run the section on the paper's future work (:mod:`kneewalker.study.future_work`).
        human_timing: also run the human-like timing section (:mod:`kneewalker.study.human_timing`): the
            two-domain step against the class, and the controllers tracking it.

    Example:
        >>> from kneewalker.study.paper import QUICK, StudySettings
        >>> StudySettings().steps, StudySettings().long_steps, QUICK.sweep_fractions
        (4, 20, (1.0, 0.5, 0.0))
        >>> StudySettings(steps=0).validated()
        Traceback (most recent call last):
        ...
        kneewalker.walker.errors.InvalidArgumentError: steps ...
    """

    steps: int = 4
    long_steps: int = 20
    sweep_fractions: tuple[float, ...] = SWEEP_FRACTIONS
    threshold_tolerance: float = 0.25
    floquet_settle_steps: int = 12
    fit: Fit = "least-squares"
    backend: Backend = "auto"
    clock: Clock = "event"
    basin_speeds: tuple[float, ...] = BASIN_SPEEDS
    basin_offsets: tuple[float, ...] = BASIN_OFFSETS
    html: bool = True
    ensemble: tuple[StudyChoices, ...] | None = None
    friction: float | None = None
    kinetic_friction: float | None = None
    future_work: bool = False
    human_timing: bool = False

    def validated(self) -> StudySettings:
        """Check the fields (InvalidArgumentError naming the one that is off)."""
        validate.int_in("steps", self.steps, 1, validate.MAX_STEPS)
        validate.int_in("long_steps", self.long_steps, 1, validate.MAX_STEPS)
        validate.positive("threshold_tolerance", self.threshold_tolerance)
        validate.choice("fit", self.fit, FITS)
        self.walk_settings()
        if self.friction is not None and (self.future_work or self.human_timing):
            raise InvalidArgumentError("the future-work and human-timing sections set their own floors: run them "
                                       "without friction")
        if self.friction is not None and self.ensemble:
            raise InvalidArgumentError("the ensemble reruns the study's numerical choices on the paper's rolling "
                                       "foot: run it without friction")
        return self

    def walk_settings(self) -> WalkSettings:
        """How every walk of the study runs: its backend, clock and floor at the default control rate."""
        return WalkSettings(self.backend, self.clock, friction=self.friction, kinetic_friction=self.kinetic_friction)


#: ``reproduce(out, QUICK)``: the whole study through the same code, reduced to a smoke test.
QUICK = StudySettings(steps=2, long_steps=3, sweep_fractions=(1.0, 0.5, 0.0), threshold_tolerance=2.0,
                      floquet_settle_steps=3, basin_speeds=(0.9, 1.1), basin_offsets=(0.0,))




def _say(progress: Callable[[str], None] | None, text: str) -> None:
    if progress is not None:
        progress(text)


def _fmt_list(values: list[float], digits: int) -> str:
    return " / ".join(f"{v:.{digits}f}" for v in values)


def render_report(result: StudyResult) -> str:
    """report.md from the study's result (its claims included; :meth:`StudyResult.load` reads a results.json).

    Example:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from kneewalker.study import StudyResult
        >>> tiny = StudySettings(steps=1, long_steps=2, sweep_fractions=(1.0, 0.0), threshold_tolerance=10.0,
        ...                      floquet_settle_steps=1, basin_speeds=(1.0,), basin_offsets=(0.0,), html=False)
        >>> out = Path(tempfile.mkdtemp())
        >>> _ = reproduce(out, tiny, workers=1)
        >>> report = render_report(StudyResult.load(out / "results.json"))  # from the file alone
        >>> report == (out / "report.md").read_text(), report.splitlines()[0]
        (True, '# kneewalker reproduce: kneewalker')
    """
    lines = [*_header_lines(result), *_tracking_lines(result), *_ankle_lines(result), *_stability_lines(result),
             *_beyond_lines(result), *_claims_lines(result), f"Wall time {result.wall_time:.1f} s.", ""]
    return "\n".join(lines)


def _header_lines(result: StudyResult) -> list[str]:
    """The report's title, walker, gait, human profile, clock and units."""
    s, g, w = result.settings, result.gait, result.walker
    lines: list[str] = [f"# kneewalker reproduce: {w.name}", ""]
    lines += [f"Walker `{shown_path(w.urdf)}`: {w.total_mass:.2f} kg, "
              f"leg {w.leg_length:.3f} m, foot radius {w.foot_radius:.3f} m.",
              "",
              f"Gait (cost {g.cost}, {g.method}, {g.segments} segments, {g.fit} polynomial fit): "
              f"step {g.step_length:.2f} m in "
              f"{g.step_time:.2f} s ({g.speed:.2f} m/s); IPOPT {g.status} in {g.iterations} iterations; "
              f"periodicity error {g.periodicity_error:.1e}, segment replay error {g.replay_error:.1e} rad "
              f"after {g.refinements} mesh refinements, polynomial fit error {g.fit_error:.4f} rad, "
              f"impact mismatch of the fit {g.fit_impact_mismatch:.3f}; peak torques "
              f"{_fmt_list(g.peak_torque, 1)} N m.", ""]
    phase, in_time = g.human_profile.get("phase"), g.human_profile.get("time")
    if phase is not None and in_time is not None:
        rms = phase.rms
        lines += [f"Against normative human curves (Schwartz, Rozumalski and Trost, J. Biomech., class "
                  f"'{phase.speed_class.replace('_', ' ')}', dimensionless speed {phase.speed:.2f}): gait profile "
                  f"score {in_time.gps:.1f} deg time-normalised and {phase.gps:.1f} deg phase-normalised (thigh and "
                  f"knee; RMS per curve, phase-normalised: thigh {rms['thigh']:.1f} deg, knee "
                  f"{rms['knee']:.1f} deg, hip moment {rms['hip moment']:.2f} N m/kg, knee moment "
                  f"{rms['knee moment']:.2f} N m/kg; `fig_human_profile.png`). The model cannot match: "
                  + "; ".join(phase.limits) + ".", ""]
    lines += [f"Control clock: {s.clock} (event: each controller restarts at the located "
              "touchdown; fixed: on its own 1 kHz clock, the last torques held until the next tick). Simulator "
              f"path: {s.backend}.", ""]
    lines += ["Per-joint lists are ankle / stance knee / hip / swing knee. Errors in rad, torques in N m, "
              "chatter in N m/s (torque total variation per second).", ""]
    return lines


def _tracking_lines(result: StudyResult) -> list[str]:
    """One table per condition of the paper: each controller's runs of both lengths."""
    n, long_n = result.settings.steps, result.settings.long_steps
    low, high = (mass_condition(x) for x in result.settings.mass_scales)
    lines: list[str] = []
    header = ("| scenario | controller | steps | failure | max error | RMS error | max torque | chatter |\n"
              "|---|---|---|---|---|---|---|---|")
    ankle = result.ankle
    groups = [
        ("No torque limit", UNLIMITED),
        (f"Ankle limit {100 * ankle.limited_fraction:.0f}% of each controller's unlimited peak ("
         + ", ".join(f"{c.upper()} {ankle.limited_limit[c]:.2f}" for c in CONTROLLERS) + " N m)",
         ANKLE_LIMITED),
        (f"Plant masses at {100 * low.mass_scale:.0f}%", low),
        (f"Plant masses at {100 * high.mass_scale:.0f}%", high),
    ]
    for title, cond in groups:
        lines += [f"## {title}", "", header]
        for steps in (n, long_n):
            for c in CONTROLLERS:
                r = result.outcome(c, cond, steps)
                lines.append(f"| {steps} steps | {c.upper()} | {r.steps_completed} | {r.failure or '-'} | "
                             f"{_fmt_list(r.max_abs_error, 4)} | {_fmt_list(r.rms_error, 4)} | "
                             f"{_fmt_list(r.max_abs_torque, 1)} | {_fmt_list(r.chatter, 0)} |")
        lines.append("")
    return lines


def _ankle_lines(result: StudyResult) -> list[str]:
    """The ankle torque sweep and the thresholds on both clocks."""
    s, a = result.settings, result.ankle
    n = s.steps
    lines: list[str] = []
    hzd_zero = result.scenarios.get(Scenario(HZD, ZERO_ANKLE, n).key)
    hzd_cell = "" if hzd_zero is None else f"{hzd_zero.steps_completed} at 0.00" + (
        f" ({hzd_zero.failure})" if hzd_zero.failure else "")
    lines += ["## Ankle torque sweep", "",
              f"Clock: {s.clock}. Each controller's limits are fractions of its own unlimited peak "
              "ankle torque P ("
              + ", ".join(f"{c.upper()} {a.peak[c]:.2f}" for c in CONTROLLERS)
              + f" N m). Steps completed (of {n}) and the limit in N m"
              + ("; HZD walks its own passive-ankle gait with the ankle at 0 N m, so one run serves every row" if
                 hzd_cell else "") + ":", "",
              "| fraction of P | " + " | ".join(c.upper() for c in CONTROLLERS) + (" | HZD |" if hzd_cell else " |"),
              "|---|" + "---|" * (len(CONTROLLERS) + bool(hzd_cell))]
    for row in a.sweep:
        cells = " | ".join(f"{cell.steps_completed} at {cell.limit:.2f}" + (f" ({cell.failure})" if cell.failure
                                                                             else "")
                           for cell in (row.cells[c] for c in CONTROLLERS))
        lines.append(f"| {row.fraction:.2f} | {cells} |" + (f" {hzd_cell} |" if hzd_cell else ""))
    lines += ["", "Thresholds by bisection (N m, walks at / fails at; and the walking limit as a fraction of P), "
              "on both control clocks:", "",
              "| clock | controller | P | one step | all steps | one step / P | all steps / P |",
              "|---|---|---|---|---|---|---|"]
    clocks = [(s.clock, a.peak, a.thresholds)]
    if a.other_clock is not None:
        clocks.append((a.other_clock.clock, a.other_clock.peak, a.other_clock.thresholds))
    for clock, peaks, thresholds in clocks:
        for c in CONTROLLERS:
            one, every = thresholds[c].one_step, thresholds[c].all_steps
            lines.append(f"| {clock} | {c.upper()} | {peaks[c]:.2f} | {one.walks_at:.2f} / {one.fails_at:.2f} | "
                         f"{every.walks_at:.2f} / {every.fails_at:.2f} | {one.fraction_of_peak:.2f} | "
                         f"{every.fraction_of_peak:.2f} |")
    return lines


def _stability_lines(result: StudyResult) -> list[str]:
    """The Floquet multipliers of each controller's step-to-step map."""
    lines: list[str] = ["", "## Limit-cycle stability", "",
              "Floquet multipliers of the closed-loop step-to-step map (central differences at the periodic walk):",
              "", "| controller | largest modulus | fixed-point residual | stable |", "|---|---|---|---|"]
    for c in CONTROLLERS:
        f = result.floquet[c]
        lines.append(f"| {c.upper()} | {f.max_modulus:.3e} | {f.fixed_point_residual:.1e} | "
                     f"{'yes' if f.max_modulus < 1 else 'no'} |")
    if result.hzd is not None:
        f = result.hzd.floquet
        lines.append(f"| HZD (passive ankle, own gait) | {f.max_modulus:.3e} | {f.fixed_point_residual:.1e} | "
                     f"{'yes' if f.max_modulus < 1 else 'no'} |")
    return lines


def _beyond_lines(result: StudyResult) -> list[str]:
    """The sections beyond the paper: the passive ankle, feet that slip, human-like timing."""
    from kneewalker.study.future_work import report_lines
    from kneewalker.study.human_timing import report_lines as timing_lines

    lines: list[str] = [""]
    if result.hzd is not None:
        lines += render_section(result.hzd, result.settings.steps, result.settings.long_steps,
                                result.cost_of_transport)
    if result.future_work is not None:
        lines += [*report_lines(result.future_work), "See `fig_friction_floors.png`."]
    else:
        lines += ["", "## Beyond the paper: feet that slip", "",
                  "Not run: `kneewalker reproduce --future-work` adds the friction each controller needs, walks on "
                  "floors from mu 1.0 to 0.2 (also with a gait planned inside the cone), the second-order sliding "
                  "mode beside HZD under mass error, and two claim rows."]
    if result.human_timing is not None:
        lines += ["", *timing_lines(result.human_timing), "See `fig_human_timing.png` and `gait_two_domain.json`."]
    else:
        lines += ["", "## Human-like timing (beyond the paper)", "",
                  "Not run: `kneewalker reproduce --human-timing` plans a step with the class's double support and "
                  "push-off, compares it with the one-domain gaits against the class, walks it with CTM, SMC and the "
                  "QP on the 90%, 100% and 110% plants, and adds two claim rows."]
    return lines


def _claims_lines(result: StudyResult) -> list[str]:
    """The paper's claims beside ours, the peak split and the ensemble (or how to run it)."""
    from kneewalker.study.ensemble import render_ensemble

    lines: list[str] = []
    plural = {"agrees": "agree", "differs": "differ"}
    counts = ", ".join(f"{k} {plural.get(v, v)}" for v, k in result.verdict_counts().items())
    lines += ["", "## The paper's claims beside ours", "",
              f"{counts}. *Not tested* means the condition the claim is about did not occur (an ankle limit that "
              "did not change the tracking, a run that fell before the compared figure existed). Magnitudes agree "
              f"within a factor of {result.verdict_rules.magnitude_factor} of the paper's figure, judged "
              "apart from the direction.", "",
              "| experiment | paper | ours | verdict | over the ensemble | rule |", "|---|---|---|---|---|---|"]
    for claim in result.claims:
        r = claim.robustness
        spread = f"{r.word}, agrees in {r.agrees} of {r.of}" if r else "-"
        lines.append(f"| {claim.experiment} | {claim.claim} | {claim.ours} | **{claim.verdict}** | "
                     f"{spread} | {claim.rule} |")
    lines += ["", *_peak_split_section(result)]
    if result.ensemble is not None:
        lines += render_ensemble(result.ensemble)
    else:
        lines += ["## Robustness over numerical choices", "",
                  "Not run: `kneewalker reproduce --ensemble` reruns the headline figures and every claim over "
                  "the fit, the first mesh, the tolerance, the control rate and clock, the reading of the ankle "
                  "limits and SMC's boundary layer, and marks each claim robust or fragile.", ""]
    return lines


def _peak_split_section(result: StudyResult) -> list[str]:
    """Where each controller's unlimited peak torques occur: just after an impact, or mid-step."""
    lines = ["## What the peak torques measure", "",
             f"Each controller's largest torques over {result.settings.steps} steps without a limit, split into the "
             f"first {result.settings.impact_window} s after each touchdown (the impact's kick: the tracked step "
             "starts with the fit's impact mismatch) and the rest of the step (N m, ankle / stance knee / hip / swing "
             "knee):", "",
             "| controller | after impact | rest of the step | the peak is |", "|---|---|---|---|"]
    for c in CONTROLLERS:
        r = result.outcome(c, UNLIMITED)
        if not r.max_abs_torque_after_impact:
            continue
        where = "an impact kick" if max(r.max_abs_torque_after_impact) > max(r.max_abs_torque_mid_step) else \
            "mid-step"
        lines.append(f"| {c.upper()} | {_fmt_list(r.max_abs_torque_after_impact, 1)} | "
                     f"{_fmt_list(r.max_abs_torque_mid_step, 1)} | {where} |")
    return [*lines, ""]


#: A figure to draw: ``function(*args, **kwargs)`` returns the path written.
FigureTask = tuple[Callable[..., Path], tuple, dict[str, Any]]


def _paper_figures(out: Path, series: dict[Scenario, SimResult], n: int) -> list[FigureTask]:
    """The figures of the paper's experiments (stages 2-3): one per kept walk and the comparisons."""
    from kneewalker.viz.plots import plot_comparison, plot_simulation

    tasks: list[FigureTask] = []
    for scenario, result in series.items():
        cond = scenario.condition.name
        tasks.append((plot_simulation, (result, out / f"fig_{cond}_{scenario.controller}.png"),
                      {"title": f"{controller_entry(scenario.controller).title}, {cond.replace('_', ' ')}"}))
    for condition in (UNLIMITED, MASS_LOW, MASS_HIGH, ANKLE_LIMITED):
        runs = {c.upper(): series[Scenario(c, condition, n)] for c in CONTROLLERS
                if Scenario(c, condition, n) in series}
        if runs:
            cond = condition.name
            tasks.append((plot_comparison, (runs, out / f"fig_compare_{cond}.png"),
                          {"title": f"tracking error, {cond.replace('_', ' ')}"}))
    return tasks


def _passive_ankle_figures(out: Path, series: dict[Scenario, SimResult], a: AnkleSection, settings: StudySettings,
                           hzd_constraints) -> list[FigureTask]:
    """The ankle sweep with HZD beside the others, and the HZD walk with its phase portrait."""
    from kneewalker.viz.plots import plot_simulation, plot_steps_vs_limit, plot_zero_dynamics_walk

    n, long_n = settings.steps, settings.long_steps
    fractions = [row.fraction for row in a.sweep]
    curves = {c: (fractions, [row.cells[c].steps_completed for row in a.sweep]) for c in CONTROLLERS}
    tasks: list[FigureTask] = []
    hzd_walk = series.get(Scenario(HZD, ZERO_ANKLE, n))
    if hzd_walk is not None:  # its ankle torque is 0 at every limit: one run serves every fraction
        curves["hzd"] = (fractions, [hzd_walk.steps_completed] * len(a.sweep))
    tasks.append((plot_steps_vs_limit, (curves, 1.0, out / "fig_ankle_sweep.png"),
                  {"steps": n, "x_label": "ankle torque limit / own unlimited peak (HZD: its ankle is passive)"}))
    long_hzd = series.get(Scenario(HZD, ZERO_ANKLE, long_n))
    if long_hzd is not None:
        tasks.append((plot_zero_dynamics_walk, (long_hzd, hzd_constraints, out / "fig_hzd_phase_portrait.png"),
                      {"title": f"hybrid zero dynamics, passive ankle, {long_hzd.steps_completed} steps"}))
        tasks.append((plot_simulation, (long_hzd, out / "fig_hzd_walk.png"),
                      {"title": "hybrid zero dynamics on its passive-ankle gait (errors against the gait's time "
                                "course)"}))
    return tasks


def _draw(tasks: list[FigureTask], pool: Executor | None) -> list[Future | Path]:
    """Start drawing on the pool (futures), or draw here (paths) without one."""
    if pool is None:
        return [function(*args, **kwargs) for function, args, kwargs in tasks]
    return [pool.submit(function, *args, **kwargs) for function, args, kwargs in tasks]


def _threshold_task(context, controller: str, steps: int, high: float, tolerance: float) -> Threshold:
    return torque_threshold(context, controller, steps=steps, high=high, tolerance=tolerance)


def _floquet_task(context, controller: str, settle_steps: int) -> FloquetRecord:
    f = walker_floquet(context, controller, settle_steps=settle_steps)
    return FloquetRecord(f.max_modulus, f.fixed_point_residual, f.epsilon,
                         tuple(sorted((float(abs(m)) for m in f.multipliers), reverse=True)),
                         tuple(f.fixed_point.tolist()))


class _StudyRun:
    """The walks of one study (stages 2-7 of :func:`reproduce`): jobs on the pool, their outcomes and the series
    kept for figures; each stage returns its section of the results as a record."""

    def __init__(self, payload: Payload, settings: StudySettings, pool: Executor | None,
                 progress: Callable[[str], None] | None):
        self.payload, self.settings, self.pool, self.progress = payload, settings, pool, progress
        self.workers = 1 if pool is None else None
        self.outcomes: dict[Scenario, Outcome] = {}
        self.series: dict[Scenario, SimResult] = {}
        self.peak: dict[str, float] = {}  # N m, each controller's unlimited peak ankle torque (after stage 2)

    def run(self, scenarios: list[Scenario], label: str, with_series: set[Scenario] = frozenset(),
            on: Payload | None = None) -> None:
        """Walk ``scenarios`` (one run serves every scenario that is the same job), keeping their outcomes."""
        bar = ProgressBar(label) if self.progress is not None else None
        jobs: dict[Job, list[Scenario]] = {}
        for scenario in scenarios:
            cond = scenario.condition
            job = Job(scenario.controller, cond.limit_for(self.peak.get(scenario.controller, math.nan)),
                      cond.mass_scale, scenario.steps, keep_series=scenario in with_series)
            jobs.setdefault(job, []).append(scenario)
        walked = dict(run_jobs(list(jobs), on or self.payload, workers=self.workers, progress=bar, pool=self.pool))
        for job, shared in jobs.items():  # in the order asked, whatever order the workers finished in
            for scenario in shared:
                self.outcomes[scenario] = walked[job].summary
                if walked[job].series is not None:
                    self.series[scenario] = walked[job].walk()

    def outcome(self, controller: str, condition: Condition, steps: int | None = None) -> Outcome:
        return self.outcomes[Scenario(controller, condition, self.settings.steps if steps is None else steps)]

    def paper_runs(self) -> None:
        """Stage 2: no limit and the 90% / 110% plants, each controller over the paper's and the long steps."""
        steps, long_steps = self.settings.steps, self.settings.long_steps
        _say(self.progress, f"[2/8] no torque limit and plant at {100 * MASS_LOW.mass_scale:.0f}% / "
                            f"{100 * MASS_HIGH.mass_scale:.0f}%: 3 controllers x {steps} and {long_steps} steps")
        paper = [Scenario(c, cond, steps) for c in CONTROLLERS for cond in (UNLIMITED, MASS_LOW, MASS_HIGH)]
        self.run(paper + [Scenario(x.controller, x.condition, long_steps) for x in paper], "      scenarios",
                 set(paper))
        # Each controller's limits are fractions of its own unlimited peak ankle torque.
        self.peak.update({c: self.outcome(c, UNLIMITED).max_abs_torque[0] for c in CONTROLLERS})

    def ankle_runs(self) -> tuple[SweepRow, ...]:
        """Stage 3: the paper's limits over both step counts and the sweep of limits."""
        steps, long_steps, peak = self.settings.steps, self.settings.long_steps, self.peak
        fractions = self.settings.sweep_fractions
        _say(self.progress, "[3/8] ankle limits: unlimited peaks " + ", ".join(f"{c.upper()} {peak[c]:.2f}"
                                                                                for c in peak)
             + f" N m; sweep of {len(fractions)} limits; {100 * PAPER_LIMIT_FRACTION:.0f}% over {long_steps} steps")
        conditions = [ankle_condition(f) for f in fractions]
        limited = [Scenario(c, ANKLE_LIMITED, steps) for c in CONTROLLERS]
        self.run(limited + [Scenario(c, ANKLE_LIMITED, long_steps) for c in CONTROLLERS]
                 + [Scenario(c, cond, steps) for c in CONTROLLERS for cond in (ANKLE_NO_STEP, *conditions)],
                 "      ankle runs", set(limited))
        return tuple(SweepRow(cond.ankle_fraction, {
            c: SweepCell(cond.ankle_fraction * peak[c], self.outcome(c, cond).steps_completed,
                         self.outcome(c, cond).failure, self.outcome(c, cond).max_error) for c in CONTROLLERS})
            for cond in conditions)

    def thresholds(self, payload: Payload, peak: dict[str, float]) -> dict[str, ControllerThresholds]:
        """Each controller's ankle thresholds for one step and for all the steps, from 1.5 x its ``peak`` (N m)."""
        steps = self.settings.steps
        calls = [{"controller": c, "steps": k, "high": 1.5 * peak[c], "tolerance": self.settings.threshold_tolerance}
                 for c in CONTROLLERS for k in (1, steps)]
        found = run_calls(_threshold_task, calls, payload, workers=self.workers, pool=self.pool)
        records = [ThresholdRecord(t.walks_at, t.fails_at, t.tolerance, t.evaluations, t.walks_at / peak[t.controller])
                   for t in found]
        return {c: ControllerThresholds(*records[2 * i: 2 * i + 2]) for i, c in enumerate(CONTROLLERS)}

    def floquet(self) -> dict[str, FloquetRecord]:
        """Stage 5: each controller's Floquet multipliers."""
        _say(self.progress, "[5/8] Floquet multipliers of each controller's step-to-step map")
        calls = [{"controller": c, "settle_steps": self.settings.floquet_settle_steps} for c in CONTROLLERS]
        found = run_calls(_floquet_task, calls, self.payload, workers=self.workers, pool=self.pool)
        return dict(zip(CONTROLLERS, found, strict=True))

    def passive_ankle(self, biped: Biped, hzd_gait) -> HZDSection:
        """Stage 6: HZD on its passive-ankle gait, its Floquet multipliers, its orbit and the basin probe."""
        steps, long_steps, s = self.settings.steps, self.settings.long_steps, self.settings
        payload = replace(self.payload, gait=hzd_gait.to_dict())
        runs = [Scenario(HZD, ZERO_ANKLE, steps), Scenario(HZD, ZERO_ANKLE, long_steps),
                *(Scenario(HZD, zero_ankle_mass(x), long_steps) for x in MASS_SCALES)]
        self.run(runs, "      HZD runs", set(runs), on=payload)
        floquet = run_calls(_floquet_task, [{"controller": HZD, "settle_steps": 2 * long_steps}], payload,
                            workers=self.workers, pool=self.pool)[0]
        orbit = orbit_summary(biped, hzd_gait)
        calls = [{"speed_scale": sp, "offset": off, "steps": long_steps, "s_dot": orbit.s_dot_start,
                  "fixed_point": list(floquet.fixed_point)}
                 for off in s.basin_offsets for sp in s.basin_speeds] if orbit.exists else []
        basin = run_calls(basin_task, calls, payload, workers=self.workers, pool=self.pool)
        vc = hzd_gait.virtual_constraints
        rows = []
        for scenario in runs:
            r, o = self.series[scenario], self.outcomes[scenario]
            rows.append(HZDRun(scenario.condition.title, scenario.steps, o.steps_completed, o.failure,
                               float(np.abs(vc.output(r.q, r.v)[0]).max()), o.max_abs_torque, o.energy_per_step,
                               float(np.abs(r.T[:, 0]).max())))
        hs = hzd_gait.solver
        gait = HZDGaitSummary(vc.degree, hzd_gait.segments, hs.refinements or 0, hzd_gait.checks.replay_error,
                              hs.total_seconds, hs.iterations_total,
                              tuple(np.abs(hzd_gait.grid_T).max(axis=0).tolist()), vc.to_dict())
        return HZDSection(gait, controller_entry(HZD).settings["omega_n"], tuple(rows), orbit, floquet, tuple(basin),
                          long_steps)

    def other_clock(self) -> ClockThresholds:
        """Stage 7: the unlimited peaks and the ankle thresholds on the other control clock."""
        other = "fixed" if self.payload.walk.clock == "event" else "event"
        _say(self.progress, f"[7/8] ankle thresholds on the {other} clock")
        payload = replace(self.payload, walk=replace(self.payload.walk, clock=other))
        jobs = {c: Job(c, None, 1.0, self.settings.steps) for c in CONTROLLERS}
        walked = dict(run_jobs(list(jobs.values()), payload, workers=self.workers, pool=self.pool))
        peaks = {c: walked[job].summary.max_abs_torque[0] for c, job in jobs.items()}
        return ClockThresholds(other, peaks, self.thresholds(payload, peaks))


def reproduce(out_dir: str | Path, settings: StudySettings | None = None, *, urdf: str | Path | None = None,
              workers: int | None = None, scheduler: str | None = None,
              progress: Callable[[str], None] | None = None, **overrides: Any) -> StudyResult:
    """Run the whole study and write its files; returns the result (``results.json`` is its :meth:`to_dict
    <kneewalker.study.StudyResult.to_dict>`).

    Args:
        out_dir: output folder (created).
        settings: what to run (:class:`StudySettings`, the full study if None).
        urdf: the walker (default: the shipped one).
        workers: local worker processes (default: one per core).
        scheduler: a Dask scheduler's address for the ensemble's configurations (the rest runs locally).
        progress: called with a line of text as each stage starts.
        **overrides: fields of :class:`StudySettings` to change (``steps=2``, ``ensemble=[...]``...).

    Example:
        A reduced study (one step, two ankle limits) through the same code; the full study is the default:

        >>> import tempfile
        >>> from kneewalker.study.paper import StudySettings, reproduce
        >>> tiny = StudySettings(steps=1, long_steps=2, sweep_fractions=(1.0, 0.0), threshold_tolerance=10.0,
        ...                      floquet_settle_steps=1, basin_speeds=(1.0,), basin_offsets=(0.0,), html=False)
        >>> result = reproduce(tempfile.mkdtemp(), tiny, workers=1)
        >>> len(result.claims), result.claims[0].key, result.outcome("ctm", UNLIMITED).steps_completed
        (13, 'unlimited.walk', 1)
    """
    from kneewalker.planning import GaitOptions, optimize_gait

    unknown = sorted(set(overrides) - {f.name for f in fields(StudySettings)})
    if unknown:
        raise InvalidArgumentError(f"unknown study setting {unknown[0]!r}")
    settings = replace(settings or StudySettings(), **overrides)
    if settings.ensemble is not None:  # a list of configurations is as good as a tuple
        settings = replace(settings, ensemble=tuple(settings.ensemble))
    settings = settings.validated()
    t_start = time.perf_counter()
    biped = Biped.from_urdf(urdf) if urdf else Biped.default()
    if settings.ensemble and scheduler is not None:  # an unreachable cluster fails before any work, not after
        client, _ = dask_client(scheduler)
        client.close()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with worker_pool(workers) or contextlib.nullcontext() as pool:
        # The passive-ankle gait is planned on a worker while this process plans the paper's gait.
        hzd_gait_future = pool.submit(plan_hzd_gait, str(biped.urdf_path), settings.backend) if pool is not None \
            else None
        _say(progress, "[1/8] planning the gait (Hermite-Simpson collocation, IPOPT) ...")
        gait = optimize_gait(biped, GaitOptions.similar(biped), fit=settings.fit)
        gait.save(out / "gait.json")
        payload = Payload.of(biped, gait, settings.walk_settings())
        result = _study(out, biped, gait, payload, settings, pool, progress, hzd_gait_future)
        if settings.ensemble:
            result = _ensemble(out, biped, list(settings.ensemble), result, pool, scheduler, progress)
    result = replace(result, wall_time=time.perf_counter() - t_start)
    write_text_atomic(out / "results.json", result.to_json())
    write_text_atomic(out / "report.md", render_report(result))
    return result


def _run_settings(settings: StudySettings) -> RunSettings:
    """What results.json records of the settings."""
    return RunSettings(settings.steps, settings.long_steps, tuple(settings.sweep_fractions),
                       settings.threshold_tolerance, tuple(CONTROLLERS), settings.floquet_settle_steps, MASS_SCALES,
                       DEFAULT_CONTROL_RATE, settings.backend, settings.clock, tuple(settings.basin_speeds),
                       tuple(settings.basin_offsets), IMPACT_WINDOW, settings.friction, settings.kinetic_friction)


def _study(out: Path, biped: Biped, gait, payload: Payload, settings: StudySettings, pool: Executor | None,
           progress: Callable[[str], None] | None, hzd_gait_future: Future | None = None) -> StudyResult:
    """Stages 2-8 of :func:`reproduce`: the study's records (walks on ``pool``) and its claims, without the
    ensemble and the wall time."""
    from kneewalker.planning import Gait

    study = _StudyRun(payload, settings, pool, progress)
    study.paper_runs()
    sweep = study.ankle_runs()
    _say(progress, f"[4/8] ankle thresholds by bisection (tolerance {settings.threshold_tolerance} N m)")
    thresholds = study.thresholds(payload, study.peak)
    floquet = study.floquet()

    _say(progress, "[6/8] walking with a passive ankle: hybrid zero dynamics on its own gait")
    # While the passive-ankle gait may still be planning: the paper's figures on the pool, the rest here.
    drawing = _draw(_paper_figures(out, dict(study.series), settings.steps), pool)
    from kneewalker.viz.plots import plot_gait_tile

    drawing.append(plot_gait_tile(biped, gait, out / "fig_gait_tile.png"))
    from kneewalker.planning.human import MAPPINGS, gait_profile
    from kneewalker.viz.plots import plot_gait_profile

    drawing.append(plot_gait_profile({m: gait_profile(gait, biped, m) for m in MAPPINGS},
                                     out / "fig_human_profile.png"))
    if settings.html:
        from kneewalker.viz.meshcat_viewer import write_animation_html

        drawing.append(write_animation_html(biped, study.series[Scenario("smc", UNLIMITED, settings.steps)],
                                            out / "walk_smc.html"))
    hzd_gait = Gait.from_dict(hzd_gait_future.result() if hzd_gait_future is not None
                              else plan_hzd_gait(str(biped.urdf_path), payload.walk.backend))
    hzd_gait.save(out / "gait_hzd.json")
    hzd = study.passive_ankle(biped, hzd_gait)
    weight = biped.total_mass * biped.gravity
    cost_of_transport = {
        **{c: study.outcome(c, UNLIMITED).energy_per_step / (weight * gait.step_length) for c in CONTROLLERS},
        HZD: study.outcome(HZD, ZERO_ANKLE, settings.long_steps).energy_per_step / (weight * hzd_gait.step_length)}
    ankle = AnkleSection(dict(study.peak), PAPER_LIMIT_FRACTION,
                         {c: PAPER_LIMIT_FRACTION * study.peak[c] for c in CONTROLLERS}, PAPER_NO_STEP_FRACTION,
                         {c: PAPER_NO_STEP_FRACTION * study.peak[c] for c in CONTROLLERS}, sweep, thresholds,
                         study.other_clock())

    later = None
    if settings.future_work:
        from kneewalker.study.future_work import future_work

        later = future_work(biped, payload, replace(payload, gait=hzd_gait.to_dict()), settings, pool, progress)
    timing = None
    if settings.human_timing:
        from kneewalker.study.human_timing import human_timing

        _say(progress, "      human-like timing: a step with double support, and the controllers tracking it")
        timing, two_domain = human_timing(biped, gait, steps=settings.steps, progress=progress)
        two_domain.save(out / "gait_two_domain.json")
    _say(progress, "[8/8] figures and report")
    result = StudyResult(_run_settings(settings), WalkerSummary.of(biped), GaitSummary.of(gait, biped),
                         {scenario.key: o for scenario, o in study.outcomes.items()}, ankle, floquet, hzd,
                         cost_of_transport, future_work=later, human_timing=timing)
    claims = evaluate_claims(result.evidence(), ANKLE_LIMITED, ANKLE_NO_STEP)
    if later is not None:
        claims += future_work_claims(later)
    if timing is not None:
        claims += human_timing_claims(timing)
    if later is not None:
        from kneewalker.viz.plots import plot_friction_floors

        drawing.append(plot_friction_floors(later.to_dict(), out / "fig_friction_floors.png"))
    if timing is not None:
        from kneewalker.viz.plots import plot_two_domain_gait

        drawing.append(plot_two_domain_gait(biped, two_domain, out / "fig_human_timing.png"))
    drawing += _draw(_passive_ankle_figures(out, study.series, ankle, settings, hzd_gait.virtual_constraints), pool)
    files = [item.result() if isinstance(item, Future) else item for item in drawing]
    return replace(result, claims=tuple(claims), files=tuple(sorted(Path(f).name for f in files)))


def _ensemble(out: Path, biped: Biped, design: list[StudyChoices], result: StudyResult, pool: Executor | None,
              scheduler: str | None, progress: Callable[[str], None] | None) -> StudyResult:
    """Stage 9 of :func:`reproduce`: the ensemble, its figures, and each claim's robustness beside its verdict."""
    from kneewalker.study.ensemble import run_ensemble, spread_figure, verdict_matrix_figure

    s = result.settings
    bar = ProgressBar("      configurations") if progress is not None else None
    ensemble = run_ensemble(str(biped.urdf_path), design, steps=s.steps, long_steps=s.long_steps,
                            threshold_tolerance=s.threshold_tolerance, backend=s.backend,
                            workers=Workers(pool=pool, scheduler=scheduler), progress=progress, on_configuration=bar)
    words = {r.key: ClaimRobustnessNote(r.word, r.agrees, len(r.verdicts), r.remedy) for r in ensemble.robustness()}
    claims = tuple(replace(claim, robustness=words.get(claim.key)) for claim in result.claims)
    files = [verdict_matrix_figure(ensemble, out / "fig_ensemble_verdicts.png"),
             spread_figure(ensemble, out / "fig_ensemble_spread.png")]
    return replace(result, ensemble=ensemble, claims=claims,
                   files=tuple(sorted({*result.files, *(Path(f).name for f in files)})))


__all__ = ["QUICK", "StudySettings", "render_report", "reproduce"]
