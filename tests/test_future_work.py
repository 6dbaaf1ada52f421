"""reproduce --future-work: friction thresholds and floors, the gait planned inside the cone, the second-order
sliding mode beside HZD, and the two claim rows beyond the paper."""

from __future__ import annotations

import dataclasses
import json

import pytest

from kneewalker.planning import Gait
from kneewalker.study import StudyContext, run_scenario
from kneewalker.study.claims import FUTURE_WORK_KEYS, VERDICTS, future_work_claims
from kneewalker.study.future_work import (
    FLOORS,
    PAPER_GAIT,
    PASSIVE_GAIT,
    PLANNED_FRICTION,
    SCAN,
    FutureWorkSection,
    walks_from,
)
from kneewalker.study.paper import QUICK, reproduce
from kneewalker.study.records import record_from_dict


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("future")
    settings = dataclasses.replace(QUICK, html=False, future_work=True)
    return out, reproduce(out, settings, workers=2)


@pytest.mark.slow
def test_the_section_is_written(study):
    out, results = study
    section = json.loads((out / "results.json").read_text())["future_work"]
    n = section["steps"]
    assert n == QUICK.long_steps
    pairs = {(t["controller"], t["gait"]) for t in section["thresholds"]}
    assert len(pairs) == 8 and ("hzd-smc", PASSIVE_GAIT) in pairs
    floors = {(r["controller"], r["gait"], r["friction"]) for r in section["floor_runs"]}
    assert len(floors) == 8 * len({*FLOORS, *SCAN})
    # Every controller walks on the widest floor, and nothing slides where the foot never needs the cone.
    for r in section["floor_runs"]:
        if r["friction"] == 1.0:
            assert r["steps_completed"] == n and r["slides"] == 0, r
        assert r["slip_distance"] >= 0.0 and r["sliding_energy"] >= 0.0
    # The gait planned inside the cone needs no more than the cone at its knots, the paper's gait more.
    gait = section["planned_gait"]
    assert gait["max_friction_ratio"] <= PLANNED_FRICTION + 1e-6 < gait["paper_max_friction_ratio"]
    assert {(r["controller"], r["mass_scale"]) for r in section["second_order"]} == {
        (c, s) for c in ("hzd", "hzd-smc") for s in (0.8, 0.9, 1.0, 1.1, 1.2)}
    assert section["first_order_zero_ankle"]["steps_completed"] == 0  # SMC needs its ankle
    assert (out / "fig_friction_floors.png").stat().st_size > 10_000
    report = (out / "report.md").read_text()
    assert "## Beyond the paper: feet that slip" in report and "every scanned floor walks from" in report
    keys = [c.key for c in results.claims]
    assert keys[-2:] == list(FUTURE_WORK_KEYS)
    assert all(c.verdict in VERDICTS for c in results.claims)


@pytest.mark.slow
def test_friction_brackets_hold_on_direct_runs(study, biped):
    """The bisection's bracket, rerun in this process: it walks at walks_at and not at fails_at."""
    out, results = study
    section = results.future_work
    n = section.steps
    gaits = {PAPER_GAIT: Gait.load(out / "gait.json"), PASSIVE_GAIT: Gait.load(out / "gait_hzd.json")}
    for t in section.thresholds:
        if t.gait not in gaits or t.walks_at is None or t.fails_at is None:
            continue
        assert 0.0 < t.walks_at - t.fails_at <= t.tolerance
        context = StudyContext(biped, gaits[t.gait])
        ankle = 0.0 if t.controller.startswith("hzd") else None

        def steps(mu, t=t, context=context, ankle=ankle):
            return run_scenario(context.on_floor(mu), t.controller, steps=n, ankle_limit=ankle).steps_completed

        assert steps(t.walks_at) == n and steps(t.fails_at) < n, t


@pytest.mark.slow
def test_the_claims_follow_the_section(study):
    """The section's rows judged again on its results.json content, edited as a user would."""
    out, _ = study
    section = json.loads((out / "results.json").read_text())["future_work"]

    def judged() -> list:
        return future_work_claims(record_from_dict(FutureWorkSection, section))

    for r in section["floor_runs"]:  # SMC walks every floor, CTM only from 0.5
        walks = r["controller"] == "smc" or r["friction"] >= 0.5
        r["steps_completed"] = section["steps"] if walks else 0
    ranking, second = judged()
    assert ranking.verdict == "agrees" and ranking.figures == {"smc_mu": 0.0, "ctm_mu": 0.5}
    assert walks_from(record_from_dict(FutureWorkSection, section), "ctm", PAPER_GAIT) == 0.5
    for r in section["floor_runs"]:
        if r["controller"] == "smc" and r["friction"] == 0.55:
            r["steps_completed"] = 0
    assert judged()[0].verdict == "differs"  # now SMC holds only from 0.6
    for r in section["second_order"]:
        if r["controller"] == "hzd-smc" and r["mass_scale"] == 1.2:
            r["max_output"] = 1.0
    assert judged()[1].verdict == "differs"
    assert second.verdict in VERDICTS
