"""CasADi transcription vs Pinocchio, and the symbolic walker vs the numeric one."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_state, robot_data_urdf

from kneewalker.planning import SymbolicModel, SymbolicWalker
from kneewalker.walker import InvalidArgumentError


def _compare(model: pin.Model, rng: np.random.Generator, n: int = 100) -> None:
    sym = SymbolicModel(model)
    data = model.createData()
    frames = [f for f in range(model.nframes)]
    import casadi as ca

    q_s = ca.SX.sym("q", model.nq)
    positions = ca.Function("fk", [q_s], [ca.horzcat(*[sym.frame_position(q_s, f) for f in frames])])
    for _ in range(n):
        q = rng.uniform(-np.pi, np.pi, model.nq)
        v = rng.uniform(-3, 3, model.nv)
        a = rng.uniform(-10, 10, model.nv)
        assert np.abs(np.array(sym.rnea(q, v, a)).ravel() - pin.rnea(model, data, q, v, a)).max() < 1e-9
        assert np.abs(np.array(sym.crba(q)) - pin.crba(model, data, q)).max() < 1e-9
        assert np.abs(np.array(sym.gravity(q)).ravel() - pin.computeGeneralizedGravity(model, data, q)).max() < 1e-9
        pin.framesForwardKinematics(model, data, q)
        expected = np.column_stack([data.oMf[f].translation for f in frames])
        assert np.abs(np.array(positions(q)) - expected).max() < 1e-9


def test_walker_transcription_matches_pinocchio(biped, rng):
    _compare(biped.model, rng)


@pytest.mark.parametrize("urdf", ["ur_description/urdf/ur5_robot.urdf",
                                  "double_pendulum_description/urdf/double_pendulum.urdf"])
def test_robot_data_transcription_matches_pinocchio(urdf, rng):
    model = pin.buildModelFromUrdf(str(robot_data_urdf(urdf)))
    _compare(model, rng)


def test_unsupported_joint_is_refused():
    model = pin.Model()
    model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    with pytest.raises(InvalidArgumentError, match="base"):
        SymbolicModel(model)


def test_symbolic_walker_matches_numeric_walker(biped, rng):
    sw = SymbolicWalker(biped)
    for _ in range(30):
        q_abs, v_abs = random_state(rng)
        q, v = biped.to_relative(q_abs, v_abs)
        a = rng.uniform(-5, 5, 4)
        M, C, G = biped.dynamics(q, v, "relative")
        T = M @ a + C @ v + G
        assert np.allclose(np.array(sw.inverse_dynamics(q, v, a)).ravel(), T, atol=1e-9)
        force = biped.contact_force(q, v, T, "relative")
        assert np.allclose(np.array(sw.contact_force(q, v, a)).ravel(), [force.tangential, force.normal], atol=1e-8)
        p = biped.points(q, "relative")
        foot = np.array(sw.swing_foot(q)).ravel()
        assert foot[0] == pytest.approx(p["swing_foot_centre"][0], abs=1e-12)
        assert foot[1] == pytest.approx(p["swing_foot_lowest"][1], abs=1e-12)
        assert np.allclose(np.array(sw.swing_foot_velocity(q, v)).ravel(),
                           biped.swing_foot_velocity(q, v, "relative"), atol=1e-12)
        ke, pe = (float(x) for x in sw.energy(q, v))
        assert ke == pytest.approx(biped.kinetic_energy(q, v, "relative"), rel=1e-10)
        assert pe == pytest.approx(biped.potential_energy(q, "relative"), rel=1e-10)
        # The KKT residual vanishes at the numeric impact solution, and relabel agrees.
        qf, vf = biped.floating_state(q, v)
        J = biped.foot_point_jacobian(qf, swing=True)
        v_plus = pin.impulseDynamics(biped.model, biped.model.createData(), qf, vf, J, 0.0, 0.0)
        K = np.block([[pin.crba(biped.model, biped.model.createData(), qf), -J.T], [J, np.zeros((2, 2))]])
        M_f = K[:6, :6]
        F = np.linalg.lstsq(J.T, M_f @ (v_plus - vf), rcond=None)[0]
        residual = np.array(sw.impact_residual(q, v, v_plus, F)).ravel()
        assert np.abs(residual).max() < 1e-8
        q0, v0 = (np.array(x).ravel() for x in sw.relabel(q, v_plus))
        res = biped.impact(q, v, "relative")
        assert np.allclose(v0, res.v, atol=1e-9)
        assert np.allclose(np.angle(np.exp(1j * (biped.to_absolute(q0, v0)[0] - biped.to_absolute(res.q, res.v)[0]))),
                           0.0, atol=1e-12)
