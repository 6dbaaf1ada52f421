"""Physics of the rolling walker: M, C, G, energy, rolling kinematics, contact force."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import find, random_state, rk4, write_mutated_urdf

from kneewalker.walker import A_MATRIX, OFFSET, PHI, Biped

G0 = 9.81


def test_mass_matrix_symmetric_positive_definite(biped, rng):
    for _ in range(50):
        q, v = random_state(rng)
        for coords in ("absolute", "relative"):
            M, _, _ = biped.dynamics(q if coords == "absolute" else biped.to_relative(q, v)[0], v, coords)
            assert np.allclose(M, M.T, atol=1e-12)
            assert np.linalg.eigvalsh(M).min() > 1e-3


def test_mdot_minus_2c_is_skew(biped, rng):
    h = 1e-6
    for _ in range(20):
        q, v = random_state(rng)
        M_plus, _, _ = biped.dynamics(q + h * v, v)
        M_minus, _, _ = biped.dynamics(q - h * v, v)
        Mdot = (M_plus - M_minus) / (2 * h)
        _, C, _ = biped.dynamics(q, v)
        N = Mdot - 2 * C
        assert np.abs(N + N.T).max() < 1e-6 * max(1.0, np.abs(Mdot).max())
        assert np.abs(N).max() > 1e-3  # the check is not vacuous


def test_coriolis_times_velocity_matches_rnea_bias(biped, rng):
    for _ in range(20):
        q, v = random_state(rng)
        qr, vr = biped.to_relative(q, v)
        _, C, G = biped.dynamics(qr, vr, "relative")
        qf, vf = biped.floating_state(qr, vr)
        nle = biped.embedding.T @ pin.nonLinearEffects(biped.model, biped.model.createData(), qf, vf)
        assert np.allclose(C @ vr + G, nle, atol=1e-10)


def test_absolute_and_relative_dynamics_consistent(biped, rng):
    A_inv = np.linalg.inv(A_MATRIX)
    for _ in range(20):
        q, v = random_state(rng)
        qr, vr = biped.to_relative(q, v)
        Ma, Ca, Ga = biped.dynamics(q, v, "absolute")
        Mr, Cr, Gr = biped.dynamics(qr, vr, "relative")
        assert np.allclose(Ma, A_inv.T @ Mr @ A_inv, atol=1e-10)
        assert np.allclose(Ca, A_inv.T @ Cr @ A_inv, atol=1e-10)
        assert np.allclose(Ga, A_inv.T @ Gr, atol=1e-10)
        assert np.allclose(PHI, A_inv.T)
        qa, va = biped.to_absolute(qr, vr)
        assert np.allclose(qa, q) and np.allclose(va, v)


def test_forward_dynamics_consistent_with_dynamics(biped, rng):
    for _ in range(20):
        q, v = random_state(rng)
        T = rng.uniform(-80, 80, 4)
        for coords, B in (("absolute", PHI), ("relative", np.eye(4))):
            qc, vc = (q, v) if coords == "absolute" else biped.to_relative(q, v)
            a = biped.forward_dynamics(qc, vc, T, coords)
            M, C, G = biped.dynamics(qc, vc, coords)
            assert np.allclose(M @ a + C @ vc + G, B @ T, atol=1e-8)


def test_kinetic_energy_and_gravity_gradient(biped, rng):
    h = 1e-6
    for _ in range(20):
        q, v = random_state(rng)
        M, _, G = biped.dynamics(q, v)
        assert biped.kinetic_energy(q, v) == pytest.approx(0.5 * v @ M @ v, rel=1e-12)
        grad = np.array([(biped.potential_energy(q + h * e) - biped.potential_energy(q - h * e)) / (2 * h)
                         for e in np.eye(4)])
        assert np.allclose(G, grad, atol=1e-5)
        assert biped.lagrangian(q, v) == pytest.approx(biped.kinetic_energy(q, v) - biped.potential_energy(q))


def test_standing_potential_energy_reference(biped):
    # Legs straight and together: every COM height is known from the table.
    body = biped.body
    R, below = body.foot_radius, body.foot_centre_below_knee
    knee = R + below
    hip = knee + body.thigh.length
    expected = G0 * (2 * body.shank.mass * (knee - body.shank.com) + 2 * body.thigh.mass * (hip - body.thigh.com)
                     + body.hip_mass * hip)
    assert biped.potential_energy(OFFSET) == pytest.approx(expected, rel=1e-12)
    assert hip == pytest.approx(0.928, abs=1e-3)


def test_passive_stance_conserves_energy(biped):
    q0 = OFFSET + np.array([-0.25, -0.35, 0.3, 0.5])
    v0 = np.array([1.2, 0.4, -1.0, 2.0])
    qr, vr = biped.to_relative(q0, v0)
    zero = np.zeros(4)

    def f(x):
        return np.concatenate([x[4:], biped.forward_dynamics(x[:4], x[4:], zero, "relative")])

    def energy(x):
        return biped.kinetic_energy(x[:4], x[4:], "relative") + biped.potential_energy(x[:4], "relative")

    x0 = np.concatenate([qr, vr])
    x1 = rk4(f, x0, 1e-4, 3000)
    assert abs(energy(x1) - energy(x0)) / abs(energy(x0)) < 1e-6
    assert np.linalg.norm(x1 - x0) > 0.1  # it did move


def test_rolling_contact_point_at_rest_and_centre_at_height_r(biped, rng):
    model, data = biped.model, biped.model.createData()
    fid = model.getFrameId("stance_foot_centre")
    R = biped.foot_radius
    q0, v0 = random_state(rng)
    qr0, vr0 = biped.to_relative(q0, v0)
    T = rng.uniform(-30, 30, 4)

    def f(x):
        return np.concatenate([x[4:], biped.forward_dynamics(x[:4], x[4:], T, "relative")])

    x = np.concatenate([qr0, vr0])
    for _ in range(20):
        x = rk4(f, x, 1e-3, 5)
        qf, vf = biped.floating_state(x[:4], x[4:])
        pin.forwardKinematics(model, data, qf, vf)
        pin.updateFramePlacements(model, data)
        centre = data.oMf[fid].translation
        vel = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        contact_vel = vel.linear + np.cross(vel.angular, np.array([0.0, 0.0, -R]))
        assert abs(centre[2] - R) < 1e-12
        assert centre[0] == pytest.approx(R * x[0], abs=1e-12)
        assert np.abs(contact_vel).max() < 1e-12
        assert np.allclose(biped.points(x[:4], "relative")["stance_contact"], [R * x[0], 0.0], atol=1e-12)


def test_static_posture_contact_force_is_weight(biped, rng):
    for _ in range(5):
        q, _ = random_state(rng)
        v = np.zeros(4)
        qr, vr = biped.to_relative(q, v)
        _, _, G = biped.dynamics(qr, vr, "relative")
        T_hold = G  # relative generalized forces are the joint torques
        assert np.abs(biped.forward_dynamics(qr, vr, T_hold, "relative")).max() < 1e-9
        force = biped.contact_force(qr, vr, T_hold, "relative")
        assert force.normal == pytest.approx(biped.total_mass * G0, rel=1e-10)
        assert abs(force.tangential) < 1e-9


def test_lone_rolling_disc_normal_force_is_mg(tmp_path):
    """All mass at the foot centres, legs together, rolling rigidly: N = m g at any spin rate."""

    def to_disc(root):
        for name in ("thigh_a", "thigh_b", "hat"):
            inertial = find(root, "link", name).find("inertial")
            inertial.find("mass").set("value", "1e-12")
            for k in ("ixx", "iyy", "izz"):
                inertial.find("inertia").set(k, "0")
        for name in ("shank_a", "shank_b"):
            find(root, "link", name).find("inertial/origin").set("xyz", "0 0 -0.313")

    disc = Biped.from_urdf(write_mutated_urdf(tmp_path, "disc", to_disc))
    q = OFFSET.copy()  # legs together: both foot centres coincide
    m = disc.total_mass
    for omega in (0.0, 3.0, -7.0):
        v = np.array([omega, omega, omega, omega])  # rigid rotation in absolute rates
        qr, vr = disc.to_relative(q, v)
        # Joint torques that keep the joints locked with no ankle torque.
        base = disc.forward_dynamics(qr, vr, np.zeros(4), "relative")
        B = np.column_stack([disc.forward_dynamics(qr, vr, e, "relative") - base for e in np.eye(4)[1:]])
        T = np.concatenate([[0.0], np.linalg.solve(B[1:], -base[1:])])
        force = disc.contact_force(qr, vr, T, "relative")
        assert force.normal == pytest.approx(m * G0, rel=1e-8)
        assert abs(force.tangential) < 1e-8 * m * G0


def test_hat_on_either_thigh_is_the_same_walker(biped, tmp_path, rng):
    def move_hat(root):
        mount = find(root, "joint", "hat_mount")
        mount.find("parent").set("link", "thigh_b")
        mount.find("origin").set("xyz", "0 0 0")  # thigh B's frame is at the hip

    other = Biped.from_urdf(write_mutated_urdf(tmp_path, "hat_on_b", move_hat))
    assert other.body.hip_mass == pytest.approx(biped.body.hip_mass)
    assert other.body.thigh.mass == pytest.approx(biped.body.thigh.mass)
    for _ in range(5):
        q, v = random_state(rng)
        for a, b in zip(other.dynamics(q, v), biped.dynamics(q, v), strict=True):
            assert np.allclose(a, b, atol=1e-10)
