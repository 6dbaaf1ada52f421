"""Hybrid zero dynamics: virtual constraints in the gait NLP, the HZD controller, the restricted Poincaré map.

Physics checked: the Bézier derivatives by finite differences; the controller's torque makes
y'' = -Kp y - Kd y' (accelerations from Pinocchio's forward dynamics, not from the law); the ankle
torque is exactly 0 at every sample; y stays near 0 along the walk; the zero dynamics' fixed point
is the gait's periodic state; the full closed loop's step time and multiplier approach the zero
dynamics' as the control clock gets faster.
"""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pinocchio as pin
import pytest
from conftest import KNEEWALKER, robot_data_urdf

from kneewalker.control import HybridZeroDynamics, PinocchioDynamics, zero_dynamics_orbit
from kneewalker.planning import Gait, GaitOptions, hip_phase_weights, optimize_gait
from kneewalker.study import StudyContext, run_scenario
from kneewalker.study.passive_ankle import basin_start
from kneewalker.study.scenarios import floquet_multipliers, make_controller
from kneewalker.walker import InvalidArgumentError, Simulator, WalkSettings, urdf_variant
from kneewalker.walker.errors import DataFileError
from kneewalker.walker.virtual_constraints import VirtualConstraints, bezier


def impact_map(biped):
    def impact(q, v):
        after = biped.impact(q, v)
        return after.q, after.v

    return impact


@pytest.fixture(scope="module")
def hzd(biped, hzd_gait):
    return HybridZeroDynamics(biped.dynamics_model(), hzd_gait.virtual_constraints, reference=hzd_gait)


@pytest.fixture(scope="module")
def orbit(biped, hzd_gait):
    return zero_dynamics_orbit(biped.dynamics_model(), hzd_gait.virtual_constraints, impact_map(biped))


def test_bezier_derivatives_match_finite_differences(rng):
    alpha = rng.normal(size=(3, 7))
    h = 1e-5
    for s in (0.0, 0.3, 0.77, 1.0):
        value, d, dd = bezier(alpha, s)
        plus, minus = bezier(alpha, s + h)[0], bezier(alpha, s - h)[0]
        assert np.allclose(d, (plus - minus) / (2 * h), atol=1e-7)
        assert np.allclose(dd, (plus - 2 * value + minus) / h**2, atol=1e-3)
    # The end coefficients are the end values (the property HZD's impact conditions rest on).
    assert np.allclose(bezier(alpha, 0.0)[0], alpha[:, 0]) and np.allclose(bezier(alpha, 1.0)[0], alpha[:, -1])


def test_the_hzd_gait_satisfies_its_constraints_with_a_passive_ankle(biped, hzd_gait):
    vc = hzd_gait.virtual_constraints
    assert vc is not None and vc.degree == 6
    assert np.array_equal(vc.phase_weights, hip_phase_weights(biped))
    assert np.all(hzd_gait.grid_T[:, 0] == 0.0)
    knots = slice(None, None, 2)  # Hermite-Simpson: knots at even nodes
    y, dy = vc.output(hzd_gait.grid_q[knots], hzd_gait.grid_v[knots])
    assert np.abs(y).max() < 1e-8 and np.abs(dy).max() < 1e-7
    assert np.all(np.diff(hzd_gait.grid_q @ vc.phase_weights) > 0)  # a monotonic phase
    assert vc.phase(hzd_gait.grid_q[0]) == pytest.approx(0.0, abs=1e-12)
    assert vc.phase(hzd_gait.grid_q[-1]) == pytest.approx(1.0, abs=1e-12)
    assert hzd_gait.checks.replay_error <= 1e-5 and hzd_gait.checks.periodicity_error < 1e-6


def test_manifold_states_have_zero_outputs(hzd_gait):
    vc = hzd_gait.virtual_constraints
    for s, s_dot in ((0.0, 1.8), (0.4, 1.1), (1.0, 2.0)):
        q, v = vc.manifold_state(s, s_dot)
        y, dy = vc.output(q, v)
        assert np.abs(y).max() < 1e-12 and np.abs(dy).max() < 1e-12
        assert vc.phase(q) == pytest.approx(s)


def _output_rate(biped, vc, q, v, T, h):
    """dy/dt after h s of the plant's dynamics from (q, v) with T held (one RK4 step, h may be negative)."""
    def f(x):
        return np.concatenate((x[4:], biped.forward_dynamics(x[:4], x[4:], T)))

    x = np.concatenate((q, v))
    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return vc.output(x[:4], x[4:])[1]


def test_the_torque_linearizes_the_output_dynamics(biped, hzd, hzd_gait, rng):
    """y'' = -Kp y - Kd y' under the HZD torque, with y'' by central differences along Pinocchio's dynamics."""
    vc = hzd_gait.virtual_constraints
    for _ in range(4):
        i = int(rng.integers(2, len(hzd_gait.grid_t) - 2))
        q = hzd_gait.grid_q[i] + rng.normal(scale=0.02, size=4)
        v = hzd_gait.grid_v[i] + rng.normal(scale=0.1, size=4)
        T = hzd.torque(0.0, q, v)
        assert T[0] == 0.0
        y, dy = vc.output(q, v)
        h = 1e-5
        ddy = (_output_rate(biped, vc, q, v, T, h) - _output_rate(biped, vc, q, v, T, -h)) / (2 * h)
        wanted = -hzd.Kp * y - hzd.Kd * dy
        assert np.allclose(ddy, wanted, atol=1e-4 * (1 + np.abs(wanted).max()))


def test_hzd_is_generic_over_the_dynamics_interface():
    """On an acrobot (a double pendulum with a passive shoulder) from example-robot-data."""
    model = pin.buildModelFromUrdf(str(robot_data_urdf("double_pendulum_description/urdf/double_pendulum.urdf")))
    dynamics = PinocchioDynamics(model)
    vc = VirtualConstraints([1.0, 0.0], [[0.0, 1.0]], -0.3, 0.3, [[0.2, 0.1, -0.1, -0.2]])
    ctrl = HybridZeroDynamics(dynamics, vc, passive=(0,), omega_n=10.0)
    data = model.createData()
    q, v = np.array([0.1, 0.3]), np.array([0.5, -0.2])
    T = ctrl.torque(0.0, q, v)
    assert T[0] == 0.0
    a = pin.aba(model, data, q, v, T)
    s, s_dot = vc.phase(q), v[0] / vc.span
    _, dh, ddh = bezier(vc.alpha, s)
    ddy = a[1] - ddh[0] * s_dot**2 - dh[0] * a[0] / vc.span
    y, dy = vc.output(q, v)
    assert ddy == pytest.approx(float(-100.0 * y[0] - 20.0 * dy[0]), abs=1e-9)


def test_hzd_walks_twenty_steps_with_no_ankle_torque_and_stays_on_its_constraints(biped, hzd, hzd_gait):
    r = Simulator(biped, hzd, step_time=hzd_gait.step_time, torque_limits=(0.0, np.inf, np.inf, np.inf)).run(20)
    assert r.failure is None and r.steps_completed == 20
    assert np.all(r.T[:, 0] == 0.0) and r.info.saturated_samples == 0
    y, dy = hzd_gait.virtual_constraints.output(r.q, r.v)
    # Off zero only by what the 1 kHz zero-order hold lets through (a fraction of the ~0.3 rad strides).
    assert np.abs(y).max() < 5e-3 and np.abs(dy).max() < 0.2
    late = r.step >= 10
    assert np.abs(y[late]).max() < 5e-3


@pytest.mark.parametrize("scale", [0.9, 1.1])
def test_hzd_walks_twenty_steps_on_a_plant_at_90_and_110_percent(biped, hzd, hzd_gait, scale, tmp_path):
    plant = type(biped).from_urdf(urdf_variant(biped.urdf_path, mass_scale=scale, output=tmp_path / "p.urdf"))
    r = Simulator(biped, hzd, plant=plant, step_time=hzd_gait.step_time,
                  torque_limits=(0.0, np.inf, np.inf, np.inf)).run(20)
    assert r.failure is None and r.steps_completed == 20 and np.all(r.T[:, 0] == 0.0)


@pytest.mark.slow
def test_hzd_walks_a_hundred_steps(biped, hzd, hzd_gait):
    r = Simulator(biped, hzd, WalkSettings(backend="compiled"), step_time=hzd_gait.step_time).run(100)
    assert r.failure is None and r.steps_completed == 100 and np.all(r.T[:, 0] == 0.0)
    times = np.diff([e.time for e in r.impacts])
    assert np.ptp(times[-20:]) < 1e-6  # settled on its periodic walk


def test_the_compiled_hzd_loop_walks_the_pinocchio_walk(biped, hzd, hzd_gait):
    a = Simulator(biped, hzd, WalkSettings(backend="python"), step_time=hzd_gait.step_time).run(3)
    b = Simulator(biped, hzd, WalkSettings(backend="compiled"), step_time=hzd_gait.step_time).run(3)
    assert b.info.backend == "compiled" and a.steps_completed == b.steps_completed == 3
    assert max(abs(x.time - y.time) for x, y in zip(a.impacts, b.impacts, strict=True)) < 1e-9
    assert np.abs(a.q - b.q).max() < 1e-8 and np.abs(a.T - b.T).max() < 1e-6


def test_the_zero_dynamics_fixed_point_is_the_gaits_periodic_state(hzd_gait, orbit):
    vc = hzd_gait.virtual_constraints
    gait_rate = vc.phase_weights @ hzd_gait.grid_v[0] / vc.span
    assert orbit.exists and orbit.min_s_dot > 0
    assert orbit.s_dot_start == pytest.approx(gait_rate, rel=1e-3)
    assert orbit.step_time == pytest.approx(hzd_gait.step_time, rel=1e-3)
    q0, v0 = orbit.start_state(vc)
    assert np.abs(q0 - hzd_gait.grid_q[0]).max() < 1e-6 and np.abs(v0 - hzd_gait.grid_v[0]).max() < 2e-3
    assert orbit.invariance_error < 1e-9  # periodicity in the NLP makes the constraints impact invariant
    assert 0.0 < orbit.multiplier < 1.0  # a stable orbit


@pytest.mark.slow
def test_the_closed_loop_approaches_the_zero_dynamics_as_its_clock_gets_faster(biped, hzd, hzd_gait, orbit):
    """Two implementations of one orbit: the full walk at 16 kHz against the phase-integrated zero dynamics."""
    sim = Simulator(biped, hzd, WalkSettings(control_rate=16000.0, backend="compiled"), step_time=hzd_gait.step_time)
    settle = sim.run(30)
    assert settle.steps_completed == 30
    step_times = np.diff([e.time for e in settle.impacts])
    assert step_times[-1] == pytest.approx(orbit.step_time, rel=2e-3)
    x_star = np.concatenate((settle.q[-1], settle.v[-1]))

    def step_map(x):
        r = sim.run(1, x[:4], x[4:])
        return np.concatenate((r.q[-1], r.v[-1]))

    multipliers, _ = floquet_multipliers(step_map, x_star, 1e-6)
    moduli = np.abs(multipliers)
    assert moduli[0] == pytest.approx(orbit.multiplier, rel=0.03)
    assert moduli[1] < 1e-2  # the transverse directions die out within a step


def test_ctm_and_smc_fail_at_a_zero_ankle_limit_where_hzd_walks(biped, default_gait, hzd_gait):
    for kind in ("ctm", "smc"):
        r = run_scenario(StudyContext(biped, default_gait), kind, steps=1, ankle_limit=0.0)
        assert r.steps_completed == 0 and r.failure is not None
    r = run_scenario(StudyContext(biped, hzd_gait), "hzd", steps=4, ankle_limit=0.0)
    assert r.steps_completed == 4


def test_a_perturbed_start_converges_and_a_slow_one_does_not(biped, hzd_gait, orbit):
    context = StudyContext(biped, hzd_gait)
    vc = hzd_gait.virtual_constraints
    settled = run_scenario(context, "hzd", steps=30)
    x_star = np.concatenate((settled.q[-1], settled.v[-1]))
    q0, v0 = basin_start(vc, orbit.s_dot_start, 1.2, 0.05)
    assert np.abs(vc.output(q0, v0)[0]).max() == pytest.approx(0.05)  # off the manifold
    r = run_scenario(context, "hzd", steps=20, q0=q0, v0=v0)
    start = np.linalg.norm(np.concatenate((q0, v0)) - x_star)
    end = np.linalg.norm(np.concatenate((r.q[-1], r.v[-1])) - x_star)
    assert r.steps_completed == 20 and end < 0.1 * start
    q0, v0 = basin_start(vc, orbit.s_dot_start, 0.6, 0.0)  # too slow to vault over the stance foot
    assert run_scenario(context, "hzd", steps=20, q0=q0, v0=v0).steps_completed == 0


def test_hzd_gaits_round_trip_and_a_non_monotonic_phase_is_refused(hzd_gait, tmp_path):
    path = hzd_gait.save(tmp_path / "hzd.json")
    back = Gait.load(path)
    assert np.array_equal(back.virtual_constraints.alpha, hzd_gait.virtual_constraints.alpha)
    data = json.loads(path.read_text())
    data["virtual_constraints"]["phase_weights"] = [0.0, 0.0, 0.0, 1.0]  # the swing shank: falls, then rises
    data["virtual_constraints"]["outputs"] = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    with pytest.raises(DataFileError, match=r"bad\.json.*phase .* not monotonic"):
        Gait.load(bad)


def test_bad_virtual_constraints_and_gaits_are_refused(biped, default_gait):
    with pytest.raises(InvalidArgumentError, match="passive ankle"):
        GaitOptions(virtual_constraint_degree=6).validated()
    with pytest.raises(InvalidArgumentError, match="virtual_constraint_degree"):
        optimize_gait(biped, passive_ankle=True, virtual_constraint_degree=1)
    with pytest.raises(InvalidArgumentError, match="max_zero_dynamics_multiplier"):
        GaitOptions(passive_ankle=True, max_zero_dynamics_multiplier=0.5).validated()
    with pytest.raises(InvalidArgumentError, match="max_zero_dynamics_multiplier"):
        GaitOptions(passive_ankle=True, virtual_constraint_degree=6, max_zero_dynamics_multiplier=1.5).validated()
    with pytest.raises(InvalidArgumentError, match="outputs must be"):
        VirtualConstraints([1.0, 0.0, 0.0], [[0.0, 1.0, 0.0]], 0.0, 1.0, np.zeros((2, 5)))
    with pytest.raises(InvalidArgumentError, match="singular"):
        VirtualConstraints([1.0, 0.0], [[2.0, 0.0]], 0.0, 1.0, np.zeros((1, 5)))
    with pytest.raises(InvalidArgumentError, match="must differ"):
        VirtualConstraints([1.0, 0.0], [[0.0, 1.0]], 0.5, 0.5, np.zeros((1, 5)))
    with pytest.raises(InvalidArgumentError, match="virtual constraints"):
        make_controller("hzd", biped, default_gait)
    vc = VirtualConstraints([1.0, 0.0, 0.0, 0.0], np.eye(4)[1:], 0.0, 1.0, np.zeros((3, 7)))
    with pytest.raises(InvalidArgumentError, match="passive"):
        HybridZeroDynamics(biped.dynamics_model(), vc, passive=(4,))
    with pytest.raises(InvalidArgumentError, match="actuated joints"):
        HybridZeroDynamics(biped.dynamics_model(), vc, passive=(0, 1))


def test_the_cli_walks_hzd_and_refuses_a_gait_without_constraints(hzd_gait, default_gait, tmp_path):
    hzd_path, plain = hzd_gait.save(tmp_path / "hzd.json"), default_gait.save(tmp_path / "plain.json")
    ok = subprocess.run([KNEEWALKER, "simulate", "--controller", "hzd", "--gait", str(hzd_path), "--steps", "3"],
                        capture_output=True, text=True, cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    assert "steps completed: 3 of 3" in ok.stdout and "max |ankle torque| 0.0e+00 N m" in ok.stdout
    bad = subprocess.run([KNEEWALKER, "simulate", "--controller", "hzd", "--gait", str(plain)],
                         capture_output=True, text=True, cwd=tmp_path)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert bad.stderr.strip().splitlines()[-1].startswith("kneewalker: error: the hzd controller needs a gait")


@pytest.mark.slow
def test_a_stability_aware_gait_bounds_the_zero_dynamics_multiplier(biped, planner, hzd_gait, orbit):
    """The NLP's trapezoid estimate of the multiplier against the phase-integrated zero dynamics."""
    bound = 0.7
    assert orbit.multiplier > bound  # the default gait's is not already below it
    stable = optimize_gait(biped, passive_ankle=True, virtual_constraint_degree=6, max_zero_dynamics_multiplier=bound,
                           planner=planner)
    measured = zero_dynamics_orbit(biped.dynamics_model(), stable.virtual_constraints, impact_map(biped))
    assert measured.exists and measured.multiplier == pytest.approx(bound, rel=0.01)  # the bound is active
    assert stable.solver.objective > hzd_gait.solver.objective  # stability costs torque
    walk = run_scenario(StudyContext(biped, stable), "hzd", steps=20, ankle_limit=0.0)
    assert walk.steps_completed == 20


def test_an_hzd_robustness_map_walks_every_cell_with_a_passive_ankle(biped, hzd_gait, tmp_path):
    from kneewalker.study.parallel import Payload, Workers
    from kneewalker.study.robustness import SweepGrid, sweep

    result = sweep(Payload.of(biped, hzd_gait), SweepGrid(["hzd"], [1.0, 50.0], [0.9, 1.0, 1.1], 6),
                   out_dir=tmp_path / "map", workers=Workers(1))
    assert len(result.rows) == 6
    assert all(r["steps_completed"] == 6 and r["max_ankle_torque"] == 0.0 for r in result.rows)
    with pytest.raises(InvalidArgumentError, match="virtual constraints"):
        sweep(Payload.of(biped, hzd_gait.__class__.from_dict({**hzd_gait.to_dict(), "virtual_constraints": None})),
              SweepGrid(["hzd"], [1.0], [1.0], 1), out_dir=tmp_path / "no")
    assert not (tmp_path / "no").exists()  # refused before any work
