"""The periodic gait: convergence, checks with the numeric walker, warm start, errors, files."""

from __future__ import annotations

import json
import math
import re
import subprocess

import numpy as np
import pytest
from conftest import KNEEWALKER

from kneewalker.planning import Gait, GaitOptimizationError, GaitOptions, optimize_gait
from kneewalker.planning.gait import replay_errors
from kneewalker.walker import DataFileError, InvalidArgumentError, WalkerError

FIT_BOUND = 0.01  # rad: the default gait's fit error is about 0.004 rad


def test_default_gait_converges_and_checks_hold(biped, default_gait):
    g = default_gait
    assert g.solver.status == "Solve_Succeeded"
    c = g.checks
    assert c.periodicity_error < 1e-6
    assert c.max_defect < 1e-6
    assert c.min_knee_flexion >= 0.0
    assert c.min_clearance > 0.0
    assert c.fit_error < FIT_BOUND
    assert c.min_normal_force > 0.0
    # Independent re-checks of what the gait claims.
    after = biped.impact(g.grid_q[-1], g.grid_v[-1])
    assert np.abs(after.q - g.grid_q[0]).max() < 1e-6
    assert biped.foot_distance(g.grid_q[-1]) == pytest.approx(g.step_length, abs=1e-6)
    assert biped.swing_foot_height(g.grid_q[-1]) == pytest.approx(0.0, abs=1e-8)
    assert after.liftoff_velocity[1] >= -1e-9
    q, v, a = g.sample(np.linspace(0, g.step_time, 101))
    h = 1e-6
    assert np.allclose((g.q(0.4 + h) - g.q(0.4 - h)) / (2 * h), g.v(0.4), atol=1e-6)
    assert np.allclose((g.v(0.4 + h) - g.v(0.4 - h)) / (2 * h), g.a(0.4), atol=1e-4)
    assert q.shape == v.shape == a.shape == (101, 4)


def _replay_by_hand(biped, g, n=50):
    """Every segment replayed open loop (fine RK4 on the public forward dynamics, the collocation's quadratic
    torque) from its knot: how far it lands from the next knot (rad)."""
    errors = []
    for k in range(g.segments):
        i0 = 2 * k
        h = g.grid_t[i0 + 2] - g.grid_t[i0]
        dt = h / n
        T0, Tm, T1 = g.grid_T[i0], g.grid_T[i0 + 1], g.grid_T[i0 + 2]

        def f(q, v, s, T0=T0, Tm=Tm, T1=T1):
            T = T0 * (1 - s) * (1 - 2 * s) + Tm * 4 * s * (1 - s) + T1 * s * (2 * s - 1)
            return biped.forward_dynamics(q, v, T, "relative")

        q, v = biped.to_relative(g.grid_q[i0], g.grid_v[i0])
        for j in range(n):
            s0, s1, s2 = j / n, (j + 0.5) / n, (j + 1) / n
            a1 = f(q, v, s0)
            a2 = f(q + 0.5 * dt * v, v + 0.5 * dt * a1, s1)
            a3 = f(q + 0.5 * dt * (v + 0.5 * dt * a1), v + 0.5 * dt * a2, s1)
            a4 = f(q + dt * (v + 0.5 * dt * a2), v + dt * a3, s2)
            q, v = q + dt * v + dt * dt / 6 * (a1 + a2 + a3), v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        q_knot, _ = biped.to_relative(g.grid_q[i0 + 2], g.grid_v[i0 + 2])
        errors.append(np.abs(q - q_knot).max())
    return np.array(errors)


def test_the_refined_gait_replays_within_tolerance_and_the_checks_say_so(biped, default_gait):
    """Two replays (the checks' and one written here) agree, and every segment lands within 1e-5 rad."""
    g = default_gait
    by_hand = _replay_by_hand(biped, g)
    library = replay_errors(biped, g.grid_t, g.grid_q, g.grid_v, g.grid_T, g.method)
    assert np.allclose(by_hand, library, rtol=1e-3, atol=1e-9)
    assert by_hand.max() <= 1e-5
    assert g.checks.replay_error == pytest.approx(library.max())
    assert g.checks.replay_worst_segment == int(np.argmax(library))
    assert g.solver.refinements >= 1 and g.segments > 24
    mesh = np.asarray(g.solver.mesh)
    assert mesh.sum() == pytest.approx(1.0) and mesh[0] < mesh[len(mesh) // 2] > mesh[-1]  # graded to the ends


def test_a_coarse_mesh_fails_the_tolerance_and_refining_it_meets_it(biped, planner):
    coarse = optimize_gait(biped, segments=12, refine=False, planner=planner)
    errors = _replay_by_hand(biped, coarse)
    assert errors.max() > 1e-4  # the ends of a uniform coarse mesh are far off
    refined = optimize_gait(biped, segments=12, planner=planner)
    assert _replay_by_hand(biped, refined).max() <= 1e-5 < errors.max()
    assert refined.segments > 12


def test_trapezoid_converges(biped, planner):
    g = optimize_gait(biped, method="trapezoid", planner=planner)
    assert g.checks.periodicity_error < 1e-6 and g.checks.min_clearance > 0


def test_lagrangian_cost_converges(biped, planner):
    g = optimize_gait(biped, cost="lagrangian", planner=planner)
    assert g.checks.periodicity_error < 1e-6
    assert g.cost == "lagrangian"


def test_warm_start_takes_fewer_iterations(biped, planner, default_gait):
    g = optimize_gait(biped, step_length=default_gait.step_length * 1.05, initial_guess=default_gait,
                      planner=planner)
    assert g.solver.iterations_total < default_gait.solver.iterations_total
    assert biped.foot_distance(g.grid_q[-1]) == pytest.approx(default_gait.step_length * 1.05, abs=1e-6)


def test_a_step_beyond_the_reach_fails_before_any_solve_and_writes_nothing(tmp_path):
    out = tmp_path / "gait.json"
    proc = subprocess.run([KNEEWALKER, "gait", "--step-length", "3", "-o", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    assert "beyond the reach" in proc.stderr and "0.801" in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 2  # the progress line and the error line
    assert not out.exists() and not list(tmp_path.iterdir())


def test_infeasible_error_carries_status(biped, planner):
    # Within the reach, but 1 N m cannot hold the walker up: IPOPT gives up.
    with pytest.raises(GaitOptimizationError) as info:
        optimize_gait(biped, torque_limits=(1.0, 1.0, 1.0, 1.0), planner=planner, max_iter=150)
    assert info.value.status and info.value.iterations > 0
    assert isinstance(info.value, WalkerError) and isinstance(info.value, RuntimeError)


@pytest.mark.parametrize("kwargs", [{"step_time": 0.0}, {"step_time": -1}, {"cost": "fun"}, {"method": "rk4"},
                                    {"step_length": math.nan}, {"segments": 2}, {"mesh": [0.25, 0.25, 0.25, 0.3]},
                                    {"mesh": ["a", "b", "c", "d"]}, {"mesh": [0.5, -0.25, 0.5, 0.25]}])
def test_invalid_arguments_raise_before_solving(biped, kwargs):
    with pytest.raises(InvalidArgumentError):
        optimize_gait(biped, **kwargs)
    with pytest.raises(ValueError):
        GaitOptions(**kwargs).validated()


def test_save_load_round_trip_is_exact(default_gait, tmp_path):
    path = default_gait.save(tmp_path / "g.json")
    back = Gait.load(path)
    for name in ("grid_t", "grid_q", "grid_v", "grid_T", "coefficients"):
        assert np.array_equal(getattr(back, name), getattr(default_gait, name))
    assert back.checks == default_gait.checks
    assert back.step_time == default_gait.step_time and back.step_length == default_gait.step_length
    for t in (0.0, 0.3, 0.88):
        assert np.array_equal(back.desired(t), default_gait.desired(t))


def test_corrupt_and_foreign_files(tmp_path, default_gait):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(DataFileError, match="bad.json"):
        Gait.load(bad)
    foreign = tmp_path / "foreign.json"
    foreign.write_text(json.dumps({"format": "something-else"}))
    with pytest.raises(DataFileError, match="not a kneewalker gait"):
        Gait.load(foreign)
    data = default_gait.to_dict()
    data["version"] = 99
    future = tmp_path / "future.json"
    future.write_text(json.dumps(data))
    with pytest.raises(DataFileError, match="version 99"):
        Gait.load(future)
    data = default_gait.to_dict()
    data["grid"]["q"] = data["grid"]["q"][:-1]
    short = tmp_path / "short.json"
    short.write_text(json.dumps(data))
    with pytest.raises(DataFileError, match="malformed"):
        Gait.load(short)
    with pytest.raises(DataFileError, match="not found"):
        Gait.load(tmp_path / "missing.json")


def test_endpoint_fit_passes_through_the_periodic_states(biped, planner, default_gait, tmp_path):
    from kneewalker.study import make_controller
    from kneewalker.walker import Simulator

    g = optimize_gait(biped, fit="endpoints", planner=planner)
    assert g.fit == "endpoints" and default_gait.fit == "least-squares"
    assert np.allclose(g.q(0.0), g.grid_q[0], atol=1e-10) and np.allclose(g.v(g.step_time), g.grid_v[-1], atol=1e-8)
    assert g.checks.fit_impact_mismatch < 1e-8 < default_gait.checks.fit_impact_mismatch
    assert g.checks.fit_error < FIT_BOUND and g.checks.min_knee_flexion >= 0.0
    tracked = {fit: Simulator(biped, make_controller("ctm", biped, gait)).run(2).metrics().max_abs_error
               for fit, gait in (("endpoints", g), ("least-squares", default_gait))}
    assert max(tracked["endpoints"]) < max(tracked["least-squares"])
    assert Gait.load(g.save(tmp_path / "g.json")).fit == "endpoints"


def test_built_nlp_describes_every_constraint_block(planner):
    nlp = planner.build(GaitOptions(segments=6))
    rows = sorted(i for block in nlp.blocks.values() for i in block)
    assert rows == list(range(nlp.n_constraints)) == list(range(len(nlp.lbg)))  # blocks partition g
    text = nlp.describe()
    assert f"{nlp.n_variables} variables, {nlp.n_constraints} constraints" in text
    for name, block in nlp.blocks.items():
        assert re.search(rf"{re.escape(name)}\s+{len(block)} rows", text), name


def test_a_passive_ankle_gait_has_exactly_zero_ankle_torque(biped, planner):
    g = optimize_gait(biped, passive_ankle=True, planner=planner)
    assert g.solver.passive_ankle is True
    assert np.all(g.grid_T[:, 0] == 0.0)
    assert g.checks.periodicity_error < 1e-6 and g.checks.replay_error <= 1e-5
    assert np.abs(g.grid_T[:, 1:]).max() > 1.0  # the other joints do the work
