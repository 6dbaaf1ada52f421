"""The paper's claims judged on our results: *agrees*, *differs* or *not tested*, each with its rule.

*Not tested* means the condition a claim is about did not occur: an ankle
limit that never changed the tracking, or a run that failed before the
compared quantity existed. Magnitude claims are judged in direction and in
magnitude separately: the magnitude agrees when our figure is within a
factor of :data:`MAGNITUDE_FACTOR` of the paper's (for a change "+37%" the
factors compared are 1.37 and ours, 1 + change).

Every verdict is computed from the content of ``results.json`` (its
``scenarios``, ``ankle`` and ``settings``), so the claims can be re-judged
from the file alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from kneewalker.study.records import UNLIMITED, ZERO_ANKLE, Condition, Outcome, StudyResults, mass_condition

if TYPE_CHECKING:
    from kneewalker.study.human_timing import HumanTiming

AGREES, DIFFERS, NOT_TESTED = "agrees", "differs", "not tested"
#: The three verdicts a claim can get.
VERDICTS = (AGREES, DIFFERS, NOT_TESTED)

#: A magnitude agrees when ours is within this factor of the paper's (either way).
MAGNITUDE_FACTOR = 1.5
#: An ankle limit "changed the tracking" when it bound and moved the largest error by more than this fraction.
LIMIT_EFFECT = 0.01
#: "Just above 100 N m": from the paper's figure to 25% above it.
PEAK_BAND = (1.0, 1.25)

#: The paper's figures the claims compare with (section IV).
PAPER = {
    "unlimited_steps": 4, "peak_torque": 100.0, "smc_over_ctm_error": 10.0,
    "limited_smc_over_ctm_error": 1.5,
    "mass_090_ctm_error_change": 0.37, "mass_090_smc_error_change": -0.68,
    "mass_110_ctm_steps": 1, "mass_110_smc_steps": 4,
    "figures": {"unlimited": [2, 3, 4, 5], "ankle_limited": [6, 7], "mass_090": [8, 9], "mass_110": [10, 11],
                "gait": [1]},
}
#: The claims' stable identifiers, in the order :func:`evaluate_claims` returns them.
CLAIM_KEYS = ("unlimited.walk", "unlimited.peak", "unlimited.smc_over_ctm", "unlimited.rise_decay",
              "limited.error_grows", "limited.smc_over_ctm", "no_step.no_step", "mass_low.walk",
              "mass_low.ctm_change", "mass_low.smc_change", "mass_high.ctm_fails", "mass_high.smc_walks",
              "passive_ankle.hzd")
#: How the paper's ankle limits "99" and "95" are read: as fractions of each controller's own unlimited peak ankle
#: torque (the study's default: the paper's peak, "just above 100", was at the ankle, ours is not), or as N m.
ANKLE_READINGS = ("relative", "absolute")
#: The rule parameters, stored in results.json beside the verdicts they decide.
RULES = {"magnitude_factor": MAGNITUDE_FACTOR, "limit_effect": LIMIT_EFFECT, "peak_band": list(PEAK_BAND)}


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
    """

    experiment: str
    claim: str
    ours: str
    verdict: str
    rule: str
    figures: dict[str, float] = field(default_factory=dict)
    key: str = ""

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


def _limit_experiment(ankle: dict[str, Any], which: str) -> str:
    """The experiment's name for the "limited" or "no_step" ankle limit of results.json's ``ankle`` section."""
    if ankle.get("reading", "relative") == "absolute":
        return f"ankle limit {min(ankle[which + '_limit'].values()):.0f} N m"
    return f"ankle limit {100 * ankle[which + '_fraction']:.0f}% of peak"


def _limit_changed_tracking(limited: Outcome, unlimited: Outcome) -> bool:
    """The limit bound and moved the largest tracking error (or ended the walk)."""
    if limited.saturated_samples == 0:
        return False
    if limited.steps_completed < unlimited.steps_completed:
        return True
    return abs(limited.max_error / unlimited.max_error - 1.0) > LIMIT_EFFECT


def evaluate_claims(results: dict[str, Any], ankle_limited: Condition, ankle_no_step: Condition) -> list[Claim]:
    """The paper's claims (its section IV) judged on our results.

    Args:
        results: the content of results.json.
        ankle_limited, ankle_no_step: the conditions standing for the paper's "99" and "95 or below"
            (fractions of each controller's own unlimited peak ankle torque).
    """
    study = StudyResults(results)
    free = {c: study.outcome(c, UNLIMITED) for c in ("ctm", "smc")}
    ankle = _ankle_claims(study, results["ankle"], free, ankle_limited, ankle_no_step)
    return [*_unlimited_claims(study, free), *ankle, *_mass_claims(study, results, free), passive_ankle_claim(results)]


def _unlimited_claims(study: StudyResults, free: dict[str, Outcome]) -> list[Claim]:
    """The claims on the walks without a torque limit (``free``: CTM's and SMC's)."""
    n = study.steps
    both = ("ctm", "smc")
    claims = []

    walked = all(free[c].steps_completed >= n for c in both)
    claims.append(Claim("no torque limit", f"both controllers walk {PAPER['unlimited_steps']} steps",
                        f"CTM {free['ctm'].steps_completed}, SMC {free['smc'].steps_completed} of {n} steps",
                        _judge(walked), f"agrees if CTM and SMC both complete all {n} steps", key="unlimited.walk"))
    peak = max(max(free[c].max_abs_torque) for c in both)
    lo, hi = (PAPER["peak_torque"] * b for b in PEAK_BAND)
    claims.append(Claim("no torque limit", f"peak torque just above {PAPER['peak_torque']:.0f} N m",
                        f"peak {peak:.1f} N m", _judge(lo <= peak <= hi),
                        f"agrees if the largest torque of CTM and SMC is within {lo:.0f} to {hi:.0f} N m",
                        {"peak": peak}, "unlimited.peak"))
    ratio = free["smc"].max_error / free["ctm"].max_error
    claims.append(_magnitude_claim("unlimited.smc_over_ctm", "no torque limit",
                                   f"SMC error about {PAPER['smc_over_ctm_error']:.0f}x CTM's", "SMC/CTM max error",
                                   ratio, PAPER["smc_over_ctm_error"], f"{ratio:.2f}x", walked, "either run fell"))
    rise = []
    for c in both:
        early, late = free[c].per_step_early_error, free[c].per_step_late_error
        rise.append(all(early[k] > late[k] for k in range(1, min(len(early), n))))
    rule = "agrees if, in every step after the first, the early error exceeds the late one; not tested if " \
           "either walk has fewer than 2 steps"
    if min(free[c].steps_completed for c in both) < 2:
        claims.append(Claim("no torque limit", "errors rise after each impact and decay within the step",
                            "fewer than 2 steps walked", NOT_TESTED, rule, key="unlimited.rise_decay"))
    else:
        claims.append(Claim("no torque limit", "errors rise after each impact and decay within the step",
                            f"rise then decay in every step after the first: CTM {'yes' if rise[0] else 'no'}, "
                            f"SMC {'yes' if rise[1] else 'no'}", _judge(all(rise)), rule, key="unlimited.rise_decay"))

    return claims


def _ankle_claims(study: StudyResults, lim: dict[str, Any], free: dict[str, Outcome], ankle_limited: Condition,
                  ankle_no_step: Condition) -> list[Claim]:
    """The claims on the paper's ankle limits "99" and "95 or below" (``lim``: results.json's ankle section)."""
    long_n = study.long_steps
    get = study.outcome
    both = ("ctm", "smc")
    claims = []
    experiment = _limit_experiment(lim, "limited")
    long_free = {c: get(c, UNLIMITED, long_n) for c in both}
    long_lim = {c: get(c, ankle_limited, long_n) for c in both}
    effective = all(_limit_changed_tracking(long_lim[c], long_free[c]) for c in both)
    why_not = (f"the limit did not change the tracking (bound in {long_lim['ctm'].saturated_samples} and "
               f"{long_lim['smc'].saturated_samples} control periods, largest errors within "
               f"{100 * LIMIT_EFFECT:.0f}% of the unlimited runs')")
    rule = (f"agrees if both walks fail within {long_n} steps with the last step's error above the first's; "
            f"not tested if the limit did not change either controller's tracking "
            f"(no clipping, or largest error within {100 * LIMIT_EFFECT:.0f}%)")
    summary = (f"CTM {long_lim['ctm'].steps_completed} of {long_n} steps ({long_lim['ctm'].failure or 'no failure'}), "
               f"SMC {long_lim['smc'].steps_completed} ({long_lim['smc'].failure or 'no failure'})")
    if not effective:
        claims.append(Claim(experiment, "error grows step by step until a constraint is violated",
                            f"{summary}; {why_not}", NOT_TESTED, rule, key="limited.error_grows"))
    else:
        grows = [long_lim[c].steps_completed < long_n and len(long_lim[c].per_step_max_error) >= 2
                 and long_lim[c].per_step_max_error[-1] > long_lim[c].per_step_max_error[0] for c in both]
        claims.append(Claim(experiment, "error grows step by step until a constraint is violated", summary,
                            _judge(all(grows)), rule, key="limited.error_grows"))
    short_lim = {c: get(c, ankle_limited) for c in both}
    short_effective = all(_limit_changed_tracking(short_lim[c], free[c]) for c in both)
    ratio_l = short_lim["smc"].max_error / short_lim["ctm"].max_error
    claims.append(_magnitude_claim("limited.smc_over_ctm", experiment, "SMC error about 50% above CTM's",
                                   "SMC/CTM max error", ratio_l, PAPER["limited_smc_over_ctm_error"],
                                   f"{ratio_l:.2f}x", short_effective, "the limit did not change the tracking"))

    no_step = {c: get(c, ankle_no_step) for c in both}
    thresholds = lim["thresholds"]
    text = (f"CTM {no_step['ctm'].steps_completed}, SMC {no_step['smc'].steps_completed} steps; one step needs: CTM "
            f"{thresholds['ctm']['one_step']['fraction_of_peak']:.2f} P, SMC "
            f"{thresholds['smc']['one_step']['fraction_of_peak']:.2f} P")
    rule = "agrees if neither completes a step; not tested if the limit never clipped a torque"
    bound = all(no_step[c].saturated_samples > 0 for c in both)
    claims.append(Claim(f"{_limit_experiment(lim, 'no_step')} or below", "neither controller completes one step",
                        text, _judge(max(o.steps_completed for o in no_step.values()) == 0) if bound else NOT_TESTED,
                        rule, key="no_step.no_step"))

    return claims


def _mass_claims(study: StudyResults, results: dict[str, Any], free: dict[str, Outcome]) -> list[Claim]:
    """The claims on the plants lighter and heavier than the controllers' model."""
    n = study.steps
    get = study.outcome
    both = ("ctm", "smc")
    claims = []
    low, high = (mass_condition(s) for s in results["settings"]["mass_scales"])
    at_low = {c: get(c, low) for c in both}
    low_pct = 100 * low.mass_scale
    claims.append(Claim(f"plant at {low_pct:.0f}%", f"both walk {PAPER['unlimited_steps']} steps",
                        f"CTM {at_low['ctm'].steps_completed}, SMC {at_low['smc'].steps_completed} of {n}",
                        _judge(min(o.steps_completed for o in at_low.values()) >= n),
                        f"agrees if CTM and SMC both complete all {n} steps", key="mass_low.walk"))
    for c, key, claim_key in (("ctm", "mass_090_ctm_error_change", "mass_low.ctm_change"),
                               ("smc", "mass_090_smc_error_change", "mass_low.smc_change")):
        change = at_low[c].max_error / free[c].max_error - 1.0
        paper = PAPER[key]
        tested = at_low[c].steps_completed >= n and free[c].steps_completed >= n
        claims.append(_magnitude_claim(claim_key, f"plant at {low_pct:.0f}%",
                                       f"{c.upper()} max error {100 * paper:+.0f}% vs nominal",
                                       f"{c.upper()} max error change", 1.0 + change, 1.0 + paper,
                                       f"{100 * change:+.1f}%", tested, "either run fell"))
    at_high = {c: get(c, high) for c in both}
    high_pct = 100 * high.mass_scale
    claims.append(Claim(f"plant at {high_pct:.0f}%", f"CTM completes {PAPER['mass_110_ctm_steps']} step",
                        f"CTM {at_high['ctm'].steps_completed} of {n}", _judge(at_high["ctm"].steps_completed < n),
                        f"agrees if CTM fails before completing {n} steps", key="mass_high.ctm_fails"))
    claims.append(Claim(f"plant at {high_pct:.0f}%", f"SMC completes all {PAPER['mass_110_smc_steps']}",
                        f"SMC {at_high['smc'].steps_completed} of {n}", _judge(at_high["smc"].steps_completed >= n),
                        f"agrees if SMC completes all {n} steps", key="mass_high.smc_walks"))
    return claims


def passive_ankle_claim(results: dict[str, Any]) -> Claim:
    """The new row: a controller for the underactuated walker walks with no ankle torque where CTM and SMC cannot."""
    claim = "a controller designed for the underactuated walker walks with no ankle torque where CTM and SMC cannot"
    rule = ("agrees if HZD walks all the long-run steps with the ankle at 0 N m while CTM and SMC at 0 N m do not "
            "complete the paper's steps; not tested if the HZD section did not run")
    experiment = "ankle at 0 N m (beyond the paper)"
    section = results.get("hzd")
    zero_row = next((row for row in results["ankle"]["sweep"] if row["fraction"] == 0.0), None)
    if not section or zero_row is None:
        return Claim(experiment, claim, "not measured (no HZD section or no 0 N m row)", NOT_TESTED, rule,
                     key="passive_ankle.hzd")
    n, long_n = results["settings"]["steps"], results["settings"]["long_steps"]
    hzd_steps = StudyResults(results).outcome("hzd", ZERO_ANKLE, long_n).steps_completed
    ctm, smc = zero_row["ctm"]["steps_completed"], zero_row["smc"]["steps_completed"]
    ours = f"HZD {hzd_steps} of {long_n} steps; CTM {ctm}, SMC {smc} of {n}"
    verdict = AGREES if hzd_steps >= long_n and ctm < n and smc < n else DIFFERS
    return Claim(experiment, claim, ours, verdict, rule,
                 {"hzd_steps": hzd_steps, "ctm_steps": ctm, "smc_steps": smc}, "passive_ankle.hzd")


#: The two rows of ``reproduce --future-work`` (beyond the paper), in the order :func:`future_work_claims` gives.
FUTURE_WORK_KEYS = ("slip.ranking", "slip.second_order")


def future_work_claims(results: dict[str, Any]) -> list[Claim]:
    """The future-work section's two rows, judged on ``results["future_work"]``.

    * Slip and the paper's controllers: does the paper's robustness ranking (SMC over CTM) carry over to a
      floor that lets the foot slide? Agrees if SMC needs less friction to walk the long runs' steps than CTM
      on the paper's gait, by more than the bisection's bracket; differs otherwise.
    * The higher-order controller: agrees if the second-order sliding mode walks every step on every plant with
      a mass error, the ankle at 0 N m, with its virtual constraints' largest output below HZD's on each.
    """
    from kneewalker.study.future_work import PAPER_GAIT, walks_from

    section = results["future_work"]
    n = section["steps"]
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
    runs = [r for r in section["second_order"] if r["mass_scale"] != 1.0]
    by = {(r["controller"], r["mass_scale"]): r for r in runs}
    scales = sorted({r["mass_scale"] for r in runs})
    walked = sum(by[("hzd-smc", s)]["steps_completed"] >= n for s in scales)
    closer = sum(by[("hzd-smc", s)]["max_output"] < by[("hzd", s)]["max_output"] for s in scales)
    hzd_walked = sum(by[("hzd", s)]["steps_completed"] >= n for s in scales)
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
    from kneewalker.study.human_timing import GPS_TARGET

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
