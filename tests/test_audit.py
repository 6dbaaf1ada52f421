"""Every number a walk records is right and can be checked: the recording faults fixed, the audit of a result.

The walks here are audited (:meth:`SimResult.audit`): their control periods replayed by the other simulator path,
their energy balanced per step, contact, impacts and slides recomputed. The audit must also fail: tampered results
and gaits are refused check by check.
"""

from __future__ import annotations

import json
import subprocess
from dataclasses import replace

import numpy as np
import pytest
from conftest import KNEEWALKER

from kneewalker.planning import Gait, audit_gait
from kneewalker.study import StudyContext, run_scenario
from kneewalker.walker import SimResult, WalkSettings
from kneewalker.walker.impact import relabel_torques


@pytest.fixture(scope="module")
def contexts(biped, default_gait, hzd_gait):
    """Study contexts by (gait kind, backend, clock, floor)."""
    made = {}

    def context(gait: str = "paper", backend: str = "auto", clock: str = "event", friction: float | None = None):
        key = (gait, backend, clock, friction)
        if key not in made:
            made[key] = StudyContext(biped, default_gait if gait == "paper" else hzd_gait,
                                     WalkSettings(backend, clock, friction=friction))
        return made[key]

    return context


def walk(contexts, controller, steps=4, **kwargs) -> SimResult:
    gait = "hzd" if controller.startswith("hzd") else "paper"
    return run_scenario(contexts(gait, **kwargs), controller, steps=steps)


# ---------------------------------------------------------------------------------------------------- fault 1
@pytest.mark.parametrize("backend", ["compiled", pytest.param("python", marks=pytest.mark.slow)])
@pytest.mark.parametrize("controller,friction", [("ctm", None), ("smc", 0.25)])
def test_the_last_sample_is_the_next_steps_first(contexts, backend, controller, friction):
    """A completed walk ends on the state after its last impact, recorded as the step that would follow starts:
    the controller's first command of that step and the contact force under it (a 5-step walk's step 4)."""
    four = walk(contexts, controller, 4, backend=backend, friction=friction)
    five = walk(contexts, controller, 5, backend=backend, friction=friction)
    assert four.succeeded and five.succeeded
    first = int(np.flatnonzero(five.step == 4)[0])
    assert four.t[-1] == five.t[first]
    assert np.allclose(four.q[-1], five.q[first], atol=1e-12) and np.allclose(four.v[-1], five.v[first], atol=1e-12)
    assert np.allclose(four.T[-1], five.T[first], rtol=1e-9, atol=1e-9)
    assert np.allclose(four.contact[-1], five.contact[first], rtol=1e-9, atol=1e-6)
    # The walk's recorded figures are those of its other samples where they peak elsewhere: the case.
    m = four.metrics()
    assert m.min_normal_force > 0.0 and not m.stance_foot_pulled
    assert four.audit().passed


def test_fixed_clock_last_sample_holds_the_relabeled_torques(contexts):
    """On the fixed clock the motors hold their last command, relabeled with the legs, from the last impact on."""
    result = walk(contexts, "ctm", 2, clock="fixed")
    before = int(np.flatnonzero(result.step == 1)[-1])
    assert np.array_equal(result.T[-1], relabel_torques(result.T[before]))
    assert result.T[-1][0] == 0.0  # the new stance ankle (the old swing foot's) had no command
    assert result.audit().passed


def test_the_last_sample_needs_the_friction_every_step_start_needs(contexts):
    """The walk's last sample starts a step as every other step does: the friction ratio it needs is within 1% of
    what the earlier steps' first samples need (a mislabeled one needed 0.48 against 0.35 before)."""
    result = walk(contexts, "ctm", 4)
    ratio = np.abs(result.contact[:, 0]) / result.contact[:, 1]
    starts = [int(np.flatnonzero(result.step == k)[0]) for k in (1, 2, 3)]
    assert ratio[-1] == pytest.approx(ratio[starts].mean(), rel=1e-2)
    assert result.metrics().max_friction_ratio == pytest.approx(max(ratio[:-1].max(), ratio[-1]))


# ---------------------------------------------------------------------------------------------------- fault 2
@pytest.mark.parametrize("backend", ["compiled", pytest.param("python", marks=pytest.mark.slow)])
def test_no_slide_of_zero_duration(contexts, backend):
    """A walk that ends on a sliding strike records no slide for it; its slides are the longer walk's so far."""
    four = walk(contexts, "smc", 4, backend=backend, friction=0.1)
    five = walk(contexts, "smc", 5, backend=backend, friction=0.1)
    assert four.impacts[-1].sliding  # the walk ends on a sliding strike
    assert all(s.end > s.start for s in four.slides + five.slides)
    end = four.impacts[-1].time
    earlier = [s for s in five.slides if s.end <= end]
    assert len(four.slides) == len(earlier)
    for a, b in zip(four.slides, earlier, strict=True):
        assert a.start == pytest.approx(b.start, abs=1e-12) and a.distance == pytest.approx(b.distance, abs=1e-12)
        assert a.energy_lost == pytest.approx(b.energy_lost, abs=1e-12)
    m = four.metrics()
    assert m.sliding_energy == pytest.approx(sum(s.energy_lost for s in earlier), rel=1e-12)


# ---------------------------------------------------------------------------------------------------- fault 3
@pytest.mark.parametrize("friction", [0.25, *(pytest.param(mu, marks=pytest.mark.slow) for mu in (0.3, 0.35))])
def test_rolling_periods_stay_in_the_cone_on_both_paths(contexts, friction):
    """In a rolling period the reaction stays in the cone at both ends (|F_t| <= mu F_n (1 + 1e-9)); the paths
    switch alike (same slides, to 1e-9 s)."""
    results = [walk(contexts, "smc", 4, backend=b, friction=friction) for b in ("compiled", "python")]
    for result in results:
        cone = result.audit().check("contact")
        assert cone.passed, cone
        rolling = result.sliding[:-1] == 0  # the last sample, the walk's last instant, starts no period
        F = result.contact[:-1][rolling]
        assert np.all(np.abs(F[:, 0]) <= friction * F[:, 1] * (1 + 1e-9))
    compiled, python = results
    assert len(compiled.slides) == len(python.slides)
    for a, b in zip(compiled.slides, python.slides, strict=True):
        assert abs(a.start - b.start) < 1e-9 and abs(a.end - b.end) < 1e-9


def test_a_slide_leaving_the_cone_goes_the_way_physics_says(contexts, biped):
    """SMC on mu 0.25 reaches the cone's edge near t = 1.634 s, where the slip acceleration starts at 0: the foot
    slides back (the way the tangential force left the cone), and that slide is consistent (slip rate < 0)."""
    result = walk(contexts, "smc", 4, friction=0.25)
    near = [s for s in result.slides if 1.63 < s.start < 1.64]
    assert len(near) == 1
    slide = near[0]
    i = int(np.searchsorted(result.t, slide.start))
    assert result.sliding[i] == -1 and result.t[i] == slide.start
    assert result.contact[i, 0] > 0.0  # the ground pushed the foot forward: it slides back
    later = result.slip_rate[(result.t > slide.start + 2e-4) & (result.t < slide.end)]
    assert later.size and np.all(later < 0.0)
    # Rolled in no period past the edge: the one that reached it ends exactly there.
    assert result.sliding[i - 1] == 0 and not np.any(np.diff(result.t) == 0.0)


# ---------------------------------------------------------------------------------------------------- the audit
@pytest.mark.parametrize("controller", ["ctm", "smc", "qp", "hzd", "hzd-smc"])
@pytest.mark.parametrize("friction", [None, 0.4, 0.25])
def test_every_controller_and_floor_passes_the_audit(contexts, controller, friction):
    result = walk(contexts, controller, 4, friction=friction)
    report = result.audit()
    assert report.passed, report.table()
    assert report.check("replay").count == len(result.t) - 1 - len(result.impacts)
    assert report.check("replay").worst < 1e-10


@pytest.mark.parametrize("clock", ["event", pytest.param("fixed", marks=pytest.mark.slow)])
def test_the_python_path_is_audited_by_the_symbolic_one(contexts, clock):
    result = walk(contexts, "smc", 2, backend="python", clock=clock, friction=0.3)
    report = result.audit()
    assert "CasADi" in report.subject and report.passed, report.table()
    assert result.audit(replay="python").passed


def tampered(result: SimResult, **changes) -> SimResult:
    return replace(result, **changes)


def test_the_audit_fails_on_tampered_records(contexts):
    result = walk(contexts, "smc", 2, friction=0.25)
    assert result.audit().passed
    T = result.T.copy()
    T[500, 2] += 0.5  # half a newton metre at the hip in one period
    assert set(c.name for c in tampered(result, T=T).audit().failed) >= {"replay"}
    slides = list(result.slides)
    slides[1] = replace(slides[1], energy_lost=slides[1].energy_lost + 0.01)
    assert {c.name for c in tampered(result, slides=slides).audit().failed} >= {"slides", "energy"}
    impacts = list(result.impacts)
    impacts[0] = replace(impacts[0], energy_lost=impacts[0].energy_lost * 1.01)
    assert "impact map" in {c.name for c in tampered(result, impacts=impacts).audit().failed}
    contact = result.contact.copy()
    contact[-1] = contact[-2]
    assert "contact" in {c.name for c in tampered(result, contact=contact).audit().failed}
    metrics = result.metrics().to_dict() | {"max_friction_ratio": 0.48}
    assert "metrics" in {c.name for c in tampered(result, recorded_metrics=metrics).audit().failed}


def test_the_energy_check_needs_the_work_of_every_joint(contexts):
    """With one joint's work left out (its torque zeroed in the records, the states kept), the balance fails."""
    result = walk(contexts, "ctm", 2)
    T = result.T.copy()
    T[:, 3] = 0.0
    failed = {c.name for c in tampered(result, T=T).audit().failed}
    assert "energy" in failed and "replay" in failed


# ---------------------------------------------------------------------------------------------------- the CLI
def test_cli_audit_of_a_result_and_a_gait(tmp_path, contexts, default_gait):
    good = walk(contexts, "smc", 2, friction=0.3).save(tmp_path / "walk.json")
    proc = subprocess.run([KNEEWALKER, "audit", str(good)], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "all checks passed" in proc.stdout and "replay" in proc.stdout and "energy" in proc.stdout
    data = json.loads(good.read_text())
    data["metrics"]["min_normal_force"] = -468.4
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    proc = subprocess.run([KNEEWALKER, "audit", str(bad)], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 1 and "FAILED" in proc.stdout and "metrics" in proc.stdout
    gait = default_gait.save(tmp_path / "gait.json")
    proc = subprocess.run([KNEEWALKER, "audit", str(gait)], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0 and "periodicity" in proc.stdout, proc.stdout + proc.stderr
    (tmp_path / "other.json").write_text('{"format": "something"}')
    proc = subprocess.run([KNEEWALKER, "audit", "other.json"], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and "other.json" in proc.stderr


def test_gait_audit_fails_on_a_tampered_gait(biped, default_gait):
    assert audit_gait(default_gait, biped).passed
    T = default_gait.grid_T.copy()
    T[len(T) // 2] += 5.0
    failed = {c.name for c in audit_gait(replace(default_gait, grid_T=T), biped).failed}
    assert {"replay", "recorded checks"} <= failed
    checks = replace(default_gait.checks, max_friction_ratio=0.1)
    assert "recorded checks" in {c.name for c in audit_gait(replace(default_gait, checks=checks), biped).failed}


# ---------------------------------------------------------------------------------------------------- bad input
def test_a_gait_whose_checks_fail_is_written_with_its_warning_and_exit_1(tmp_path):
    """The human cost at 10x its default weight plans a gait whose fit misses the impact map: written, warned,
    exit 1 (documented in --help); the weight's bound is in --help and a weight above it is exit 2."""
    proc = subprocess.run([KNEEWALKER, "gait", "--cost", "human", "--human-weight", "0.3", "-o", "g.json"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "warning: the fit's impact mismatch" in proc.stdout and (tmp_path / "g.json").is_file()
    assert len(proc.stderr.strip().splitlines()[-1:]) == 1 and "checks failed" in proc.stderr
    assert audit_gait(Gait.load(tmp_path / "g.json")).check("fit").passed is False
    helped = subprocess.run([KNEEWALKER, "gait", "--help"], capture_output=True, text=True).stdout
    assert "0 to 10" in " ".join(helped.split()) and "1 when it is written with warnings" in " ".join(helped.split())


def test_torques_far_above_the_body_are_a_warning(default_gait, biped):
    from kneewalker.planning.optimize import gait_warnings

    assert gait_warnings(default_gait, total_mass=biped.total_mass) == []
    warned = gait_warnings(default_gait, total_mass=biped.total_mass / 20.0)
    assert len(warned) == 1 and "stance knee torque peaks" in warned[0]
