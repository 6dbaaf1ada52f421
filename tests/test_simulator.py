"""The hybrid simulator walking the default gait: steps, impacts, failures, determinism, files."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
from conftest import KNEEWALKER

from kneewalker.control import ComputedTorque, SlidingMode, TorqueQP
from kneewalker.walker import (
    FAILURE_REASONS,
    OFFSET,
    Biped,
    DataFileError,
    InvalidArgumentError,
    SimResult,
    Simulator,
    WalkSettings,
    urdf_variant,
)


@pytest.fixture(scope="module")
def runs(biped, default_gait):
    dyn = biped.dynamics_model()
    out = {}
    for name, ctrl in (("ctm", ComputedTorque(dyn, default_gait)), ("smc", SlidingMode(dyn, default_gait))):
        out[name] = Simulator(biped, ctrl, step_time=default_gait.step_time).run(4)
    return out


@pytest.mark.parametrize("name", ["ctm", "smc"])
def test_walks_four_steps(runs, name):
    r = runs[name]
    assert r.failure is None and r.steps_completed == 4 and r.succeeded
    assert len(r.impacts) == 4
    m = r.metrics()
    assert max(m.max_abs_error) < 0.05
    assert m.wall_time > 0 and m.real_time_factor > 0 and len(m.chatter) == len(m.rms_error) == 4
    assert not m.stance_foot_pulled
    # Walking forward: every impact moves the step frame ahead by about a step length.
    assert np.all(np.diff(r.x_offset[[s.start for s in r.step_slices()]]) > 0.4)


@pytest.mark.parametrize("name", ["ctm", "smc"])
def test_errors_rise_after_each_impact_and_decay(runs, name):
    r = runs[name]
    err = np.linalg.norm(r.error, axis=1)
    slices = r.step_slices()[:4]
    for k, sl in enumerate(slices):
        seg = err[sl]
        n = len(seg)
        early = seg[: n // 5].max()
        late = seg[-n // 10:].max()
        assert late < early, (k, early, late)
        if k > 0:
            before = err[sl.start - 1]
            assert seg[: n // 10].max() > before  # the impact mismatch raises the error


def test_touchdown_located_to_1e9_s(runs):
    for r in runs.values():
        for e in r.impacts:
            assert e.touchdown_speed > 0.05
            assert abs(e.touchdown_height) / e.touchdown_speed < 1e-9


def test_same_run_twice_is_identical(biped, default_gait):
    dyn = biped.dynamics_model()
    a = Simulator(biped, SlidingMode(dyn, default_gait)).run(2)
    b = Simulator(biped, SlidingMode(dyn, default_gait)).run(2)
    for name in ("t", "q", "v", "T", "contact"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert [e.time for e in a.impacts] == [e.time for e in b.impacts]


def test_tiny_ankle_limit_fails_gracefully(biped, default_gait):
    ctrl = ComputedTorque(biped.dynamics_model(), default_gait)
    r = Simulator(biped, ctrl, torque_limits=(2.0, np.inf, np.inf, np.inf)).run(4)
    assert r.failure is not None and r.failure.reason in FAILURE_REASONS
    assert r.steps_completed == 0 and r.failure.step == 0
    assert np.all(np.abs(r.T[:, 0]) <= 2.0)
    assert r.metrics().failure == r.failure.reason


def test_knee_pushed_backwards_is_a_hyperextension_failure(biped, default_gait):
    ctrl = ComputedTorque(biped.dynamics_model(), default_gait)
    q0, v0 = default_gait.start_state()
    q_rel, v_rel = biped.to_relative(q0, v0)
    v_rel[1] = 6.0  # stance knee driven toward hyperextension (flexion = -q_rel[1])
    q_abs, v_abs = biped.to_absolute(q_rel, v_rel)
    r = Simulator(biped, ctrl).run(4, q0=q_abs, v0=v_abs)
    assert r.failure is not None and r.failure.reason == "knee hyperextension"
    assert "stance knee" in r.failure.detail
    assert r.failure.time < 0.05


def test_qp_with_ankle_limit_stays_within_it(biped, default_gait):
    lim = (20.0, np.inf, np.inf, np.inf)
    ctrl = TorqueQP(biped.dynamics_model(), default_gait, torque_limits=lim)
    r = Simulator(biped, ctrl, WalkSettings(backend="python"), torque_limits=lim).run(2)  # proxsuite in the loop
    assert np.abs(r.T[:, 0]).max() <= 20.0
    assert ctrl.qp_solves > 0


def test_plant_variant_changes_the_walk_not_the_controller(biped, default_gait, tmp_path):
    heavy = Biped.from_urdf(urdf_variant(biped.urdf_path, mass_scale=1.1, output=tmp_path / "heavy.urdf"))
    q = OFFSET + 0.1
    v = np.ones(4)
    assert np.allclose(heavy.dynamics(q, v)[0], 1.1 * biped.dynamics(q, v)[0])
    dyn = biped.dynamics_model()
    nominal = Simulator(biped, ComputedTorque(dyn, default_gait)).run(1)
    mismatched = Simulator(biped, ComputedTorque(dyn, default_gait), plant=heavy).run(1)
    assert mismatched.metrics().max_abs_error != nominal.metrics().max_abs_error
    assert mismatched.info.plant_urdf.endswith("heavy.urdf")


def test_result_round_trip_and_corrupt_file(runs, tmp_path):
    r = runs["smc"]
    path = r.save(tmp_path / "r.json")
    back = SimResult.load(path)
    for name in ("t", "q", "v", "T", "q_desired", "contact", "x_offset"):
        assert np.array_equal(getattr(back, name), getattr(r, name))
    assert back.impacts == r.impacts and back.steps_completed == r.steps_completed
    assert back.metrics().max_abs_error == r.metrics().max_abs_error
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "kneewalker-simulation", "version": 1, "arrays": {"t": [0, 1]}}')
    with pytest.raises(DataFileError, match="malformed"):
        SimResult.load(bad)


def test_cli_simulate_prints_metrics_and_saves(tmp_path, default_gait):
    gait = default_gait.save(tmp_path / "g.json")
    out = tmp_path / "r.json"
    proc = subprocess.run([KNEEWALKER, "simulate", "--gait", str(gait), "--controller",
                           "smc", "--steps", "2", "-o", str(out)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "steps completed: 2" in proc.stdout and "real-time factor" in proc.stdout
    assert SimResult.load(out).steps_completed == 2
    bad = subprocess.run([KNEEWALKER, "simulate", "--gait", str(tmp_path / "nope.json"),
                          "--controller", "ctm"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def _make_variant(args):
    path, out = args
    return str(urdf_variant(path, mass_scale=0.95, output=out))


def test_parallel_workers_may_write_the_same_variant(biped, tmp_path):
    from concurrent.futures import ProcessPoolExecutor

    out = tmp_path / "same.urdf"
    with ProcessPoolExecutor(2) as pool:
        paths = list(pool.map(_make_variant, [(str(biped.urdf_path), str(out))] * 8))
    assert set(paths) == {str(out)}
    assert Biped.from_urdf(out).total_mass == pytest.approx(0.95 * biped.total_mass)
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


@pytest.mark.parametrize("name", ["ctm", "smc"])
def test_peak_torques_split_at_the_impacts(runs, name):
    """The split into the 20 ms after each touchdown and the rest, recomputed from the impact times alone."""
    r = runs[name]
    peaks = r.peak_torques()
    starts = np.array([0.0] + [e.time for e in r.impacts[:-1]])
    since = r.t[:, None] - starts[None, :]
    after = np.any((since >= -1e-12) & (since < peaks.window), axis=1)
    assert np.allclose(peaks.after_impact, np.abs(r.T[after]).max(axis=0), rtol=0, atol=1e-12)
    assert np.allclose(peaks.mid_step, np.abs(r.T[~after]).max(axis=0), rtol=0, atol=1e-12)
    assert np.allclose(np.maximum(peaks.after_impact, peaks.mid_step), r.metrics().max_abs_torque)
    # 4 steps of 20 ms at 1 kHz: about 80 samples belong to the impacts.
    assert 4 * 19 <= after.sum() <= 4 * 21 + 1


def test_peak_torques_place_a_constructed_kick(runs):
    r = runs["ctm"]
    kicked = SimResult(**{**r.__dict__, "T": r.T.copy()})
    k = int(np.flatnonzero(r.step == 2)[3])  # 3 ms into the third step
    kicked.T[k, 0] = 1e3
    assert kicked.peak_torques().after_impact[0] == 1e3
    assert kicked.peak_torques().mid_step[0] == r.peak_torques().mid_step[0]
    assert kicked.peak_torques(window=0.002).mid_step[0] == 1e3


@pytest.mark.parametrize("kwargs, message", [
    ({"backend": "gpu"}, "backend must be one of"),
    ({"clock": "wall"}, "clock must be one of"),
    ({"control_rate": 0.0}, "control_rate"),
    ({"control_rate": float("nan")}, "control_rate"),
    ({"substeps": 0}, "substeps"),
    ({"substeps": 1.5}, "substeps"),
])
def test_the_walk_settings_check_every_field(kwargs, message):
    with pytest.raises(InvalidArgumentError, match=message):
        WalkSettings(**kwargs)


def test_a_simulator_holds_its_walk_settings_and_refuses_anything_else(biped, default_gait):
    controller = ComputedTorque(biped.dynamics_model(), default_gait)
    settings = WalkSettings("python", "fixed", 2000.0, friction=0.8, kinetic_friction=0.5, substeps=2)
    sim = Simulator(biped, controller, settings)
    assert sim.settings is settings
    assert (sim.backend, sim.clock, sim.control_rate, sim.substeps) == ("python", "fixed", 2000.0, 2)
    assert (sim.friction.static, sim.friction.kinetic) == (0.8, 0.5)
    assert Simulator(biped, controller).settings == WalkSettings()  # the paper's walk by default
    with pytest.raises(InvalidArgumentError, match="settings must be a WalkSettings, got dict"):
        Simulator(biped, controller, {"backend": "python"})


def test_summaries_match_their_definitions(runs, rng):
    """The fast summaries give their definitions' numbers exactly: a column's peak magnitude (a NaN included) and a
    walk's step ranges, in step order or, for a record whose steps are out of order, by value."""
    from dataclasses import replace

    from kneewalker.walker.result import column_peaks

    x = rng.normal(size=(1000, 4))
    x[17, 2] = np.nan
    peaks, reference = column_peaks(x), np.abs(x).max(axis=0)
    assert peaks[:2] + peaks[3:] == tuple(reference[[0, 1, 3]].tolist()) and np.isnan(peaks[2])

    def by_value(step):
        return [slice(int(np.flatnonzero(step == k)[0]), int(np.flatnonzero(step == k)[-1]) + 1)
                for k in np.unique(step)]

    r = runs["smc"]
    assert r.step_slices() == by_value(r.step) and len(r.step_slices()) == 5
    shuffled = replace(r, step=r.step[::-1].copy())
    assert shuffled.step_slices() == by_value(shuffled.step)
    assert replace(r, step=r.step[:0]).step_slices() == []
