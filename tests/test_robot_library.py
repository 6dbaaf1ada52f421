"""The control library on robots of your own: construction checks, the paper's gain rule, sampled references,
the fixed-base simulator, and the UR5 example."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from kneewalker.control import (
    ComputedTorque,
    FixedBaseSimulator,
    PinocchioDynamics,
    SampledTrajectory,
    SlidingMode,
    TorqueQP,
    boundary_layer,
    switching_gains,
)
from kneewalker.walker import Biped, urdf_variant
from kneewalker.walker.errors import InvalidArgumentError

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def ur5_example():
    return _load("ur5_tracking")


@pytest.fixture(scope="module")
def pendulum():
    example = _load("pendulum_swingup")
    model = example.double_pendulum()
    return model, example.swing_up(model, segments=40)


class _Underactuated(PinocchioDynamics):
    """The double pendulum with only its second joint driven (an acrobot)."""

    def __init__(self, model):
        super().__init__(model)
        self.actuation = np.array([[0.0], [1.0]])


def test_any_number_of_joints_gets_default_gains(ur5_example):
    model = ur5_example.ur5()
    reference = ur5_example.waypoints(model, 2.0)
    dynamics = PinocchioDynamics(model)
    smc = SlidingMode(dynamics, reference)
    assert smc.K.shape == (6,) and np.allclose(smc.K, switching_gains(dynamics, reference))
    assert ComputedTorque(dynamics, reference).Kp.shape == (6,)


def test_every_argument_is_checked_at_construction(ur5_example, pendulum):
    model = ur5_example.ur5()
    dynamics = PinocchioDynamics(model)
    four = SampledTrajectory([0.0, 1.0], np.zeros((2, 4)))
    for controller in (ComputedTorque, SlidingMode, TorqueQP):
        with pytest.raises(InvalidArgumentError, match=r"q of shape \(4,\).*6 coordinates"):
            controller(dynamics, four)
    acrobot = _Underactuated(pendulum[0])
    reference = SampledTrajectory(pendulum[1].t, pendulum[1].q)
    for controller in (ComputedTorque, SlidingMode):
        with pytest.raises(InvalidArgumentError, match="2 x 1.*TorqueQP"):
            controller(acrobot, reference)
    qp = TorqueQP(acrobot, reference, torque_limits=[2.0])
    q, v = reference.start_state()
    T = qp.torque(0.1, q + 0.01, v)
    assert T.shape == (1,) and abs(T[0]) <= 2.0
    with pytest.raises(InvalidArgumentError, match="model has no nv, actuation, terms"):
        ComputedTorque(object(), reference)


def test_a_floating_base_is_refused_by_name():
    model = pin.buildSampleModelHumanoidRandom()
    with pytest.raises(InvalidArgumentError, match="floating base.*JointModelFreeFlyer"):
        PinocchioDynamics(model)


def test_the_switching_gain_rule_bounds_a_ten_percent_model_error(ur5_example, biped, default_gait):
    """K - eta_c covers the real generalized-force error of a 10% heavier plant along the reference, and on the
    walker the rule gives the figures its docstring states."""
    model = ur5_example.ur5()
    reference = ur5_example.waypoints(model, 2.0)
    nominal, heavy = PinocchioDynamics(model), PinocchioDynamics(ur5_example.heavier(model, 1.1))
    K = switching_gains(nominal, reference, eta_c=1.0)
    worst = np.zeros(6)
    for t in np.linspace(0.0, 2.0, 201):
        q, v, a = reference.q(t), reference.v(t), reference.a(t)
        worst = np.maximum(worst, np.abs(heavy.inverse_dynamics(q, v, a) - nominal.inverse_dynamics(q, v, a)))
    assert np.all(worst <= K - 1.0 + 1e-9) and np.all(worst > 0.3 * (K - 1.0))
    walker = switching_gains(biped.dynamics_model("absolute"), default_gait)
    assert np.allclose(walker, [31.3, 26.4, 8.3, 4.0], atol=0.1)


def test_a_sampled_trajectory_passes_through_its_samples_smoothly(pendulum):
    _, swing = pendulum
    t = swing.t - swing.t[0]
    for args in ((swing.t, swing.q), (swing.t, swing.q, swing.v), (swing.t, swing.q, swing.v, swing.a)):
        ref = SampledTrajectory(*args)
        assert max(np.abs(ref.q(ti) - qi).max() for ti, qi in zip(t, swing.q, strict=True)) < 1e-12
        if len(args) > 2:
            assert max(np.abs(ref.v(ti) - vi).max() for ti, vi in zip(t, swing.v, strict=True)) < 1e-10
        # The rate and acceleration are the position's derivatives (central differences).
        h = 1e-5
        for s in (0.31, 0.77, 1.42):
            assert np.allclose((ref.q(s + h) - ref.q(s - h)) / (2 * h), ref.v(s), atol=1e-5)
            assert np.allclose((ref.v(s + h) - ref.v(s - h)) / (2 * h), ref.a(s), atol=1e-3 * (1 + abs(ref.a(s)).max()))
    end = ref.duration
    assert np.allclose(ref.q(end + 1.0), swing.q[-1]) and not ref.v(end + 1.0).any()


@pytest.mark.parametrize(("args", "words"), [
    (([0.0, 1.0, 1.0], np.zeros((3, 2))), "increase strictly"),
    (([0.0, 1.0], np.zeros((3, 2))), "at least 2 samples"),
    (([0.0, 1.0], [[0.0, np.nan], [0.0, 0.0]]), "non-finite"),
    (([0.0, 1.0], np.zeros((2, 2)), np.zeros((2, 3))), "shape of q"),
])
def test_a_sampled_trajectory_refuses_bad_samples(args, words):
    with pytest.raises(InvalidArgumentError, match=words):
        SampledTrajectory(*args)


def test_the_fixed_base_simulator_conserves_energy_without_torque(pendulum):
    model, _ = pendulum

    class Idle:
        reference = None

        def reset(self, t, q, v):
            pass

        def torque(self, t, q, v):
            return np.zeros(2)

    data = model.createData()
    q0, v0 = np.array([0.7, -0.4]), np.array([0.0, 1.5])

    def energy(q, v):
        return pin.computeKineticEnergy(model, data, q, v) + pin.computePotentialEnergy(model, data, q)

    result = FixedBaseSimulator(model, Idle(), control_rate=2000.0).run(1.0, q0, v0)
    drift = max(abs(energy(q, v) - energy(q0, v0)) for q, v in zip(result.q, result.v, strict=True))
    assert drift < 1e-7 * max(1.0, abs(energy(q0, v0))) and result.failure is None


def test_the_pendulum_swing_up_is_tracked_from_its_samples(pendulum):
    """CTM on the exact model tracks the swing-up through a SampledTrajectory of its collocation grid; what is
    left is the zero-order hold's error, first order in the period (a 1 kHz clock: 3.2e-3 rad; 4 kHz: 8e-4)."""
    model, swing = pendulum
    reference = SampledTrajectory(swing.t, swing.q)
    errors = {}
    for rate in (1000.0, 4000.0):
        result = FixedBaseSimulator(model, ComputedTorque(PinocchioDynamics(model), reference),
                                    control_rate=rate).run(reference.duration)
        errors[rate] = result.max_abs_error.max()
        assert result.failure is None
    assert errors[4000.0] < 1e-3 and errors[1000.0] < 4e-3
    assert 3.0 < errors[1000.0] / errors[4000.0] < 5.0  # first order in the period


@pytest.mark.slow
def test_the_ur5_example_compares_three_controllers(ur5_example):
    results = ur5_example.compare()
    assert set(results) == {"CTM", "SMC", "QP"}
    for name, r in results.items():
        assert r.failure is None and r.max_abs_error.max() < 1e-2, name
    limit = 0.97 * results["CTM"].max_abs_torque[1]
    assert results["QP"].max_abs_torque[1] <= limit + 1e-9  # the QP keeps its own limit, the plant clips nothing
    # The samples where the QP held its bound count as saturated, though the simulator clipped none of them.
    held = np.abs(results["QP"].T[:, 1]) >= limit * (1.0 - 1e-9)
    assert held.sum() > 0 and results["QP"].saturated_samples == held.sum()


class _StateByState:
    """The walker's dynamics interface without its batched terms: the gain rule's state-by-state path."""

    def __init__(self, dynamics):
        self.nv, self.actuation, self._dynamics = dynamics.nv, dynamics.actuation, dynamics

    def terms(self, q, v):
        return self._dynamics.terms(q, v)


@pytest.mark.parametrize("coords", ["absolute", "relative"])
def test_the_walkers_batched_gain_terms_are_pinocchios(coords, biped, default_gait):
    """The compiled terms of the gain rule (the CasADi twin, 64 states a call) against Pinocchio state by state:
    on the nominal walker and on a 20% heavier one (its inertias are the compiled function's parameter), and the
    sliding mode's gains and boundary layer the same either way."""
    rng = np.random.default_rng(3)
    q, v, a = (rng.normal(size=(130, 4)) for _ in range(3))  # 130 states: three calls, the last one padded
    q[:, 2:] += np.pi if coords == "absolute" else 0.0
    heavy = Biped.from_urdf(urdf_variant(biped.urdf_path, mass_scale=1.2))
    for walker in (biped, heavy):
        dynamics = walker.dynamics_model(coords)
        worst, inertia = dynamics.model_error_terms(q, v, a)
        for k in range(len(q)):
            M, C, G = dynamics.terms(q[k], v[k])
            np.testing.assert_allclose(worst[k], np.abs(M @ a[k]) + np.abs(C @ v[k]) + np.abs(G), rtol=1e-12,
                                       atol=1e-10)
            np.testing.assert_allclose(inertia[k], 1.0 / np.diag(np.linalg.inv(M)), rtol=1e-12)
    dynamics = biped.dynamics_model(coords)
    batched, one_by_one = (boundary_layer(d, default_gait, 1000.0) for d in (dynamics, _StateByState(dynamics)))
    for field in ("K", "epsilon", "eta_c", "inertia"):
        np.testing.assert_allclose(getattr(batched, field), getattr(one_by_one, field), rtol=1e-12)
