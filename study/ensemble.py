"""Every headline figure and verdict of the study over an ensemble of admissible numerical choices.

The paper leaves choices open that the study had to make: how the gait is fitted, the first mesh and the
tolerance of the collocation, the control rate and clock, how its "99" and "95" ankle limits are read, and
SMC's boundary layer. Each :class:`StudyChoices` is one admissible set of them; a configuration reruns the
study's headline experiments under it (CTM and SMC without limits, at the ankle limits, on the 90% and 110%
plants, the one-step ankle thresholds, HZD with a passive ankle) and judges every claim with
:func:`kneewalker.study.claims.evaluate_claims`, the same rules as the report.

The design (:func:`ensemble_design`) varies one choice at a time around the paper-faithful configuration and
adds the full product of the fit and the first mesh, the two choices the post-impact figures hang on. A claim
with one verdict over every configuration is *robust*, otherwise *fragile*; for a claim the paper-faithful
configuration does not confirm, :meth:`EnsembleResult.robustness` names the single choices that make it agree.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from kneewalker.planning.gait import Cost, Fit
from kneewalker.study.claims import (
    AGREES,
    ANKLE_READINGS,
    CLAIM_KEYS,
    AnkleReading,
    Claim,
    ClaimEvidence,
    evaluate_claims,
)
from kneewalker.study.parallel import Workers
from kneewalker.study.records import (
    ANKLE_LIMITED,
    ANKLE_LIMITED_NM,
    ANKLE_NO_STEP,
    ANKLE_NO_STEP_NM,
    MASS_HIGH,
    MASS_LOW,
    MASS_SCALES,
    PAPER_SMC_EPSILON,
    UNLIMITED,
    ZERO_ANKLE,
    Condition,
    Outcome,
    Scenario,
)
from kneewalker.walker import validate
from kneewalker.walker.defaults import DEFAULT_CONTROL_RATE
from kneewalker.walker.errors import InvalidArgumentError
from kneewalker.walker.settings import Backend, Clock, WalkSettings

#: The controllers whose claims the paper makes.
PAPER_CONTROLLERS = ("ctm", "smc")
#: A claim with one verdict in every configuration.
ROBUST = "robust"
#: A claim whose verdict depends on a numerical choice.
FRAGILE = "fragile"


@dataclass(frozen=True)
class StudyChoices:
    """One admissible configuration of the study's numerical choices (the defaults are the paper-faithful one).

    Attributes:
        fit: the gait's 10th-order polynomial fit (:func:`kneewalker.planning.gait.fit_coefficients`).
        segments: the first, uniform collocation mesh (refinement moves and adds segments from there).
        tolerance: rad, the replay error the refined mesh must reach.
        control_rate: Hz, the controllers' update rate.
        clock: "event" (a controller restarts at the located touchdown) or "fixed" (a digital clock).
        ankle_reading: the paper's "99" and "95" ankle limits as fractions of each controller's own unlimited peak
            ankle torque ("relative", the study's reading) or as N m ("absolute", as the paper wrote them).
        smc_epsilon: rad/s, SMC's boundary layer (the paper's 0.5).
        cost: the gait's cost: "torque" (the study's) or "human" (the torque cost plus the deviation from normative
            human curves, :mod:`kneewalker.planning.human`): whether the paper's claims hold on a human-like gait.

    Example:
        >>> from kneewalker.study.ensemble import PAPER_FAITHFUL
        >>> choice = StudyChoices(fit="endpoints", clock="fixed")
        >>> choice.changes(PAPER_FAITHFUL), choice.walk_settings().clock
        (('endpoints fit', 'fixed clock'), 'fixed')
    """

    fit: Fit = "least-squares"
    segments: int = 24
    tolerance: float = 1e-5
    control_rate: float = DEFAULT_CONTROL_RATE
    clock: Clock = "event"
    ankle_reading: AnkleReading = "relative"
    smc_epsilon: float = PAPER_SMC_EPSILON
    cost: Cost = "torque"

    def validated(self) -> StudyChoices:
        """Check every field (InvalidArgumentError naming it)."""
        from kneewalker.planning.gait import FITS

        validate.choice("fit", self.fit, FITS)
        validate.int_in("segments", self.segments, 4, validate.MAX_SEGMENTS)
        validate.positive("tolerance", self.tolerance)
        self.walk_settings()
        validate.choice("ankle_reading", self.ankle_reading, ANKLE_READINGS)
        validate.positive("smc_epsilon", self.smc_epsilon)
        validate.choice("cost", self.cost, ("torque", "human"))
        return self

    def walk_settings(self, backend: Backend = "auto") -> WalkSettings:
        """How this configuration's walks run on ``backend``: its clock and control rate, the rolling foot."""
        return WalkSettings(backend, self.clock, self.control_rate)

    def changes(self, base: StudyChoices | None = None) -> tuple[str, ...]:
        """What this configuration changes with respect to ``base`` (the paper-faithful one), in words."""
        base = base or PAPER_FAITHFUL
        words = {
            "fit": lambda x: f"{x} fit", "segments": lambda x: f"first mesh {x} segments",
            "tolerance": lambda x: f"tolerance {x:g} rad", "control_rate": lambda x: f"control at {x / 1000:g} kHz",
            "clock": lambda x: f"{x} clock",
            "ankle_reading": lambda x: "99 and 95 read as N m" if x == "absolute" else "99 and 95 read as % of peak",
            "smc_epsilon": lambda x: f"SMC boundary layer {x:g}",
            "cost": lambda x: "human-like gait" if x == "human" else f"{x} cost",
        }
        return tuple(words[f.name](getattr(self, f.name)) for f in fields(self)
                     if getattr(self, f.name) != getattr(base, f.name))

    @property
    def label(self) -> str:
        """A short name: "paper-faithful", or what it changes."""
        return ", ".join(self.changes()) or "paper-faithful"

    @property
    def gait_key(self) -> tuple[int, float, str]:
        """The choices the planned gait depends on (the fit is applied after the solve)."""
        return self.segments, self.tolerance, self.cost


PAPER_FAITHFUL = StudyChoices()
#: The alternatives of each choice in the full ensemble: three first meshes, two tolerances, two fits, two rates,
#: two clocks, two readings of the ankle limits, two boundary layers.
ALTERNATIVES: dict[str, tuple[Any, ...]] = {
    "fit": ("endpoints",), "segments": (16, 40), "tolerance": (2e-6,), "control_rate": (2000.0,),
    "clock": ("fixed",), "ankle_reading": ("absolute",), "smc_epsilon": (0.1,), "cost": ("human",),
}
#: Choices whose alternatives are also combined with each other (full product).
PRODUCT = ("fit", "segments")


def ensemble_design(base: StudyChoices = PAPER_FAITHFUL, alternatives: dict[str, Sequence[Any]] | None = None,
                    product: Sequence[str] = PRODUCT) -> list[StudyChoices]:
    """The configurations of an ensemble: ``base`` first, then each alternative one at a time, then the full
    product of the choices named in ``product`` (each configuration once).

    Example:
        >>> design = ensemble_design()
        >>> len(design), design[0] == StudyChoices()  # the paper-faithful configuration first
        (12, True)
        >>> [c.label for c in ensemble_design(alternatives={"fit": ["endpoints"]}, product=())]
        ['paper-faithful', 'endpoints fit']
    """
    alternatives = ALTERNATIVES if alternatives is None else alternatives
    names = {f.name for f in fields(StudyChoices)}
    unknown = sorted(set(alternatives) - names) + sorted(set(product) - names)
    if unknown:
        raise InvalidArgumentError(f"unknown study choice {unknown[0]!r}; choices: {', '.join(sorted(names))}")
    design = [base.validated()]
    for name, values in alternatives.items():
        design += [replace(base, **{name: value}).validated() for value in values]
    grids = [[getattr(base, name), *alternatives.get(name, ())] for name in product]
    for combination in itertools.product(*grids) if grids else ():
        design.append(replace(base, **dict(zip(product, combination, strict=True))).validated())
    unique: list[StudyChoices] = []
    for choices in design:
        if choices not in unique:
            unique.append(choices)
    return unique


def _metadata(title: str, unit: str) -> dict[str, str]:
    return {"title": title, "unit": unit}


@dataclass(frozen=True)
class HeadlineFigures:
    """The study's headline figures under one configuration (NaN where the run that defines one fell).

    Peaks are over the paper's 4 steps without a torque limit; "after impact" is the first 20 ms of each step
    (:meth:`kneewalker.walker.SimResult.peak_torques`). Error growths are relative changes of the largest
    tracking error on the 90% plant against the nominal one (+1.92 = +192%).
    """

    peak_torque: float = field(metadata=_metadata("peak torque, CTM and SMC, any joint", "N m"))
    ctm_peak_ankle: float = field(metadata=_metadata("CTM peak ankle torque", "N m"))
    ctm_peak_ankle_after_impact: float = field(metadata=_metadata("CTM peak ankle torque, 20 ms after impact",
                                                                  "N m"))
    ctm_peak_ankle_mid_step: float = field(metadata=_metadata("CTM peak ankle torque, rest of the step", "N m"))
    smc_peak_ankle: float = field(metadata=_metadata("SMC peak ankle torque", "N m"))
    smc_peak_ankle_after_impact: float = field(metadata=_metadata("SMC peak ankle torque, 20 ms after impact",
                                                                  "N m"))
    smc_peak_ankle_mid_step: float = field(metadata=_metadata("SMC peak ankle torque, rest of the step", "N m"))
    ctm_max_error: float = field(metadata=_metadata("CTM largest tracking error, no limit", "rad"))
    smc_over_ctm_error: float = field(metadata=_metadata("SMC / CTM largest error, no limit", ""))
    ctm_one_step_fraction: float = field(metadata=_metadata("ankle CTM needs for one step, of its peak", "P"))
    smc_one_step_fraction: float = field(metadata=_metadata("ankle SMC needs for one step, of its peak", "P"))
    ctm_error_growth_low: float = field(metadata=_metadata("CTM error growth at the 90% plant", "x100%"))
    smc_error_growth_low: float = field(metadata=_metadata("SMC error growth at the 90% plant", "x100%"))
    fit_impact_mismatch: float = field(metadata=_metadata("impact mismatch of the gait's fit", "rad, rad/s"))
    gait_segments: float = field(metadata=_metadata("segments of the refined gait", ""))

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The figures' names, in field order."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def describe(cls, name: str) -> tuple[str, str]:
        """(title, unit) of one figure."""
        meta = next(f.metadata for f in fields(cls) if f.name == name)
        return meta["title"], meta["unit"]


@dataclass(frozen=True)
class ConfigurationResult:
    """One configuration's figures and verdicts (``claims`` in :data:`kneewalker.study.claims.CLAIM_KEYS` order)."""

    choices: StudyChoices
    figures: HeadlineFigures
    claims: tuple[Claim, ...]
    wall_time: float

    def verdict(self, key: str) -> str:
        """The verdict of claim ``key`` in this configuration."""
        return next(c.verdict for c in self.claims if c.key == key)

    def to_dict(self) -> dict[str, Any]:
        """The configuration's record as JSON-ready dictionaries."""
        return {"choices": asdict(self.choices), "label": self.choices.label, "figures": asdict(self.figures),
                "claims": [c.to_dict() for c in self.claims], "wall_time": self.wall_time}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ConfigurationResult:
        """A configuration's record from :meth:`to_dict`'s dictionary."""
        return cls(StudyChoices(**data["choices"]),
                   HeadlineFigures(**{k: math.nan if v is None else v for k, v in data["figures"].items()}),
                   tuple(Claim(**c) for c in data["claims"]), data["wall_time"])


@dataclass(frozen=True)
class ClaimRobustness:
    """One claim over the ensemble.

    Attributes:
        key, experiment, claim: which claim (the experiment as the paper-faithful configuration names it).
        paper_faithful: its verdict there.
        verdicts: its verdict in each configuration, in the ensemble's order.
        agrees: in how many configurations it agrees.
        word: :data:`ROBUST` (one verdict everywhere) or :data:`FRAGILE`.
        agrees_with: for a claim the paper-faithful configuration does not confirm, the single choices (one
            changed from the paper-faithful configuration) under which it agrees; empty if none.
        agrees_with_combined: configurations changing more than one choice under which it agrees.
    """

    key: str
    experiment: str
    claim: str
    paper_faithful: str
    verdicts: tuple[str, ...]
    agrees: int
    word: str
    agrees_with: tuple[str, ...]
    agrees_with_combined: tuple[str, ...]

    @property
    def remedy(self) -> str:
        """What would make the claim agree, in words ("" when the paper-faithful configuration agrees)."""
        if self.paper_faithful == AGREES:
            return ""
        if self.agrees_with:
            return "agrees if " + " or if ".join(self.agrees_with)
        combined = f" (it agrees only with {'; '.join(self.agrees_with_combined)})" if self.agrees_with_combined \
            else ""
        return "no single choice in the ensemble makes it agree" + combined


@dataclass(frozen=True)
class FigureSpread:
    """One headline figure over the ensemble: median [min, max] and the configurations at the extremes."""

    name: str
    title: str
    unit: str
    paper_faithful: float
    median: float
    low: float
    high: float
    at_low: str
    at_high: str
    values: tuple[float, ...]


@dataclass(frozen=True)
class EnsembleResult:
    """The ensemble's configurations (the paper-faithful one first) and how long it took (s).

    Example:
        A saved ensemble (``results["ensemble"]``) read back, its claims' robustness recomputed:

        >>> from kneewalker.study.claims import Claim
        >>> from kneewalker.study.ensemble import ConfigurationResult, HeadlineFigures
        >>> figures = HeadlineFigures(**{name: 1.0 for name in HeadlineFigures.names()})
        >>> claims = tuple(Claim("e", "c", "ours", "agrees", "rule", key=key) for key in CLAIM_KEYS)
        >>> ensemble = EnsembleResult((ConfigurationResult(StudyChoices(), figures, claims, 1.0),), 1.0, 4, 20)
        >>> EnsembleResult.from_dict(ensemble.to_dict()).robustness()[0].word
        'robust'
    """

    configurations: tuple[ConfigurationResult, ...]
    wall_time: float
    steps: int
    long_steps: int
    #: The distinct optima among the paper gaits the design's first meshes and tolerances planned (one per cost
    #: when the gait hangs on neither), and the largest distance between those gaits (rad).
    gait_optima: int = 1
    gait_spread: float = 0.0
    gait_costs: int = 1

    def verdict_matrix(self) -> list[list[str]]:
        """Verdicts, claims (rows, :data:`kneewalker.study.claims.CLAIM_KEYS` order) x configurations (columns)."""
        return [[c.verdict(key) for c in self.configurations] for key in CLAIM_KEYS]

    def robustness(self) -> list[ClaimRobustness]:
        """Every claim's verdicts over the ensemble, with its robustness word and what makes it agree."""
        base = self.configurations[0]
        out = []
        for key, row in zip(CLAIM_KEYS, self.verdict_matrix(), strict=True):
            claim = next(c for c in base.claims if c.key == key)
            single = [c.choices.label for c in self.configurations[1:]
                      if len(c.choices.changes(base.choices)) == 1 and c.verdict(key) == AGREES]
            combined = [c.choices.label for c in self.configurations[1:]
                        if len(c.choices.changes(base.choices)) > 1 and c.verdict(key) == AGREES]
            out.append(ClaimRobustness(key, claim.experiment, claim.claim, claim.verdict, tuple(row),
                                       sum(v == AGREES for v in row), ROBUST if len(set(row)) == 1 else FRAGILE,
                                       tuple(single), tuple(combined)))
        return out

    def spreads(self) -> list[FigureSpread]:
        """Each headline figure's median [min, max] over the configurations where it exists."""
        out = []
        labels = [c.choices.label for c in self.configurations]
        for name in HeadlineFigures.names():
            values = np.array([getattr(c.figures, name) for c in self.configurations], float)
            title, unit = HeadlineFigures.describe(name)
            finite = np.isfinite(values)
            if not finite.any():
                out.append(FigureSpread(name, title, unit, values[0], math.nan, math.nan, math.nan, "", "",
                                        tuple(values)))
                continue
            low, high = int(np.nanargmin(values)), int(np.nanargmax(values))
            out.append(FigureSpread(name, title, unit, float(values[0]), float(np.median(values[finite])),
                                    float(values[low]), float(values[high]), labels[low], labels[high],
                                    tuple(values.tolist())))
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (non-finite numbers are left to the writer)."""
        return {"format": "kneewalker-ensemble", "version": 1, "steps": self.steps, "long_steps": self.long_steps,
                "wall_time": self.wall_time, "configurations": [c.to_dict() for c in self.configurations],
                "gait_optima": self.gait_optima, "gait_spread": self.gait_spread, "gait_costs": self.gait_costs,
                "robustness": [{**asdict(r), "remedy": r.remedy} for r in self.robustness()],
                "spreads": [asdict(s) for s in self.spreads()]}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EnsembleResult:
        """An ensemble's record from :meth:`to_dict`'s dictionary."""
        return cls(tuple(ConfigurationResult.from_dict(c) for c in data["configurations"]), data["wall_time"],
                   data["steps"], data["long_steps"], int(data.get("gait_optima", 1)),
                   float(data.get("gait_spread", 0.0)), int(data.get("gait_costs", 1)))


# ---------------------------------------------------------------------------------------------- the work
def plan_gaits(urdf: str, segments: int, tolerance: float, cost: Cost = "torque", backend: Backend = "auto"
               ) -> tuple[dict, dict]:
    """The paper's gait (of ``cost``) and the passive-ankle HZD gait (the torque cost) from a first mesh of
    ``segments`` refined to ``tolerance`` (rad), as gait dictionaries (a picklable task)."""
    from kneewalker.planning import DEFAULT_HZD_DEGREE, GaitOptions, optimize_gait
    from kneewalker.walker.biped import Biped

    biped = Biped.from_urdf(urdf)
    options = GaitOptions.similar(biped, segments=segments, tolerance=tolerance)
    gait = optimize_gait(biped, options, cost=cost)
    hzd = optimize_gait(biped, options, passive_ankle=True, virtual_constraint_degree=DEFAULT_HZD_DEGREE)
    return gait.to_dict(), hzd.to_dict()


def run_configuration(urdf: str, choices: StudyChoices, gait: dict, hzd_gait: dict, *, steps: int = 4,
                      long_steps: int = 20, threshold_tolerance: float = 0.25, backend: Backend = "auto"
                      ) -> ConfigurationResult:
    """The study's headline experiments and every claim under one configuration (a picklable task).

    Args:
        urdf: the walker.
        choices: the configuration.
        gait, hzd_gait: the gait dictionaries :func:`plan_gaits` returned for ``choices.gait_key`` (the gait is
            refitted by ``choices.fit``).
        steps, long_steps: the paper's runs and the longer ones.
        threshold_tolerance: N m, bisection bracket of the one-step ankle thresholds.
        backend: the simulator path.
    """
    from kneewalker.planning import Gait
    from kneewalker.study.controllers import HZD
    from kneewalker.study.scenarios import StudyContext, run_scenario, torque_threshold
    from kneewalker.walker.biped import Biped

    t0 = time.perf_counter()
    biped = Biped.from_urdf(urdf)
    reference = Gait.from_dict(gait).refit(choices.fit, biped)
    context = StudyContext(biped, reference, choices.walk_settings(backend), choices.smc_epsilon)
    outcomes: dict[Scenario, Outcome] = {}

    def walk(ctx: StudyContext, controller: str, condition: Condition, n: int, peak: float = math.nan) -> Outcome:
        result = run_scenario(ctx, controller, steps=n, ankle_limit=condition.limit_for(peak),
                              mass_scale=condition.mass_scale)
        outcomes[Scenario(controller, condition, n)] = outcome = Outcome.of(result)
        return outcome

    free = {c: walk(context, c, UNLIMITED, steps) for c in PAPER_CONTROLLERS}
    peak = {c: free[c].max_abs_torque[0] for c in PAPER_CONTROLLERS}
    limited, no_step = (ANKLE_LIMITED_NM, ANKLE_NO_STEP_NM) if choices.ankle_reading == "absolute" else \
        (ANKLE_LIMITED, ANKLE_NO_STEP)
    for c in PAPER_CONTROLLERS:
        walk(context, c, UNLIMITED, long_steps)
        for condition, n in ((limited, steps), (limited, long_steps), (no_step, steps), (MASS_LOW, steps),
                             (MASS_HIGH, steps), (ZERO_ANKLE, steps)):
            walk(context, c, condition, n, peak[c])
    one_step = {}
    for c in PAPER_CONTROLLERS:
        t = torque_threshold(context, c, steps=1, high=1.5 * peak[c], tolerance=threshold_tolerance)
        one_step[c] = t.walks_at / peak[c]
    hzd_context = replace(context, gait=Gait.from_dict(hzd_gait))
    walk(hzd_context, HZD, ZERO_ANKLE, long_steps)
    evidence = ClaimEvidence(
        steps, long_steps, MASS_SCALES, {s.key: o for s, o in outcomes.items()}, choices.ankle_reading,
        ANKLE_LIMITED.ankle_fraction, ANKLE_NO_STEP.ankle_fraction,
        {c: limited.limit_for(peak[c]) for c in PAPER_CONTROLLERS},
        {c: no_step.limit_for(peak[c]) for c in PAPER_CONTROLLERS}, one_step,
        {c: outcomes[Scenario(c, ZERO_ANKLE, steps)].steps_completed for c in PAPER_CONTROLLERS}, True)
    claims = tuple(evaluate_claims(evidence, limited, no_step))
    low = {c: outcomes[Scenario(c, MASS_LOW, steps)] for c in PAPER_CONTROLLERS}

    def growth(c: str) -> float:
        walked = low[c].steps_completed >= steps and free[c].steps_completed >= steps
        return low[c].max_error / free[c].max_error - 1.0 if walked else math.nan

    figures = HeadlineFigures(
        peak_torque=max(max(free[c].max_abs_torque) for c in PAPER_CONTROLLERS),
        ctm_peak_ankle=peak["ctm"], ctm_peak_ankle_after_impact=free["ctm"].max_abs_torque_after_impact[0],
        ctm_peak_ankle_mid_step=free["ctm"].max_abs_torque_mid_step[0],
        smc_peak_ankle=peak["smc"], smc_peak_ankle_after_impact=free["smc"].max_abs_torque_after_impact[0],
        smc_peak_ankle_mid_step=free["smc"].max_abs_torque_mid_step[0],
        ctm_max_error=free["ctm"].max_error, smc_over_ctm_error=free["smc"].max_error / free["ctm"].max_error,
        ctm_one_step_fraction=one_step["ctm"], smc_one_step_fraction=one_step["smc"],
        ctm_error_growth_low=growth("ctm"), smc_error_growth_low=growth("smc"),
        fit_impact_mismatch=reference.checks.fit_impact_mismatch, gait_segments=float(reference.segments))
    return ConfigurationResult(choices, figures, claims, time.perf_counter() - t0)


def run_ensemble(urdf: str | Path, design: Sequence[StudyChoices] | None = None, *, steps: int = 4,
                 long_steps: int = 20, threshold_tolerance: float = 0.25, backend: Backend = "auto",
                 workers: Workers | None = None, progress: Callable[[str], None] | None = None,
                 on_configuration: Callable[[int, int], None] | None = None) -> EnsembleResult:
    """Rerun the study's headline figures and claims over ``design`` (default: :func:`ensemble_design`).

    The gaits are planned once per distinct (first mesh, tolerance), cold (each from its own first mesh, as a
    reader checking the study would plan it), then each configuration runs as one task on the local worker
    processes, ``pool``, or a Dask cluster at ``scheduler``.

    Args:
        urdf: the walker's URDF.
        design: the configurations; the first is the one the others are compared with.
        steps, long_steps, threshold_tolerance, backend: as in :func:`kneewalker.study.reproduce`.
        workers: where the work runs (:class:`kneewalker.study.parallel.Workers`; default one process per core).
        progress: called with a line of text as each phase starts.
        on_configuration: called with (done, total) as configurations finish.

    Example:
        The paper-faithful configuration alone, over one step (an ensemble of one judges nothing fragile):

        >>> from kneewalker.study.ensemble import PAPER_FAITHFUL
        >>> from kneewalker.study.parallel import Workers
        >>> from kneewalker.walker import Biped
        >>> ensemble = run_ensemble(Biped.default().urdf_path, [PAPER_FAITHFUL], steps=1, long_steps=2,
        ...                         threshold_tolerance=10.0, workers=Workers(1))
        >>> len(ensemble.configurations), {r.word for r in ensemble.robustness()}
        (1, {'robust'})
    """
    t0 = time.perf_counter()
    workers = workers or Workers()
    design = list(ensemble_design() if design is None else design)
    if not design:
        raise InvalidArgumentError("an ensemble needs at least one configuration")
    design = [c.validated() for c in design]
    keys = list(dict.fromkeys(c.gait_key for c in design))
    if progress:
        progress(f"ensemble: planning {2 * len(keys)} gaits ({len(keys)} first meshes, tolerances and costs, each "
                 "with its passive-ankle gait)")
    planned = workers.map(plan_gaits, [{"urdf": str(urdf), "segments": s, "tolerance": tol, "cost": cost,
                                        "backend": backend} for s, tol, cost in keys])
    gaits = dict(zip(keys, planned, strict=True))
    optima, spread = _gait_optima(keys, planned)
    costs = len({k[2] for k in keys})
    if progress:
        progress(f"ensemble: {len(design)} configurations x {4 * len(PAPER_CONTROLLERS) + 1} experiments")
    calls = [{"urdf": str(urdf), "choices": c, "gait": gaits[c.gait_key][0], "hzd_gait": gaits[c.gait_key][1],
              "steps": steps, "long_steps": long_steps, "threshold_tolerance": threshold_tolerance,
              "backend": backend} for c in design]
    done = workers.map(run_configuration, calls, progress=on_configuration)
    return EnsembleResult(tuple(done), time.perf_counter() - t0, steps, long_steps, optima, spread, costs)


def _gait_optima(keys: list[tuple[int, float, str]], planned: list[tuple[dict, dict]]) -> tuple[int, float]:
    """The distinct optima among the planned paper gaits, counted per cost and summed, and the largest distance (rad)
    between two gaits of one cost."""
    from kneewalker.planning import Gait
    from kneewalker.planning.optimize import distinct_optima, gait_distance

    count, spread = 0, 0.0
    for cost in dict.fromkeys(k[2] for k in keys):
        gaits = [Gait.from_dict(pair[0]) for k, pair in zip(keys, planned, strict=True) if k[2] == cost]
        count += len(distinct_optima(gaits))
        spread = max([spread] + [gait_distance(a, b) for a in gaits for b in gaits])
    return count, spread


# ---------------------------------------------------------------------------------------------- the report
def _number(x: float, unit: str) -> str:
    if not math.isfinite(x):
        return "n/a"
    if unit == "x100%":
        return f"{100 * x:+.0f}%"
    if unit == "rad":
        return f"{x:.2e}"
    return f"{x:.2f}" if abs(x) < 100 else f"{x:.0f}"


def render_ensemble(result: EnsembleResult) -> list[str]:
    """The ensemble's section of report.md: the design, every figure's spread, every claim's robustness."""
    configs = result.configurations
    lines = ["## Robustness over numerical choices", "",
             f"{len(configs)} configurations, each rerunning the headline experiments ({result.steps}- and "
             f"{result.long_steps}-step walks of CTM and SMC, the one-step ankle thresholds, HZD with a passive "
             f"ankle) and judging every claim by the rules above, in {result.wall_time:.1f} s. The design varies "
             "one choice at a time around the paper-faithful configuration (first row) and adds the full product "
             "of the fit and the first mesh. *Robust*: one verdict in every configuration.", "",
             f"Its first meshes and tolerances planned {result.gait_optima} distinct gait optima for "
             f"{result.gait_costs} cost(s) (gaits within 1e-6 rad of each other are one); two gaits of one cost are "
             f"at most {result.gait_spread:.1e} rad apart.", "",
             "| # | configuration | gait segments | fit mismatch | wall s |", "|---|---|---|---|---|"]
    for i, c in enumerate(configs):
        lines.append(f"| {i} | {c.choices.label} | {c.figures.gait_segments:.0f} | "
                     f"{c.figures.fit_impact_mismatch:.3f} | {c.wall_time:.1f} |")
    lines += ["", "Headline figures, median [min, max] over the configurations, with the configuration at each "
              "extreme:", "", "| figure | paper-faithful | median [min, max] | min at | max at |",
              "|---|---|---|---|---|"]
    for s in result.spreads():
        unit = "" if s.unit in ("", "x100%") else f" {s.unit}"
        lines.append(f"| {s.title} | {_number(s.paper_faithful, s.unit)}{unit} | {_number(s.median, s.unit)} "
                     f"[{_number(s.low, s.unit)}, {_number(s.high, s.unit)}]{unit} | {s.at_low} | {s.at_high} |")
    lines += ["", "Claims over the ensemble:", "",
              "| experiment | paper | paper-faithful | agrees in | robustness | what would make it agree |",
              "|---|---|---|---|---|---|"]
    for r in result.robustness():
        lines.append(f"| {r.experiment} | {r.claim} | {r.paper_faithful} | {r.agrees} of {len(r.verdicts)} | "
                     f"**{r.word}** | {r.remedy or '-'} |")
    return [*lines, ""]


def verdict_matrix_figure(result: EnsembleResult, path):
    """Draw the verdict matrix (claims x configurations) to ``path`` (PNG)."""
    from kneewalker.viz.plots import plot_verdict_matrix

    rows = [f"{r.experiment}: {r.claim}" for r in result.robustness()]
    return plot_verdict_matrix(result.verdict_matrix(), rows, [c.choices.label for c in result.configurations],
                               path)


def spread_figure(result: EnsembleResult, path):
    """Draw each headline figure's value in every configuration, relative to the paper-faithful one, to ``path``."""
    from kneewalker.viz.plots import plot_figure_spread

    spreads = [s for s in result.spreads() if s.name != "gait_segments"]
    return plot_figure_spread({f"{s.title} ({s.unit})" if s.unit else s.title: s.values for s in spreads},
                              [c.choices.label for c in result.configurations], path)


__all__ = [
    "ALTERNATIVES", "PAPER_FAITHFUL", "PRODUCT", "ClaimRobustness", "ConfigurationResult", "EnsembleResult",
    "FigureSpread", "HeadlineFigures", "StudyChoices", "ensemble_design", "plan_gaits", "render_ensemble",
    "run_configuration", "run_ensemble", "spread_figure", "verdict_matrix_figure",
]
