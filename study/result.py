"""The study's result as one typed record: what ``kneewalker reproduce`` returns and ``results.json`` serialises.

:class:`StudyResult` holds every section of the study as a record (the walks' :class:`Outcome`, the ankle
experiments, the Floquet multipliers, the passive-ankle section, the claims...). :meth:`StudyResult.to_dict` is
the content of ``results.json``, key for key; :meth:`StudyResult.from_dict` and :meth:`StudyResult.load` read a
file back, so the report and the claims can be rendered and re-judged from the file alone.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from kneewalker.planning.gait import Gait, gait_extremes
from kneewalker.planning.human import MAPPINGS, gait_profile
from kneewalker.study.claims import PAPER, RULES, VERDICTS, Claim, ClaimEvidence, PaperFigures, VerdictRules
from kneewalker.study.ensemble import EnsembleResult
from kneewalker.study.future_work import FutureWorkSection
from kneewalker.study.human_timing import HumanTiming
from kneewalker.study.passive_ankle import HZDSection
from kneewalker.study.records import (
    AnkleSection,
    Condition,
    FloquetRecord,
    Outcome,
    Scenario,
    build_record,
)
from kneewalker.walker.biped import Biped
from kneewalker.walker.errors import DataFileError
from kneewalker.walker.result import IMPACT_WINDOW
from kneewalker.walker.settings import Backend, Clock

#: ``results.json``'s format name.
RESULTS_FORMAT = "kneewalker-reproduce"


@dataclass(frozen=True)
class RunSettings:
    """What the study ran with (``results["settings"]``).

    Attributes:
        steps, long_steps: the paper's runs and the longer ones.
        sweep_fractions: the ankle sweep's limits, as fractions of each controller's peak.
        threshold_tolerance: N m, the bisection's bracket.
        controllers: the paper's controllers and the QP.
        floquet_settle_steps: steps walked to the periodic walk before the Floquet multipliers.
        mass_scales: the lighter and the heavier plant.
        control_rate: Hz; backend, clock: the walks' simulator path and control clock.
        basin_speeds, basin_offsets: the HZD basin probe's starts.
        impact_window: s, the part of each step that counts as the impact's kick.
        friction, kinetic_friction: the floor (None: the rolling foot).
    """

    steps: int
    long_steps: int
    sweep_fractions: tuple[float, ...]
    threshold_tolerance: float
    controllers: tuple[str, ...]
    floquet_settle_steps: int
    mass_scales: tuple[float, float]
    control_rate: float
    backend: Backend = "auto"
    clock: Clock = "event"
    basin_speeds: tuple[float, ...] = ()
    basin_offsets: tuple[float, ...] = ()
    impact_window: float = IMPACT_WINDOW
    friction: float | None = None
    kinetic_friction: float | None = None


@dataclass(frozen=True)
class WalkerSummary:
    """The walker: its name, URDF (as given), total mass (kg), leg length and foot radius (m)."""

    name: str
    urdf: str
    total_mass: float
    leg_length: float
    foot_radius: float

    @classmethod
    def of(cls, biped: Biped) -> WalkerSummary:
        """The summary of ``biped``."""
        return cls(biped.body.name, str(biped.urdf_path), biped.total_mass, biped.body.leg_length, biped.foot_radius)


@dataclass(frozen=True)
class ProfileSummary:
    """The gait against the normative class in one stride mapping (:class:`kneewalker.planning.human.GaitProfile`).

    Attributes:
        speed_class: the class; speed: the gait's dimensionless speed.
        gps: deg, the gait profile score; within_sd: the share of the angles' points within one sd.
        limits: what the model cannot match.
        rms: each curve's RMS deviation from the class mean (deg, moments N m/kg), by curve name.
    """

    speed_class: str
    speed: float
    gps: float
    within_sd: float
    limits: tuple[str, ...]
    rms: dict[str, float]


@dataclass(frozen=True)
class GaitSummary:
    """The paper's gait as the study planned it (``results["gait"]``).

    Attributes:
        cost, method, fit, segments: how it was planned and fitted.
        step_time: s; step_length: m; speed: m/s.
        status, iterations, solve_seconds, refinements: IPOPT's answer, its iterations and time (s), the mesh
            refinements.
        periodicity_error, fit_error, replay_error, fit_impact_mismatch, min_clearance, min_knee_flexion: the
            gait's checks (:class:`kneewalker.planning.GaitChecks`).
        peak_torque: N m per joint (the grid's); hip_flexion_range, peak_swing_knee: deg.
        human_profile: against the normative class, by stride mapping ("time", "phase").
    """

    cost: str
    method: str
    fit: str
    segments: int
    step_time: float
    step_length: float
    speed: float
    status: str
    iterations: int
    solve_seconds: float
    periodicity_error: float
    fit_error: float
    replay_error: float
    refinements: int
    fit_impact_mismatch: float
    min_clearance: float
    min_knee_flexion: float
    peak_torque: tuple[float, ...]
    hip_flexion_range: tuple[float, float]
    peak_swing_knee: float
    human_profile: dict[str, ProfileSummary] = field(default_factory=dict)

    @classmethod
    def of(cls, gait: Gait, biped: Biped) -> GaitSummary:
        """The summary of ``gait`` on ``biped`` (its checks, extremes and human profiles)."""
        checks, extremes, solver = gait.checks, gait_extremes(gait), gait.solver
        profiles = {m: gait_profile(gait, biped, m) for m in MAPPINGS}
        return cls(gait.cost, gait.method, gait.fit, gait.segments, gait.step_time, gait.step_length,
                   gait.walking_speed, solver.status, solver.iterations, solver.seconds, checks.periodicity_error,
                   checks.fit_error, checks.replay_error, solver.refinements or 0, checks.fit_impact_mismatch,
                   checks.min_clearance, checks.min_knee_flexion, extremes.peak_torque, extremes.hip_flexion_range,
                   extremes.peak_swing_knee,
                   {m: ProfileSummary(p.speed_class, p.speed, p.gps, p.within_sd, tuple(p.limits),
                                      {c.name: c.rms for c in (*p.angles, *p.moments)})
                    for m, p in profiles.items()})


@dataclass(frozen=True)
class StudyResult:
    """Everything :func:`kneewalker.study.reproduce` measured, as ``results.json`` holds it.

    Attributes:
        settings, walker, gait: what ran, on which walker, tracking which gait.
        scenarios: every walk's outcome by :attr:`kneewalker.study.records.Scenario.key`
            (:meth:`outcome` looks one up).
        ankle: the ankle-limit experiments; floquet: each controller's multipliers.
        hzd: the passive-ankle section (None in a file without it).
        cost_of_transport: each controller's nominal walk's positive work per weight and distance.
        claims: the paper's claims judged on the rest (:meth:`evidence`), and the sections' own rows.
        files: the files written beside results.json.
        wall_time: s, the whole study.
        paper, verdict_rules: the paper's figures and the rules the claims were judged by.
        future_work, human_timing, ensemble: the optional sections (None when not run).

    Example:
        ``reproduce`` returns one, and :meth:`load` reads one back from its file (here, a file of another kind
        is refused):

        >>> from kneewalker.study import StudyResult
        >>> StudyResult.from_dict({"format": "kneewalker-sweep"})
        Traceback (most recent call last):
        ...
        kneewalker.walker.errors.DataFileError: not a results file of `kneewalker reproduce` (format 'kneewalker-sweep')
    """

    settings: RunSettings
    walker: WalkerSummary
    gait: GaitSummary
    scenarios: dict[str, Outcome]
    ankle: AnkleSection
    floquet: dict[str, FloquetRecord]
    hzd: HZDSection | None = None
    cost_of_transport: dict[str, float] = field(default_factory=dict)
    claims: tuple[Claim, ...] = ()
    files: tuple[str, ...] = ()
    wall_time: float = 0.0
    paper: PaperFigures = field(default_factory=lambda: PAPER)
    verdict_rules: VerdictRules = field(default_factory=lambda: RULES)
    future_work: FutureWorkSection | None = None
    human_timing: HumanTiming | None = None
    ensemble: EnsembleResult | None = None

    def outcome(self, controller: str, condition: Condition, steps: int | None = None) -> Outcome:
        """The outcome of ``controller`` under ``condition`` for ``steps`` (default: the paper's number)."""
        return self.scenarios[Scenario(controller, condition, self.settings.steps if steps is None else steps).key]

    def evidence(self) -> ClaimEvidence:
        """What the paper's claims are judged on (:func:`kneewalker.study.evaluate_claims`)."""
        ankle, zero = self.ankle, self.ankle.row_at(0.0)
        return ClaimEvidence(
            self.settings.steps, self.settings.long_steps, self.settings.mass_scales, self.scenarios, "relative",
            ankle.limited_fraction, ankle.no_step_fraction, ankle.limited_limit, ankle.no_step_limit,
            {c: t.one_step.fraction_of_peak for c, t in ankle.thresholds.items()},
            None if zero is None else {c: cell.steps_completed for c, cell in zero.cells.items()},
            self.hzd is not None)

    def verdict_counts(self) -> dict[str, int]:
        """How many claims got each verdict (:data:`kneewalker.study.claims.VERDICTS`)."""
        return {v: sum(c.verdict == v for c in self.claims) for v in VERDICTS}

    def to_dict(self) -> dict[str, Any]:
        """The content of ``results.json`` (records unfolded; non-finite numbers are left to the writer)."""
        data: dict[str, Any] = {
            "format": RESULTS_FORMAT, "version": 1, "settings": asdict(self.settings),
            "walker": asdict(self.walker), "gait": asdict(self.gait), "paper": self.paper.to_dict(),
            "scenarios": {key: o.to_dict() for key, o in self.scenarios.items()}, "ankle": self.ankle.to_dict(),
            "floquet": {c: f.to_dict() for c, f in self.floquet.items()}}
        if self.hzd is not None:
            data["hzd"] = self.hzd.to_dict()
        data.update(cost_of_transport=dict(self.cost_of_transport), verdict_rules=self.verdict_rules.to_dict())
        for name, section in (("future_work", self.future_work), ("human_timing", self.human_timing)):
            if section is not None:
                data[name] = section.to_dict()
        data.update(claims=[c.to_dict() for c in self.claims], files=list(self.files))
        if self.ensemble is not None:
            data["ensemble"] = self.ensemble.to_dict()
        data["wall_time"] = self.wall_time
        return data

    def to_json(self) -> str:
        """The text of ``results.json``: :meth:`to_dict` as strict JSON (non-finite numbers as null)."""
        return json.dumps(_finite(self.to_dict()), indent=1)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> StudyResult:
        """The record from ``results.json``'s content (:meth:`to_dict`).

        Raises:
            DataFileError: not the content of a ``kneewalker reproduce`` results file.
        """
        if not isinstance(data, dict) or data.get("format") != RESULTS_FORMAT:
            raise DataFileError(f"not a results file of `kneewalker reproduce` (format "
                                f"{data.get('format') if isinstance(data, dict) else type(data).__name__!r})")
        try:
            return build_record(cls, data)
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise DataFileError(f"a results file of `kneewalker reproduce` with a missing or malformed field "
                                f"({type(exc).__name__}: {exc})") from exc

    @classmethod
    def load(cls, path: str | Path) -> StudyResult:
        """Read a ``results.json``.

        Raises:
            DataFileError: the file cannot be read or is not a results file (the message names it).
        """
        try:
            data = json.loads(Path(path).read_text())
        except (OSError, ValueError) as exc:
            raise DataFileError(f"{path}: cannot read a results file ({exc})") from exc
        try:
            return cls.from_dict(data)
        except DataFileError as exc:
            raise DataFileError(f"{path}: {exc}") from exc


def _finite(obj: Any) -> Any:
    """Plain Python types, with non-finite floats as None, so results.json stays strict JSON."""
    if isinstance(obj, np.bool_ | bool):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        obj = float(obj)
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj


__all__ = ["RESULTS_FORMAT", "GaitSummary", "ProfileSummary", "RunSettings", "StudyResult", "WalkerSummary"]
