"""The study: reproduce's report, the sweep on local processes and Dask, thresholds, Floquet multipliers."""

from __future__ import annotations

import copy
import dataclasses
import json
import re
import subprocess

import numpy as np
import pytest
from conftest import KNEEWALKER

from kneewalker.study import StudyContext, floquet_multipliers, run_scenario, torque_threshold, walker_floquet
from kneewalker.study.claims import CLAIM_KEYS, NOT_TESTED, VERDICTS, evaluate_claims
from kneewalker.study.ensemble import FRAGILE, PAPER_FAITHFUL, ROBUST, EnsembleResult
from kneewalker.study.paper import ANKLE_LIMITED, ANKLE_NO_STEP, render_report, reproduce
from kneewalker.study.parallel import Payload, Workers
from kneewalker.study.records import UNLIMITED
from kneewalker.study.result import StudyResult
from kneewalker.study.robustness import CELLS_FILE, SweepGrid, parse_range, sweep
from kneewalker.walker.errors import DataFileError


@pytest.fixture(scope="module")
def context(biped, default_gait):
    return StudyContext(biped, default_gait)


@pytest.fixture(scope="module")
def payload(biped, default_gait):
    return Payload.of(biped, default_gait)


@pytest.fixture(scope="module")
def small_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    # A reduced ensemble: the study's own configuration and the paper's limits read as N m.
    ensemble = [PAPER_FAITHFUL, dataclasses.replace(PAPER_FAITHFUL, ankle_reading="absolute")]
    result = reproduce(out, steps=2, long_steps=3, sweep_fractions=(1.0, 0.5, 0.0), threshold_tolerance=2.0,
                       floquet_settle_steps=3, workers=2, html=False, basin_speeds=(0.6, 1.1), basin_offsets=(0.05,),
                       ensemble=ensemble)
    return out, result


@pytest.fixture(scope="module")
def results(small_study) -> dict:
    """The study's results.json, as a user reads it."""
    out, _ = small_study
    return json.loads((out / "results.json").read_text())


def _numbers(obj) -> list[float]:
    if isinstance(obj, bool) or obj is None:
        return []
    if isinstance(obj, int | float):
        return [float(obj)]
    if isinstance(obj, dict):
        return [x for v in obj.values() for x in _numbers(v)]
    if isinstance(obj, list):
        return [x for v in obj for x in _numbers(v)]
    return []


@pytest.mark.slow
def test_reproduce_writes_report_results_and_figures(small_study):
    out, _ = small_study
    for name in ("report.md", "results.json", "gait.json", "fig_gait_tile.png", "fig_unlimited_smc.png",
                 "fig_ankle_sweep.png", "fig_mass_110_ctm.png", "gait_hzd.json", "fig_hzd_phase_portrait.png",
                 "fig_hzd_walk.png"):
        assert (out / name).stat().st_size > 0, name
    on_disk = json.loads((out / "results.json").read_text())
    assert on_disk["claims"] and len(on_disk["scenarios"]) >= 3 * 3 * 2
    # the report names the shipped walker by its package path, the same on every install
    assert "Walker `kneewalker/urdf/kneewalker.urdf`:" in (out / "report.md").read_text()
    assert set(on_disk["floquet"]) == {"ctm", "smc", "qp"}
    # The passive-ankle section: HZD walks every run with its ankle torque exactly 0, on a stable orbit, and
    # of the basin's two starts the slow one falls and the fast one walks back toward the periodic walk.
    hzd = on_disk["hzd"]
    assert all(r["steps_completed"] == r["steps_requested"] and r["max_ankle_torque"] == 0.0 for r in hzd["runs"])
    assert 0 < hzd["orbit"]["multiplier"] < 1 and hzd["orbit"]["fixed_point_vs_gait"] < 1e-3
    slow, fast = hzd["basin"]
    assert slow["steps_completed"] == 0 and fast["steps_completed"] == 3
    assert fast["end_distance"] < fast["start_distance"]
    other = on_disk["ankle"]["other_clock"]
    assert other["clock"] == "fixed" and set(other["thresholds"]) == {"ctm", "smc", "qp"}
    assert set(on_disk["cost_of_transport"]) == {"ctm", "smc", "qp", "hzd"}


@pytest.mark.slow
def test_the_result_is_a_record_that_results_json_serialises(small_study, results):
    """reproduce returns a typed StudyResult; results.json is its serialisation, read back record for record, so
    the report rendered from the file is the report written, character for character."""
    out, result = small_study
    assert isinstance(result, StudyResult)
    text = (out / "results.json").read_text()
    assert result.to_json() == text
    loaded = StudyResult.load(out / "results.json")
    assert loaded.to_json() == text
    assert render_report(loaded) == (out / "report.md").read_text()
    # typed all the way down: the records a reader uses, not dictionaries
    assert loaded.ankle.thresholds["ctm"].one_step.walks_at == results["ankle"]["thresholds"]["ctm"]["one_step"][
        "walks_at"]
    assert loaded.outcome("smc", UNLIMITED).max_error == max(results["scenarios"]["smc/unlimited/2"]["max_abs_error"])
    assert loaded.hzd.runs[0].steps_completed == results["hzd"]["runs"][0]["steps_completed"]
    assert loaded.claims[0].key == "unlimited.walk" and loaded.claims[0].robustness.of == 2
    assert loaded.verdict_counts() == {v: sum(c["verdict"] == v for c in results["claims"]) for v in VERDICTS}
    broken = dict(results, format="kneewalker-sweep")
    with pytest.raises(DataFileError, match="not a results file"):
        StudyResult.from_dict(broken)
    del broken["format"]
    (out / "broken.json").write_text(json.dumps({**results, "ankle": {"peak": {}}}))
    with pytest.raises(DataFileError, match="broken.json.*missing or malformed"):
        StudyResult.load(out / "broken.json")


@pytest.mark.slow
def test_ensemble_reproduces_the_study_and_a_reading_makes_claims_fragile(small_study, results):
    """The ensemble's first configuration is the study's own, judged by a second pipeline
    (:func:`run_configuration`): the same verdicts. Read as N m, the paper's 95 never clips an ankle torque
    of about 30 N m, so "neither completes one step" is no longer tested and becomes fragile."""
    out, _ = small_study
    ensemble = EnsembleResult.from_dict(results["ensemble"])
    base, absolute = ensemble.configurations
    assert [c.verdict for c in base.claims] == [c["verdict"] for c in results["claims"]]
    assert base.figures.ctm_peak_ankle == pytest.approx(results["ankle"]["peak"]["ctm"], rel=1e-12)
    assert len(ensemble.verdict_matrix()) == len(CLAIM_KEYS) and all(len(r) == 2 for r in ensemble.verdict_matrix())
    assert absolute.verdict("no_step.no_step") == NOT_TESTED != base.verdict("no_step.no_step")
    words = {r.key: r for r in ensemble.robustness()}
    assert words["no_step.no_step"].word == FRAGILE
    for key in ("unlimited.walk", "unlimited.peak", "mass_low.walk", "mass_high.smc_walks", "passive_ankle.hzd"):
        assert words[key].word == ROBUST, key  # nothing about the ankle limits changed in these
    stored = {c["key"]: c["robustness"]["word"] for c in results["claims"]}
    assert stored == {k: r.word for k, r in words.items()}
    for name in ("fig_ensemble_verdicts.png", "fig_ensemble_spread.png"):
        assert (out / name).stat().st_size > 10_000
    report = (out / "report.md").read_text()
    assert "## Robustness over numerical choices" in report and "## What the peak torques measure" in report


@pytest.mark.slow
def test_every_number_in_the_report_is_in_results(small_study):
    out, _ = small_study
    report = (out / "report.md").read_text()
    values = np.array(_numbers(json.loads((out / "results.json").read_text())))
    tokens = re.findall(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?", report)
    assert len(tokens) > 100
    for token in tokens:
        x = float(token)
        decimals = len(token.split(".")[1].split("e")[0]) if "." in token else 0
        if "e" in token:
            ok = np.any(np.isclose(values, x, rtol=10 ** -(decimals) * 5, atol=0))
        else:
            tol = 0.5 * 10 ** -decimals + 1e-12
            # A number may be shown as a percentage or a ratio of two stored ones; check the direct forms.
            ok = np.any(np.abs(values - x) <= tol) or np.any(np.abs(100 * values - x) <= tol)
        if not ok:
            ratios = _derived(json.loads((out / "results.json").read_text()))
            ok = any(abs(r - x) <= 0.5 * 10 ** -decimals + 1e-12 for r in ratios)
        assert ok, f"report number {token} not found in results.json"


def _derived(results) -> list[float]:
    """Ratios and changes the claims table shows, recomputed from results.json (as the report does)."""
    sc = results["scenarios"]
    n = results["settings"]["steps"]
    out = []
    for cond in ("unlimited", "ankle_limited", "mass_090", "mass_110"):
        e = {c: max(sc[f"{c}/{cond}/{n}"]["max_abs_error"]) for c in ("ctm", "smc")}
        out.append(e["smc"] / e["ctm"])
        base = {c: max(sc[f"{c}/unlimited/{n}"]["max_abs_error"]) for c in ("ctm", "smc")}
        out += [100 * (e[c] / base[c] - 1) for c in ("ctm", "smc")]
    out.append(max(max(sc[f"{c}/unlimited/{n}"]["max_abs_torque"]) for c in ("ctm", "smc")))
    return out


def _judged(results: dict) -> list:
    """The claims judged again on a results.json's content (as a user who edited the file would)."""
    return evaluate_claims(StudyResult.from_dict(results).evidence(), ANKLE_LIMITED, ANKLE_NO_STEP)


def _verdicts(results: dict) -> dict[str, str]:
    return {f"{c.experiment}: {c.claim}": c.verdict for c in _judged(results)}


def _claim(verdicts: dict[str, str], words: str) -> str:
    (key,) = [k for k in verdicts if words in k]
    return verdicts[key]


def _set_error(outcome: dict, value: float) -> None:
    outcome["max_abs_error"] = [value] * 4


@pytest.mark.slow
def test_claim_verdicts_follow_the_results(results):
    n, long_n = results["settings"]["steps"], results["settings"]["long_steps"]
    sc = results["scenarios"]
    before = _verdicts(results)
    assert set(before.values()) <= {"agrees", "differs", "not tested"}
    assert [c["verdict"] for c in results["claims"]] == list(before.values())  # stored as judged

    # A count claim flips with the count.
    changed = copy.deepcopy(results)
    changed["scenarios"][f"smc/mass_110/{n}"]["steps_completed"] = 0 if _claim(before, "SMC completes all") \
        == "agrees" else n
    assert _claim(_verdicts(changed), "SMC completes all") != _claim(before, "SMC completes all")

    # A magnitude claim: 10x agrees, 10x in the wrong direction or 3x (beyond the factor 1.5) differs.
    smc_err = max(sc[f"smc/unlimited/{n}"]["max_abs_error"])
    for ratio, verdict in ((10.0, "agrees"), (12.0, "agrees"), (3.0, "differs"), (0.1, "differs")):
        changed = copy.deepcopy(results)
        _set_error(changed["scenarios"][f"ctm/unlimited/{n}"], smc_err / ratio)
        assert _claim(_verdicts(changed), "SMC error about 10x") == verdict, ratio
    # ... and it is not tested when a walk fell before the compared error existed.
    changed = copy.deepcopy(results)
    changed["scenarios"][f"ctm/unlimited/{n}"]["steps_completed"] = 0
    assert _claim(_verdicts(changed), "SMC error about 10x") == "not tested"

    # A percentage change: +37% agrees, +199% agrees in direction only (differs), -37% differs.
    base = max(sc[f"ctm/unlimited/{n}"]["max_abs_error"])
    for change, verdict in ((0.37, "agrees"), (0.5, "agrees"), (1.99, "differs"), (-0.37, "differs")):
        changed = copy.deepcopy(results)
        _set_error(changed["scenarios"][f"ctm/mass_090/{n}"], base * (1 + change))
        assert _claim(_verdicts(changed), "CTM max error +37%") == verdict, change

    # The limited-tracking claims are not tested unless the limit changed the tracking, then judged.
    changed = copy.deepcopy(results)
    for c in ("ctm", "smc"):
        for steps in (n, long_n):
            changed["scenarios"][f"{c}/ankle_limited/{steps}"]["saturated_samples"] = 0
    assert _claim(_verdicts(changed), "error grows step by step") == "not tested"
    assert _claim(_verdicts(changed), "SMC error about 50% above") == "not tested"
    changed = copy.deepcopy(results)
    for c, err in (("ctm", 0.02), ("smc", 0.03)):
        for steps in (n, long_n):
            limited = changed["scenarios"][f"{c}/ankle_limited/{steps}"]
            limited["saturated_samples"] = 50
            _set_error(limited, err)
        long_run = changed["scenarios"][f"{c}/ankle_limited/{long_n}"]
        long_run["steps_completed"] = 1
        long_run["per_step_max_error"] = [err / 2, err]
    assert _claim(_verdicts(changed), "SMC error about 50% above") == "agrees"
    assert _claim(_verdicts(changed), "error grows step by step") == "agrees"
    changed["scenarios"][f"ctm/ankle_limited/{long_n}"]["per_step_max_error"] = [0.02, 0.01]
    assert _claim(_verdicts(changed), "error grows step by step") == "differs"

    # The no-step claim: not tested when the limit never clipped, judged on the counts when it did.
    changed = copy.deepcopy(results)
    for c in ("ctm", "smc"):
        changed["scenarios"][f"{c}/ankle_no_step/{n}"]["saturated_samples"] = 0
    assert _claim(_verdicts(changed), "neither controller completes one step") == "not tested"
    for c in ("ctm", "smc"):
        changed["scenarios"][f"{c}/ankle_no_step/{n}"].update(saturated_samples=10, steps_completed=0)
    assert _claim(_verdicts(changed), "neither controller completes one step") == "agrees"
    changed["claims"] = [c.to_dict() for c in _judged(changed)]
    assert render_report(StudyResult.from_dict(changed)) != render_report(StudyResult.from_dict(results))

    # The passive-ankle row: HZD walks at 0 N m where CTM and SMC do not; it differs when either half fails,
    # and it is not tested without the HZD section.
    words = "walks with no ankle torque where CTM and SMC cannot"
    assert _claim(before, words) == "agrees"
    changed = copy.deepcopy(results)
    changed["scenarios"][f"hzd/ankle_zero/{long_n}"]["steps_completed"] = long_n - 1
    assert _claim(_verdicts(changed), words) == "differs"
    changed = copy.deepcopy(results)
    next(row for row in changed["ankle"]["sweep"] if row["fraction"] == 0.0)["ctm"]["steps_completed"] = n
    assert _claim(_verdicts(changed), words) == "differs"
    changed = copy.deepcopy(results)
    del changed["hzd"]
    assert _claim(_verdicts(changed), words) == "not tested"


@pytest.mark.slow
def test_sweep_on_dask_matches_local_processes_and_resumes(payload, tmp_path):
    from distributed import Client, LocalCluster

    grid = SweepGrid(["ctm", "smc"], [18.0, 30.0], [1.0, 1.1], 1)
    local = sweep(payload, grid, out_dir=tmp_path / "local", workers=Workers(2))
    assert local.computed == 8 and (tmp_path / "local" / "sweep.csv").exists()
    assert (tmp_path / "local" / "heatmap_ctm.png").exists()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster):
        remote = sweep(payload, grid, out_dir=tmp_path / "dask", workers=Workers(scheduler=cluster.scheduler_address))
    assert remote.table() == local.table()

    staged = tmp_path / "staged"
    first = sweep(payload, grid, out_dir=staged, workers=Workers(1), max_new_cells=3)
    assert first.computed == 3 and not (staged / "sweep.csv").exists()
    second = sweep(payload, grid, out_dir=staged, workers=Workers(2))
    assert second.computed == 5
    assert second.table() == local.table()
    lines = (staged / CELLS_FILE).read_text().splitlines()
    assert len(lines) == 8 and len({json.loads(x)["key"] for x in lines}) == 8


def test_parse_range():
    assert parse_range("10:30:10", "x") == [10.0, 20.0, 30.0]
    assert parse_range("0.9:1.1:0.1", "x") == [0.9, 1.0, 1.1]
    assert parse_range("5,7", "x") == [5.0, 7.0]
    with pytest.raises(ValueError):
        parse_range("1:2", "x")


@pytest.mark.slow
def test_threshold_is_consistent_with_direct_runs(context):
    t = torque_threshold(context, "ctm", steps=2, tolerance=1.0)
    assert 0 < t.fails_at < t.walks_at <= t.fails_at + 1.0
    above = run_scenario(context, "ctm", steps=2, ankle_limit=t.walks_at)
    below = run_scenario(context, "ctm", steps=2, ankle_limit=t.fails_at)
    assert above.steps_completed == 2
    assert below.steps_completed < 2
    worse = run_scenario(context, "ctm", steps=2, ankle_limit=t.fails_at - 2.0)
    assert worse.steps_completed < 2


def test_floquet_of_a_linear_map():
    rng = np.random.default_rng(1)
    V = rng.normal(size=(5, 5))
    expected = np.array([0.9, -0.5, 0.3, 0.1, 0.05])
    A = V @ np.diag(expected) @ np.linalg.inv(V)
    x_star = rng.normal(size=5)
    multipliers, J = floquet_multipliers(lambda x: x_star + A @ (x - x_star), x_star, 1e-4)
    assert np.allclose(J, A, atol=1e-8)
    assert np.allclose(np.sort(multipliers.real), np.sort(expected), atol=1e-8)
    assert abs(multipliers[0]) == pytest.approx(0.9)


@pytest.mark.slow
def test_walker_floquet_agrees_across_step_sizes(context):
    a = walker_floquet(context, "smc", settle_steps=6, epsilon=1e-6)
    b = walker_floquet(context, "smc", settle_steps=6, epsilon=1e-5)
    assert a.fixed_point_residual < 1e-8
    assert a.max_modulus < 1.0
    assert a.max_modulus == pytest.approx(b.max_modulus, rel=1e-3, abs=1e-6)


def test_cli_sweep_bad_range_exits_2(tmp_path):
    proc = subprocess.run([KNEEWALKER, "sweep", "--ankle-limits", "a:b", "-o",
                           str(tmp_path / "s")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].startswith("kneewalker: error: --ankle-limits")


def test_a_cut_last_cell_line_is_recomputed_and_a_bad_middle_line_is_an_error(payload, tmp_path):
    from kneewalker.walker import DataFileError

    grid = SweepGrid(["ctm"], [30.0], [1.0, 1.1], 1)
    first = sweep(payload, grid, out_dir=tmp_path / "s", workers=Workers(1))
    cells = tmp_path / "s" / CELLS_FILE
    lines = cells.read_text().splitlines()
    cells.write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])  # interrupted mid-write
    again = sweep(payload, grid, out_dir=tmp_path / "s", workers=Workers(1))
    assert again.computed == 1 and again.table() == first.table()
    assert sweep(payload, grid, out_dir=tmp_path / "s", workers=Workers(1)).computed == 0  # the file is whole again
    assert len(cells.read_text().splitlines()) == 2
    cells.write_text("garbage\n" + cells.read_text())
    with pytest.raises(DataFileError, match="line 1"):
        sweep(payload, grid, out_dir=tmp_path / "s", workers=Workers(1))
