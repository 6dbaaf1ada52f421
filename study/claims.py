"""The paper's claims judged on our results: *agrees*, *differs* or *not tested*, each with its rule.

*Not tested* means the condition a claim is about did not occur: an ankle
limit that never changed the tracking, or a run that failed before the
compared quantity existed. Magnitude claims are judged in direction and in
magnitude separately: the magnitude agrees when our figure is within a
factor of :data:`MAGNITUDE_FACTOR` of the paper's (for a change "+37%" the
factors compared are 1.37 and ours, 1 + change).

Every verdict is computed from a :class:`ClaimEvidence`, whose figures
``results.json`` holds (its ``scenarios``, ``ankle`` and ``settings``), so the
claims can be re-judged from the file alone.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

from kneewalker.study.future_work import PAPER_GAIT, FutureWorkSection, walks_from
from kneewalker.study.human_timing import GPS_TARGET, HumanTiming
from kneewalker.study.records import UNLIMITED, ZERO_ANKLE, Condition, Outcome, Scenario, mass_condition

AGREES, DIFFERS, NOT_TESTED = "agrees", "differs", "not tested"
#: The three verdicts a claim can get.
VERDICTS = (AGREES, DIFFERS, NOT_TESTED)

#: A magnitude agrees when ours is within this factor of the paper's (either way).
MAGNITUDE_FACTOR = 1.5
#: An ankle limit "changed the tracking" when it bound and moved the largest error by more than this fraction.
LIMIT_EFFECT = 0.01
#: "Just above 100 N m": from the paper's figure to 25% above it.
PEAK_BAND = (1.0, 1.25)

@dataclass(frozen=True)
class PaperFigures:
    """The paper's figures the claims compare with (its section IV), as ``results.json`` stores them.

    Attributes:
        unlimited_steps: steps both controllers walk without a limit.
        peak_torque: N m, "just above 100".
        smc_over_ctm_error: SMC's largest tracking error over CTM's without a limit ("about 10x").
        limited_smc_over_ctm_error: the same at the ankle limit ("about 50% above").
        mass_090_ctm_error_change, mass_090_smc_error_change: the largest errors' change on the 90% plant.
        mass_110_ctm_steps, mass_110_smc_steps: steps walked on the 110% plant.
        figures: the paper's figure numbers of each experiment.
    """

    unlimited_steps: int
    peak_torque: float
    smc_over_ctm_error: float
    limited_smc_over_ctm_error: float
    mass_090_ctm_error_change: float
    mass_090_smc_error_change: float
    mass_110_ctm_steps: int
    mass_110_smc_steps: int
    figures: dict[str, tuple[int, ...]]

    def to_dict(self) -> dict[str, Any]:
        """The record as JSON-ready dictionaries."""
        return asdict(self)


#: The paper's figures (section IV).
PAPER = PaperFigures(4, 100.0, 10.0, 1.5, 0.37, -0.68, 1, 4, {
    "unlimited": (2, 3, 4, 5), "ankle_limited": (6, 7), "mass_090": (8, 9), "mass_110": (10, 11), "gait": (1,)})
#: The claims' stable identifiers, in the order :func:`evaluate_claims` returns them.
CLAIM_KEYS = ("unlimited.walk", "unlimited.peak", "unlimited.smc_over_ctm", "unlimited.rise_decay",
              "limited.error_grows", "limited.smc_over_ctm", "no_step.no_step", "mass_low.walk",
              "mass_low.ctm_change", "mass_low.smc_change", "mass_high.ctm_fails", "mass_high.smc_walks",
              "passive_ankle.hzd")
#: How the paper's ankle limits "99" and "95" are read: as fractions of each controller's own unlimited peak ankle
#: torque (the study's default: the paper's peak, "just above 100", was at the ankle, ours is not), or as N m.
ANKLE_READINGS = ("relative", "absolute")
#: One of :data:`ANKLE_READINGS`.
AnkleReading = Literal["relative", "absolute"]


@dataclass(frozen=True)
class VerdictRules:
    """The rule parameters, stored in results.json beside the verdicts they decide.

    Attributes:
        magnitude_factor: :data:`MAGNITUDE_FACTOR`.
        limit_effect: :data:`LIMIT_EFFECT`.
        peak_band: :data:`PEAK_BAND`.
    """

    magnitude_factor: float
    limit_effect: float
    peak_band: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        """The record as JSON-ready dictionaries."""
        return asdict(self)


#: The rules the claims are judged by.
RULES = VerdictRules(MAGNITUDE_FACTOR, LIMIT_EFFECT, PEAK_BAND)


@dataclass(frozen=True)
class ClaimRobustnessNote:
    """A claim's robustness over the ensemble, as the report's claims table shows it.

    Attributes:
        word: "robust" or "fragile".
        agrees: in how many configurations it agrees, ``of`` them.
        remedy: what would make it agree ("" when the paper-faithful configuration agrees).
    """

    word: str
    agrees: int
    of: int
    remedy: str


@dataclass(frozen=True)
class ClaimEvidence:
    """What the paper's claims are judged on: the walks and the ankle figures (all stored in ``results.json``).

    Attributes:
        steps, long_steps: the paper's runs and the longer ones.
        mass_scales: the lighter and the heavier plant.
        scenarios: the walks' outcomes by :attr:`kneewalker.study.records.Scenario.key`.
        reading: how the ankle limits were read (:data:`ANKLE_READINGS`).
        limited_fraction, no_step_fraction: the "99" and "95" limits as fractions of each controller's peak.
        limited_limit, no_step_limit: N m, the same limits per controller.
        one_step_fraction: per controller, the ankle limit that still walks one step, over its peak.
        zero_ankle_steps: per controller, the steps walked with the ankle at 0 N m (None without that walk).
        passive_ankle: whether the passive-ankle (HZD) section ran.

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> from kneewalker.study import StudyContext, run_scenario
        >>> from kneewalker.study.records import Outcome, Scenario
        >>> walk = Outcome.of(run_scenario(StudyContext(biped, optimize_gait(biped)), "ctm", steps=1))
        >>> evidence = ClaimEvidence(1, 2, (0.9, 1.1), {Scenario("ctm", UNLIMITED, 1).key: walk}, "relative", 0.99,
        ...                          0.95, {}, {}, {}, None, False)  # one walk; a study's holds them all
        >>> evidence.outcome("ctm", UNLIMITED).steps_completed
        1
    """

    steps: int
    long_steps: int
    mass_scales: tuple[float, float]
    scenarios: dict[str, Outcome]
    reading: AnkleReading
    limited_fraction: float
    no_step_fraction: float
    limited_limit: dict[str, float]
    no_step_limit: dict[str, float]
    one_step_fraction: dict[str, float]
    zero_ankle_steps: dict[str, int] | None
    passive_ankle: bool

    def outcome(self, controller: str, condition: Condition, steps: int | None = None) -> Outcome:
        """The outcome of ``controller`` under ``condition`` for ``steps`` (default: the paper's number)."""
        return self.scenarios[Scenario(controller, condition, self.steps if steps is None else steps).key]


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims beside ours.

    Attributes:
        experiment: the condition (e.g. "plant at 90%").
        claim: the paper's words.
        ours: our figure, in words.
        verdict: one of :data:`VERDICTS`.
        rule: how the verdict was decided.
        figures: the numbers behind ``ours`` (ratios, changes), so the report's numbers are all in results.json.
        key: a stable identifier of the claim (one of :data:`CLAIM_KEYS`), the same whatever the figures, so
            that one claim can be followed across configurations of the study.
        robustness: the claim over the ensemble, when one ran.

    Example:
        >>> claim = Claim("no torque limit", "both controllers walk 4 steps", "CTM 4, SMC 4 of 4 steps", AGREES,
        ...               "agrees if CTM and SMC both complete all 4 steps", key="unlimited.walk")
        >>> claim.agrees, sorted(claim.to_dict())  # no robustness until an ensemble judged it
        (True, ['claim', 'experiment', 'figures', 'key', 'ours', 'rule', 'verdict'])
    """

    experiment: str
    claim: str
    ours: str
    verdict: str
    rule: str
    figures: dict[str, float] = field(default_factory=dict)
    key: str = ""
    robustness: ClaimRobustnessNote | None = None

    def to_dict(self) -> dict[str, Any]:
        """The claim as JSON-ready dictionaries (its robustness only once the ensemble has judged it)."""
        data = asdict(self)
        if self.robustness is None:
            del data["robustness"]
        return data

    @property
    def agrees(self) -> bool:
        """Whether the verdict is that ours agrees with the paper."""
        return self.verdict == AGREES


def _judge(ok: bool) -> str:
    return AGREES if ok else DIFFERS


def _magnitude(ours_factor: float, paper_factor: float) -> tuple[bool, bool, float]:
    """(direction agrees, magnitude agrees, ours / paper) for two factors (ratios, or 1 + change)."""
    same_side = (ours_factor - 1.0) * (paper_factor - 1.0) > 0
    ratio = ours_factor / paper_factor if paper_factor > 0 else math.inf
    return same_side, 1.0 / MAGNITUDE_FACTOR <= ratio <= MAGNITUDE_FACTOR, ratio


def _magnitude_claim(key: str, experiment: str, claim: str, what: str, ours_factor: float, paper_factor: float,
                     shown: str, tested: bool, why_not: str) -> Claim:
    rule = (f"direction and magnitude: agrees if on the paper's side of 1 and within a factor of "
            f"{MAGNITUDE_FACTOR} of its {paper_factor:.2f}; not tested if {why_not}")
    if not tested:
        return Claim(experiment, claim, f"{what}: not measured ({why_not})", NOT_TESTED, rule,
                     {"paper_factor": paper_factor}, key)
    direction, size, ratio = _magnitude(ours_factor, paper_factor)
    text = (f"{what} {shown}: direction {'agrees' if direction else 'differs'}, "
            f"magnitude {ratio:.2f}x the paper's")
    return Claim(experiment, claim, text, _judge(direction and size), rule,
                 {"ours_factor": ours_factor, "paper_factor": paper_factor, "magnitude_ratio": ratio}, key)


def _limit_experiment(evidence: ClaimEvidence, which: Literal["limited", "no_step"]) -> str:
    """The experiment's name for the "limited" or "no_step" ankle limit."""
    if which == "limited":
        limits, fraction = evidence.limited_limit, evidence.limited_fraction
    else:
        limits, fraction = evidence.no_step_limit, evidence.no_step_fraction
    if evidence.reading == "absolute":
        return f"ankle limit {min(limits.values()):.0f} N m"
    return f"ankle limit {100 * fraction:.0f}% of peak"


def _limit_changed_tracking(limited: Outcome, unlimited: Outcome) -> bool:
    """The limit bound and moved the largest tracking error (or ended the walk)."""
    if limited.saturated_samples == 0:
        return False
    if limited.steps_completed < unlimited.steps_completed:
        return True
    return abs(limited.max_error / unlimited.max_error - 1.0) > LIMIT_EFFECT


def evaluate_claims(evidence: ClaimEvidence, ankle_limited: Condition, ankle_no_step: Condition) -> list[Claim]:
    """The paper's claims (its section IV) judged on our results.

    Args:
        evidence: the walks and ankle figures (:meth:`kneewalker.study.StudyResult.evidence` for a study).
        ankle_limited, ankle_no_step: the conditions standing for the paper's "99" and "95 or below"
            (fractions of each controller's own unlimited peak ankle torque).

    Example:
        The claims of a study judged again, after a change to one of its walks:

        >>> import dataclasses, tempfile
        >>> from kneewalker.study.paper import ANKLE_LIMITED, ANKLE_NO_STEP, StudySettings, reproduce
        >>> tiny = StudySettings(steps=1, long_steps=2, sweep_fractions=(1.0, 0.0), threshold_tolerance=10.0,
        ...                      floquet_settle_steps=1, basin_speeds=(1.0,), basin_offsets=(0.0,), html=False)
        >>> result = reproduce(tempfile.mkdtemp(), tiny, workers=1)
        >>> claims = evaluate_claims(result.evidence(), ANKLE_LIMITED, ANKLE_NO_STEP)
        >>> [c.verdict for c in claims] == [c.verdict for c in result.claims]  # as the study judged them
        True
        >>> evidence = result.evidence()
        >>> key = Scenario("ctm", UNLIMITED, 1).key
        >>> evidence.scenarios[key] = dataclasses.replace(evidence.scenarios[key], steps_completed=0)  # CTM fell
        >>> evaluate_claims(evidence, ANKLE_LIMITED, ANKLE_NO_STEP)[0].verdict
        'differs'
    """
    ctm, smc = (evidence.outcome(c, UNLIMITED) for c in ("ctm", "smc"))
    return [*_unlimited_claims(evidence, ctm, smc), *_ankle_claims(evidence, ctm, smc, ankle_limited, ankle_no_step),
            *_mass_claims(evidence, ctm, smc), passive_ankle_claim(evidence)]


def _unlimited_claims(evidence: ClaimEvidence, ctm: Outcome, smc: Outcome) -> list[Claim]:
    """The claims on the walks without a torque limit (CTM's and SMC's)."""
    n = evidence.steps
    claims = []

    walked = ctm.steps_completed >= n and smc.steps_completed >= n
    claims.append(Claim("no torque limit", f"both controllers walk {PAPER.unlimited_steps} steps",
                        f"CTM {ctm.steps_completed}, SMC {smc.steps_completed} of {n} steps",
                        _judge(walked), f"agrees if CTM and SMC both complete all {n} steps", key="unlimited.walk"))
    peak = max(max(ctm.max_abs_torque), max(smc.max_abs_torque))
    lo, hi = (PAPER.peak_torque * b for b in PEAK_BAND)
    claims.append(Claim("no torque limit", f"peak torque just above {PAPER.peak_torque:.0f} N m",
                        f"peak {peak:.1f} N m", _judge(lo <= peak <= hi),
                        f"agrees if the largest torque of CTM and SMC is within {lo:.0f} to {hi:.0f} N m",
                        {"peak": peak}, "unlimited.peak"))
    ratio = smc.max_error / ctm.max_error
    claims.append(_magnitude_claim("unlimited.smc_over_ctm", "no torque limit",
                                   f"SMC error about {PAPER.smc_over_ctm_error:.0f}x CTM's", "SMC/CTM max error",
                                   ratio, PAPER.smc_over_ctm_error, f"{ratio:.2f}x", walked, "either run fell"))
    rise = []
    for run in (ctm, smc):
        early, late = run.per_step_early_error, run.per_step_late_error
        rise.append(all(early[k] > late[k] for k in range(1, min(len(early), n))))
    rule = "agrees if, in every step after the first, the early error exceeds the late one; not tested if " \
           "either walk has fewer than 2 steps"
    if min(ctm.steps_completed, smc.steps_completed) < 2:
        claims.append(Claim("no torque limit", "errors rise after each impact and decay within the step",
                            "fewer than 2 steps walked", NOT_TESTED, rule, key="unlimited.rise_decay"))
    else:
        claims.append(Claim("no torque limit", "errors rise after each impact and decay within the step",
                            f"rise then decay in every step after the first: CTM {'yes' if rise[0] else 'no'}, "
                            f"SMC {'yes' if rise[1] else 'no'}", _judge(all(rise)), rule, key="unlimited.rise_decay"))

    return claims


def _ankle_claims(evidence: ClaimEvidence, ctm: Outcome, smc: Outcome, ankle_limited: Condition,
                  ankle_no_step: Condition) -> list[Claim]:
    """The claims on the paper's ankle limits "99" and "95 or below" (``ctm``, ``smc``: the unlimited walks)."""
    long_n = evidence.long_steps
    get = evidence.outcome
    claims = []
    experiment = _limit_experiment(evidence, "limited")
    long_ctm, long_smc = (get(c, ankle_limited, long_n) for c in ("ctm", "smc"))
    free_ctm, free_smc = (get(c, UNLIMITED, long_n) for c in ("ctm", "smc"))
    effective = _limit_changed_tracking(long_ctm, free_ctm) and _limit_changed_tracking(long_smc, free_smc)
    why_not = (f"the limit did not change the tracking (bound in {long_ctm.saturated_samples} and "
               f"{long_smc.saturated_samples} control periods, largest errors within "
               f"{100 * LIMIT_EFFECT:.0f}% of the unlimited runs')")
    rule = (f"agrees if both walks fail within {long_n} steps with the last step's error above the first's; "
            f"not tested if the limit did not change either controller's tracking "
            f"(no clipping, or largest error within {100 * LIMIT_EFFECT:.0f}%)")
    summary = (f"CTM {long_ctm.steps_completed} of {long_n} steps ({long_ctm.failure or 'no failure'}), "
               f"SMC {long_smc.steps_completed} ({long_smc.failure or 'no failure'})")
    if not effective:
        claims.append(Claim(experiment, "error grows step by step until a constraint is violated",
                            f"{summary}; {why_not}", NOT_TESTED, rule, key="limited.error_grows"))
    else:
        grows = [run.steps_completed < long_n and len(run.per_step_max_error) >= 2
                 and run.per_step_max_error[-1] > run.per_step_max_error[0] for run in (long_ctm, long_smc)]
        claims.append(Claim(experiment, "error grows step by step until a constraint is violated", summary,
                            _judge(all(grows)), rule, key="limited.error_grows"))
    short_ctm, short_smc = (get(c, ankle_limited) for c in ("ctm", "smc"))
    short_effective = _limit_changed_tracking(short_ctm, ctm) and _limit_changed_tracking(short_smc, smc)
    ratio_l = short_smc.max_error / short_ctm.max_error
    claims.append(_magnitude_claim("limited.smc_over_ctm", experiment, "SMC error about 50% above CTM's",
                                   "SMC/CTM max error", ratio_l, PAPER.limited_smc_over_ctm_error,
                                   f"{ratio_l:.2f}x", short_effective, "the limit did not change the tracking"))

    no_ctm, no_smc = (get(c, ankle_no_step) for c in ("ctm", "smc"))
    one_step = evidence.one_step_fraction
    text = (f"CTM {no_ctm.steps_completed}, SMC {no_smc.steps_completed} steps; one step needs: CTM "
            f"{one_step['ctm']:.2f} P, SMC {one_step['smc']:.2f} P")
    rule = "agrees if neither completes a step; not tested if the limit never clipped a torque"
    bound = no_ctm.saturated_samples > 0 and no_smc.saturated_samples > 0
    walked = max(no_ctm.steps_completed, no_smc.steps_completed)
    claims.append(Claim(f"{_limit_experiment(evidence, 'no_step')} or below", "neither controller completes one step",
                        text, _judge(walked == 0) if bound else NOT_TESTED, rule, key="no_step.no_step"))

    return claims


def _mass_claims(evidence: ClaimEvidence, ctm: Outcome, smc: Outcome) -> list[Claim]:
    """The claims on the plants lighter and heavier than the controllers' model (``ctm``, ``smc``: nominal)."""
    n = evidence.steps
    get = evidence.outcome
    claims = []
    low, high = (mass_condition(s) for s in evidence.mass_scales)
    low_ctm, low_smc = (get(c, low) for c in ("ctm", "smc"))
    low_pct = 100 * low.mass_scale
    claims.append(Claim(f"plant at {low_pct:.0f}%", f"both walk {PAPER.unlimited_steps} steps",
                        f"CTM {low_ctm.steps_completed}, SMC {low_smc.steps_completed} of {n}",
                        _judge(min(low_ctm.steps_completed, low_smc.steps_completed) >= n),
                        f"agrees if CTM and SMC both complete all {n} steps", key="mass_low.walk"))
    for name, at_low, free, paper, claim_key in (
            ("CTM", low_ctm, ctm, PAPER.mass_090_ctm_error_change, "mass_low.ctm_change"),
            ("SMC", low_smc, smc, PAPER.mass_090_smc_error_change, "mass_low.smc_change")):
        change = at_low.max_error / free.max_error - 1.0
        tested = at_low.steps_completed >= n and free.steps_completed >= n
        claims.append(_magnitude_claim(claim_key, f"plant at {low_pct:.0f}%",
                                       f"{name} max error {100 * paper:+.0f}% vs nominal",
                                       f"{name} max error change", 1.0 + change, 1.0 + paper,
                                       f"{100 * change:+.1f}%", tested, "either run fell"))
    high_ctm, high_smc = (get(c, high) for c in ("ctm", "smc"))
    high_pct = 100 * high.mass_scale
    claims.append(Claim(f"plant at {high_pct:.0f}%", f"CTM completes {PAPER.mass_110_ctm_steps} step",
                        f"CTM {high_ctm.steps_completed} of {n}", _judge(high_ctm.steps_completed < n),
                        f"agrees if CTM fails before completing {n} steps", key="mass_high.ctm_fails"))
    claims.append(Claim(f"plant at {high_pct:.0f}%", f"SMC completes all {PAPER.mass_110_smc_steps}",
                        f"SMC {high_smc.steps_completed} of {n}", _judge(high_smc.steps_completed >= n),
                        f"agrees if SMC completes all {n} steps", key="mass_high.smc_walks"))
    return claims


def passive_ankle_claim(evidence: ClaimEvidence) -> Claim:
    """The new row: a controller for the underactuated walker walks with no ankle torque where CTM and SMC cannot."""
    claim = "a controller designed for the underactuated walker walks with no ankle torque where CTM and SMC cannot"
    rule = ("agrees if HZD walks all the long-run steps with the ankle at 0 N m while CTM and SMC at 0 N m do not "
            "complete the paper's steps; not tested if the HZD section did not run")
    experiment = "ankle at 0 N m (beyond the paper)"
    zero = evidence.zero_ankle_steps
    if not evidence.passive_ankle or zero is None:
        return Claim(experiment, claim, "not measured (no HZD section or no 0 N m row)", NOT_TESTED, rule,
                     key="passive_ankle.hzd")
    n, long_n = evidence.steps, evidence.long_steps
    hzd_steps = evidence.outcome("hzd", ZERO_ANKLE, long_n).steps_completed
    ctm, smc = zero["ctm"], zero["smc"]
    ours = f"HZD {hzd_steps} of {long_n} steps; CTM {ctm}, SMC {smc} of {n}"
    verdict = AGREES if hzd_steps >= long_n and ctm < n and smc < n else DIFFERS
    return Claim(experiment, claim, ours, verdict, rule,
                 {"hzd_steps": hzd_steps, "ctm_steps": ctm, "smc_steps": smc}, "passive_ankle.hzd")


#: The two rows of ``reproduce --future-work`` (beyond the paper), in the order :func:`future_work_claims` gives.
FUTURE_WORK_KEYS = ("slip.ranking", "slip.second_order")


def future_work_claims(section: FutureWorkSection) -> list[Claim]:
    """The future-work section's two rows (:mod:`kneewalker.study.future_work`).

    * Slip and the paper's controllers: does the paper's robustness ranking (SMC over CTM) carry over to a
      floor that lets the foot slide? Agrees if SMC needs less friction to walk the long runs' steps than CTM
      on the paper's gait, by more than the bisection's bracket; differs otherwise.
    * The higher-order controller: agrees if the second-order sliding mode walks every step on every plant with
      a mass error, the ankle at 0 N m, with its virtual constraints' largest output below HZD's on each.
    """
    n = section.steps
    claims = []
    experiment = "feet that slip (beyond the paper)"
    claim = "SMC's robustness over CTM carries over to a slipping foot: it walks on less friction"
    rule = (f"agrees if the smallest scanned mu from which SMC walks {n} steps on every scanned floor is below "
            "CTM's (the paper's gait); differs otherwise (the bisections, which assume a monotonic answer, are in "
            "the report)")
    ctm, smc = (walks_from(section, c, PAPER_GAIT) for c in ("ctm", "smc"))
    if ctm is None or smc is None:
        claims.append(Claim(experiment, claim, "not measured (a controller does not walk even at mu 1)", NOT_TESTED,
                            rule, key=FUTURE_WORK_KEYS[0]))
    else:
        ours = f"every floor walks from mu {smc:g} for SMC, from {ctm:g} for CTM"
        claims.append(Claim(experiment, claim, ours, _judge(smc < ctm), rule, {"smc_mu": smc, "ctm_mu": ctm},
                            FUTURE_WORK_KEYS[0]))
    runs = [r for r in section.second_order if r.mass_scale != 1.0]
    by = {(r.controller, r.mass_scale): r for r in runs}
    scales = sorted({r.mass_scale for r in runs})
    walked = sum(by[("hzd-smc", s)].steps_completed >= n for s in scales)
    closer = sum(by[("hzd-smc", s)].max_output < by[("hzd", s)].max_output for s in scales)
    hzd_walked = sum(by[("hzd", s)].steps_completed >= n for s in scales)
    span = f"{100 * scales[0]:.0f}-{100 * scales[-1]:.0f}%"
    claims.append(Claim(
        "passive ankle under mass error (beyond the paper)",
        "a higher-order sliding mode keeps the passive-ankle walk under model uncertainty",
        f"second-order SMC walks {n} steps on {walked} of {len(scales)} plants ({span}), HZD on {hzd_walked}; its "
        f"constraints are closer than HZD's on {closer} of {len(scales)}",
        _judge(walked == len(scales) and closer == len(scales)),
        f"agrees if the second-order sliding mode walks all {n} steps on every plant of {span}, ankle at 0 N m, "
        "with a smaller largest virtual-constraint output than HZD's on each",
        {"walked": walked, "closer": closer, "hzd_walked": hzd_walked, "plants": len(scales)}, FUTURE_WORK_KEYS[1]))
    return claims


#: The two rows of ``reproduce --human-timing`` (beyond the paper), in the order :func:`human_timing_claims` gives.
HUMAN_TIMING_KEYS = ("timing.gps", "timing.tracking")


def human_timing_claims(section: HumanTiming) -> list[Claim]:
    """The human-like timing section's two rows (:mod:`kneewalker.study.human_timing`).

    * Double support and a person's timing: agrees if the two-domain human step's time-normalised gait profile
      score is at most the target (6 deg) and below the one-domain human-like gait's; differs otherwise.
    * The paper's controllers in double support: agrees if CTM, SMC and the QP all walk every step of the human
      two-domain step on every plant of the section (90% to 110%); differs otherwise.
    """
    human, baseline = section.human, section.baseline()
    experiment = "double support and push-off (beyond the paper)"
    claims = [Claim(
        experiment, "with a double support of the class's share the gait follows a person in time as well",
        f"GPS {human.gps_time:.2f} deg time-normalised (one domain {baseline.gps_time:.2f}); knee moment "
        f"{human.knee_moment:.3f} N m/kg RMS (one domain {baseline.knee_moment:.3f})",
        _judge(human.gps_time <= GPS_TARGET and human.gps_time < baseline.gps_time),
        f"agrees if the two-domain human step's time-normalised GPS is at most {GPS_TARGET:g} deg and below the "
        "one-domain human-like gait's",
        {"gps_time": human.gps_time, "baseline_gps_time": baseline.gps_time, "knee_moment": human.knee_moment},
        HUMAN_TIMING_KEYS[0])]
    rows = section.tracking
    walked = sum(r.walked for r in rows)
    plants = sorted({r.mass_scale for r in rows})
    span = f"{100 * plants[0]:.0f}-{100 * plants[-1]:.0f}%" if plants else "no plant"
    failed = ", ".join(f"{r.controller.upper()} at {100 * r.mass_scale:.0f}% ({r.failure})" for r in rows
                       if not r.walked)
    claims.append(Claim(
        experiment, "CTM, SMC and the QP track a step with double support under model uncertainty",
        f"{walked} of {len(rows)} walks complete every step" + (f"; not {failed}" if failed else ""),
        _judge(bool(rows) and walked == len(rows)),
        f"agrees if every controller walks every step on every plant of {span}, in its constrained form (CTM, "
        "SMC) or within both friction cones (the QP)", {"walked": walked, "walks": len(rows)}, HUMAN_TIMING_KEYS[1]))
    return claims
