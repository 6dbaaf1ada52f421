"""The control library on example-robot-data's arms as they ship: the defaults, the limits, continuous and mimic
joints, and the messages of a mismatched robot."""

from __future__ import annotations

import warnings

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
    load_robot,
    robot_urdf,
    scaled_inertias,
)
from kneewalker.walker import Biped, Simulator, TrackingMetrics
from kneewalker.walker.errors import ChatterWarning, InvalidArgumentError, LimitWarning, URDFError

ARMS = ("panda", "talos_arm", "double_pendulum", "z1", "kinova")


def motion(model: pin.Model, duration: float = 2.0, amplitude: float = 0.3, centre: np.ndarray | None = None
           ) -> SampledTrajectory:
    """Every joint out and back by ``amplitude`` rad from ``centre`` (default: the model's neutral configuration,
    moved just inside each joint's range), at rest at both ends, as configurations of the model."""
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    if centre is None:
        centre = pin.neutral(model)
        for j in range(1, model.njoints):
            i = model.idx_qs[j]
            if model.nqs[j] == 1 and np.isfinite(lower[i]) and np.isfinite(upper[i]) \
                    and upper[i] - lower[i] > 2 * amplitude + 0.1:
                centre[i] = np.clip(centre[i], lower[i] + 0.05, upper[i] - amplitude - 0.05)
    t = np.linspace(0.0, duration, 41)
    phase = 0.5 * (1.0 - np.cos(2.0 * np.pi * t / duration))
    q = np.array([pin.integrate(model, centre, p * amplitude * np.ones(model.nv)) for p in phase])
    return SampledTrajectory(t, q, model=model)


@pytest.fixture(scope="module")
def arms():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)  # the double pendulum's URDF gives no effort limits
        return {name: (load_robot(name), PinocchioDynamics(load_robot(name))) for name in ARMS}


@pytest.mark.parametrize("name", ARMS)
def test_five_arms_are_tracked_by_every_controller_with_the_defaults(arms, name):
    """At 1 kHz with the plant 10% heavier: within 5e-3 rad, SMC's torque rate under 100 N m/s, no chatter."""
    model, dynamics = arms[name]
    reference = motion(model)
    plant = scaled_inertias(model, 1.1)
    for controller in (ComputedTorque(dynamics, reference), SlidingMode(dynamics, reference),
                       TorqueQP(dynamics, reference)):
        with warnings.catch_warnings():
            warnings.simplefilter("error", ChatterWarning)
            result = FixedBaseSimulator(plant, controller).run(2.0)
        assert result.failure is None
        assert result.max_abs_error.max() < 5e-3, (name, type(controller).__name__, result.max_abs_error.max())
        if isinstance(controller, SlidingMode):
            assert result.chatter.max() < 100.0, (name, result.chatter.max())
        metrics = result.metrics()
        assert isinstance(metrics, TrackingMetrics) and metrics.max_abs_error == tuple(result.max_abs_error)


def test_the_paper_boundary_layer_chatters_on_a_light_arm_and_says_so(arms):
    """z1's wrist (an effective inertia of a few 1e-4 kg m^2): eta_c = 1, eps = 0.5 give a loop gain per period far
    above 1 at 1 kHz; the run warns and its torque rate is in the thousands of N m/s. The defaults scale both."""
    model, dynamics = arms["z1"]
    reference = motion(model)
    with pytest.warns(ChatterWarning, match="chatters on joint"):
        paper = FixedBaseSimulator(model, SlidingMode(dynamics, reference, epsilon=0.5, eta_c=1.0)).run(1.0)
    assert paper.chatter.max() > 1000.0
    layer = boundary_layer(dynamics, reference, 1000.0)
    gain_per_period = layer.K * 1e-3 / (layer.epsilon * layer.inertia)
    assert np.all(gain_per_period <= 0.5 + 1e-12)
    assert layer.eta_c.min() < 1.0  # shrunk where the joint is light


def test_the_walker_keeps_the_papers_layer(biped, default_gait):
    smc = SlidingMode(biped.dynamics_model(), default_gait)
    assert smc.epsilon == 0.5 and smc.eta_c == 1.0


def test_continuous_joints_are_served_unedited(arms, tmp_path):
    """kinova has three continuous joints (nq 9, nv 6): the error is pin.difference, the reference lives in the
    configuration space. Cross-check: the same arm with those joints made revolute (one coordinate each) walks the
    same motion to 1e-9 rad, with every controller."""
    model, dynamics = arms["kinova"]
    assert (dynamics.nq, dynamics.nv) == (9, 6)
    reference = motion(model)
    assert reference.q(1.0).shape == (9,) and reference.v(1.0).shape == (6,)
    text = robot_urdf("kinova").read_text().replace('type="continuous"', 'type="revolute"')
    (tmp_path / "kinova_revolute.urdf").write_text(text)
    flat = pin.buildModelFromUrdf(str(tmp_path / "kinova_revolute.urdf"))
    assert flat.nq == flat.nv == 6
    angles = np.array([dynamics.difference(pin.neutral(model), reference.q(t)) for t in np.linspace(0, 2, 41)])
    flat_reference = SampledTrajectory(np.linspace(0, 2, 41), angles)
    for kind in (ComputedTorque, SlidingMode, TorqueQP):
        runs = [FixedBaseSimulator(scaled_inertias(m, 1.1), kind(d, r)).run(1.0)
                for m, d, r in ((model, dynamics, reference), (flat, PinocchioDynamics(flat), flat_reference))]
        assert np.abs(runs[0].error - runs[1].error).max() < 1e-9, kind.__name__
        assert np.abs(runs[0].T - runs[1].T).max() < 1e-7, kind.__name__
    # A continuous joint crossing pi: the error is the wrapped angle, not the 2 pi jump of its coordinates.
    crossing = pin.integrate(model, pin.neutral(model), np.array([np.pi - 1e-3, 0, 0, 0, 0, 0]))
    past = pin.integrate(model, crossing, np.array([2e-3, 0, 0, 0, 0, 0]))
    assert dynamics.difference(crossing, past)[0] == pytest.approx(2e-3, abs=1e-12)


def test_mimic_joints_are_refused_in_one_line():
    panda = load_robot("panda", mimic=True)
    with pytest.raises(InvalidArgumentError, match="mimic joint.*without mimic=True"):
        PinocchioDynamics(panda)
    with pytest.raises(InvalidArgumentError, match="mimic joint"):
        FixedBaseSimulator(panda, ComputedTorque(PinocchioDynamics(load_robot("panda")), motion(load_robot("panda"))))


def test_urdf_limits_are_the_defaults_and_reported(arms):
    model, dynamics = arms["z1"]
    assert np.array_equal(dynamics.effort_limits, model.effortLimit)
    qp = TorqueQP(dynamics, motion(model))
    assert np.array_equal(qp.torque_limits, model.effortLimit)
    with pytest.warns(LimitWarning, match="effort limit of 0"):
        PinocchioDynamics(load_robot("double_pendulum"))
    # A limit of 0 bounds nothing; the QP holding a bound counts as saturation though the simulator clips nothing.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)
        pendulum = PinocchioDynamics(load_robot("double_pendulum"))
    assert np.all(np.isinf(pendulum.effort_limits))
    reference = motion(model)
    free = FixedBaseSimulator(model, ComputedTorque(dynamics, reference)).run(2.0)
    limits = np.full(model.nv, np.inf)
    limits[1] = 0.8 * free.max_abs_torque[1]
    held = FixedBaseSimulator(model, TorqueQP(dynamics, reference, torque_limits=limits)).run(2.0)
    at_bound = np.abs(held.T[:, 1]) >= limits[1] * (1 - 1e-9)
    assert at_bound.any() and held.saturated_samples == int(at_bound.sum())
    # A motion beyond the joint ranges is reported, joint by joint.
    swing = 4.0 * np.sin(np.linspace(0, np.pi, 11))[:, None] * np.ones(model.nv)
    wide = SampledTrajectory(np.linspace(0, 1, 11), pin.neutral(model) + swing)
    with pytest.warns(LimitWarning, match="beyond its position limit"):
        run = FixedBaseSimulator(model, ComputedTorque(dynamics, wide)).run(1.0)
    assert {e.kind for e in run.limit_excesses} >= {"position"}
    for excess in run.limit_excesses:
        assert excess.joint in list(model.names)


def test_mismatched_robots_and_paths_are_one_line_errors(arms, tmp_path):
    panda, z1 = arms["panda"], arms["z1"]
    with pytest.raises(InvalidArgumentError, match="controller's model has 7 coordinates and the plant 'panda' 9"):
        FixedBaseSimulator(panda[0], ComputedTorque(z1[1], motion(z1[0])))
    with pytest.raises(InvalidArgumentError, match="drives 7 coordinates.*the walker has 4"):
        Simulator(Biped.default(), ComputedTorque(z1[1], motion(z1[0])))
    assert PinocchioDynamics(robot_urdf("z1")).nv == 7
    assert PinocchioDynamics(str(robot_urdf("z1"))).nv == 7
    with pytest.raises(URDFError, match="no such URDF file"):
        PinocchioDynamics(tmp_path / "z1.urdf")
    (tmp_path / "broken.urdf").write_text("<robot name='x'><link name='a'/><joint/></robot>")
    with pytest.raises(URDFError, match="broken.urdf"):
        PinocchioDynamics(tmp_path / "broken.urdf")
    with pytest.raises(InvalidArgumentError, match="no robot called 'z2'"):
        load_robot("z2")
    with pytest.raises(InvalidArgumentError, match="pinocchio.Model or the path"):
        PinocchioDynamics(42)


def test_scaled_inertias_scale_masses_and_inertias_only(arms):
    model, dynamics = arms["z1"]
    heavy = scaled_inertias(model, 1.1)
    q = pin.neutral(model) + 0.2
    M, M_heavy = pin.crba(model, model.createData(), q), pin.crba(heavy, heavy.createData(), q)
    assert np.allclose(np.triu(M_heavy), 1.1 * np.triu(M), rtol=1e-12, atol=1e-15)  # M is linear in the inertias
    assert heavy.inertias[2].lever.tolist() == model.inertias[2].lever.tolist()
    with pytest.raises(InvalidArgumentError):
        scaled_inertias(model, 0.0)
