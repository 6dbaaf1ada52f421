"""The ensemble of admissible choices: its design, and how verdicts over it become robust or fragile."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from kneewalker.study.claims import AGREES, CLAIM_KEYS, DIFFERS, NOT_TESTED, Claim
from kneewalker.study.ensemble import (
    ALTERNATIVES,
    FRAGILE,
    PAPER_FAITHFUL,
    ROBUST,
    ConfigurationResult,
    EnsembleResult,
    HeadlineFigures,
    StudyChoices,
    ensemble_design,
)
from kneewalker.walker.errors import InvalidArgumentError


def test_design_is_one_at_a_time_plus_the_fit_by_mesh_product():
    design = ensemble_design()
    assert design[0] == PAPER_FAITHFUL and len(design) == len(set(design))
    singles = [c for c in design if len(c.changes()) == 1]
    assert len(singles) == sum(len(v) for v in ALTERNATIVES.values())
    fits, meshes = {c.fit for c in design}, {c.segments for c in design}
    assert {(f, m) for f in fits for m in meshes} <= {(c.fit, c.segments) for c in design}
    assert all(len(c.changes()) <= 2 for c in design)
    assert {c.segments for c in design} >= {16, 24, 40} and len({c.tolerance for c in design}) >= 2
    assert {c.control_rate for c in design} == {1000.0, 2000.0} and {c.clock for c in design} == {"event", "fixed"}
    assert {c.ankle_reading for c in design} == {"relative", "absolute"}
    assert min(c.smc_epsilon for c in design) < PAPER_FAITHFUL.smc_epsilon


def test_design_rejects_unknown_and_bad_choices():
    with pytest.raises(InvalidArgumentError, match="unknown study choice 'mesh'"):
        ensemble_design(alternatives={"mesh": (16,)})
    with pytest.raises(InvalidArgumentError, match="smc_epsilon"):
        ensemble_design(alternatives={"smc_epsilon": (-1.0,)})
    with pytest.raises(InvalidArgumentError, match="ankle_reading"):
        StudyChoices(ankle_reading="N m").validated()  # type: ignore[arg-type]


def _configuration(choices: StudyChoices, verdicts: dict[str, str], peak: float) -> ConfigurationResult:
    claims = tuple(Claim("e", f"claim {k}", "ours", verdicts.get(k, AGREES), "rule", key=k) for k in CLAIM_KEYS)
    figures = HeadlineFigures(**{name: math.nan for name in HeadlineFigures.names()})
    return ConfigurationResult(choices, replace(figures, ctm_peak_ankle=peak), claims, 0.1)


def test_robust_fragile_and_what_makes_a_claim_agree():
    key, other = "no_step.no_step", "mass_high.ctm_fails"
    base = _configuration(PAPER_FAITHFUL, {key: DIFFERS, other: DIFFERS}, 30.0)
    reading = _configuration(replace(PAPER_FAITHFUL, ankle_reading="absolute"), {key: AGREES, other: DIFFERS}, 31.0)
    both = replace(PAPER_FAITHFUL, fit="endpoints", segments=16)
    combined = _configuration(both, {key: DIFFERS, other: AGREES}, 20.0)

    alone = {r.key: r for r in EnsembleResult((base,), 1.0, 4, 20).robustness()}
    assert all(r.word == ROBUST for r in alone.values())
    assert alone[key].remedy == "no single choice in the ensemble makes it agree"

    grown = {r.key: r for r in EnsembleResult((base, reading, combined), 1.0, 4, 20).robustness()}
    assert grown[key].word == FRAGILE and grown[key].agrees == 1
    assert grown[key].remedy == "agrees if 99 and 95 read as N m"
    assert grown[other].word == FRAGILE and grown[other].agrees_with == ()
    assert "agrees only with endpoints fit, first mesh 16 segments" in grown[other].remedy
    assert grown["unlimited.walk"].word == ROBUST and grown["unlimited.walk"].remedy == ""

    spread = {s.name: s for s in EnsembleResult((base, reading, combined), 1.0, 4, 20).spreads()}
    peak = spread["ctm_peak_ankle"]
    assert (peak.median, peak.low, peak.high) == (30.0, 20.0, 31.0)
    assert peak.at_low == "endpoints fit, first mesh 16 segments" and peak.at_high == "99 and 95 read as N m"
    assert math.isnan(spread["smc_peak_ankle"].median)


def test_ensemble_round_trips_through_its_dictionary():
    result = EnsembleResult((_configuration(PAPER_FAITHFUL, {"unlimited.peak": NOT_TESTED}, 30.0),), 1.5, 4, 20)
    again = EnsembleResult.from_dict(result.to_dict())
    assert again.verdict_matrix() == result.verdict_matrix()
    assert again.configurations[0].choices == PAPER_FAITHFUL


@pytest.mark.slow
def test_a_configuration_on_dask_matches_the_same_in_this_process(biped):
    """The ensemble's configurations distribute to a Dask cluster with the same figures and verdicts."""
    from distributed import Client, LocalCluster

    from kneewalker.study.ensemble import run_ensemble
    from kneewalker.study.parallel import Workers

    design = [replace(PAPER_FAITHFUL, segments=20)]
    kwargs = {"steps": 1, "long_steps": 2, "threshold_tolerance": 4.0}
    local = run_ensemble(str(biped.urdf_path), design, workers=Workers(1), **kwargs)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster):
        remote = run_ensemble(str(biped.urdf_path), design, workers=Workers(scheduler=cluster.scheduler_address),
                              **kwargs)
    assert remote.verdict_matrix() == local.verdict_matrix()
    assert remote.configurations[0].figures == local.configurations[0].figures
