"""Impact map (paper eq. 4) and relabeling (eq. 5)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kneewalker.walker import OFFSET, relabel_absolute


def touchdown_posture(biped, rng) -> np.ndarray:
    """An absolute posture with the swing foot exactly on the ground, ahead of the stance foot."""
    while True:
        q1 = rng.uniform(0.1, 0.4)
        k_stance = rng.uniform(0.0, 0.3)
        k_swing = rng.uniform(0.0, 0.3)
        q = np.array([q1, q1 - k_stance, np.pi - q1, np.pi - q1 + k_swing])
        lo, hi = np.pi - 1.2, np.pi + 0.2  # bisection on the swing thigh angle

        def f(x, q=q, k_swing=k_swing):
            return biped.swing_foot_height(np.array([q[0], q[1], x, x + k_swing]))

        if f(lo) * f(hi) > 0:
            continue
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if f(mid) * f(lo) > 0 else (lo, mid)
        q[2], q[3] = lo, lo + k_swing
        if biped.foot_distance(q) > 0.2:
            return q


def pre_impact_velocity(rng) -> np.ndarray:
    return np.array([1.5, 1.2, -0.5, -1.0]) + rng.uniform(-0.5, 0.5, 4)


def angular_momentum_about(model, data, q, v, point_xz) -> float:
    """y-angular momentum (kg m^2/s) of the whole walker about a point of the x-z plane."""
    pin.computeCentroidalMomentum(model, data, q, v)
    h = data.hg
    com = data.com[0]
    r = com - np.array([point_xz[0], 0.0, point_xz[1]])
    return float(h.angular[1] + np.cross(r, h.linear)[1])


def test_kkt_matches_numpy_and_contact_point_stops(biped, rng):
    for _ in range(10):
        q = touchdown_posture(biped, rng)
        v = pre_impact_velocity(rng)
        qr, vr = biped.to_relative(q, v)
        qf, vf = biped.floating_state(qr, vr)
        data = biped.model.createData()
        M = pin.crba(biped.model, data, qf)
        J = biped.foot_point_jacobian(qf, swing=True)
        K = np.block([[M, -J.T], [J, np.zeros((2, 2))]])
        sol = np.linalg.solve(K, np.concatenate([M @ vf, np.zeros(2)]))
        v_plus, impulse = sol[:6], sol[6:]
        assert np.abs(J @ v_plus).max() < 1e-12
        res = biped.impact(q, v)
        assert np.allclose(res.impulse, impulse, atol=1e-9)
        q_expect, v_expect = relabel_absolute(q, np.tril(np.ones((4, 4))) @ v_plus[2:])
        assert np.allclose(res.q, q_expect, atol=1e-12)
        assert np.allclose(res.v, v_expect, atol=1e-9)
        assert res.impulse[1] > 0.0  # the ground pushes


def test_energy_never_increases(biped, rng):
    for _ in range(30):
        q = touchdown_posture(biped, rng)
        v = rng.uniform(-3, 3, 4)
        res = biped.impact(q, v)
        ke_before = biped.kinetic_energy(q, v)
        ke_after = biped.kinetic_energy(res.q, res.v)
        assert res.energy_lost >= -1e-12
        assert ke_before - ke_after == pytest.approx(res.energy_lost, abs=1e-9)


def test_angular_momentum_about_new_contact_conserved(biped, rng):
    model, data = biped.model, biped.model.createData()
    for _ in range(10):
        q = touchdown_posture(biped, rng)
        v = pre_impact_velocity(rng)
        contact = biped.points(q)["swing_foot_lowest"]
        qf, vf = biped.floating_state(*biped.to_relative(q, v))
        before = angular_momentum_about(model, data, qf, vf, contact)
        res = biped.impact(q, v)
        qr_new, vr_new = biped.to_relative(res.q, res.v)
        qf_new, vf_new = biped.floating_state(qr_new, vr_new, res.x_shift)
        # The new description starts at the new stance foot, which is the old swing foot.
        assert np.allclose(biped.points(res.q, x0=res.x_shift)["stance_contact"], contact, atol=1e-9)
        after = angular_momentum_about(model, data, qf_new, vf_new, contact)
        assert after == pytest.approx(before, rel=1e-9, abs=1e-9)
        assert abs(before) > 1.0


def test_liftoff_is_upward_for_a_walking_impact(biped, rng):
    q = touchdown_posture(biped, rng)
    res = biped.impact(q, np.array([1.6, 1.4, -0.4, -1.2]))
    assert res.liftoff_velocity[1] > 0.0


def test_relabel_preserves_points_and_is_an_involution(biped, rng):
    swap = {"stance_foot_centre": "swing_foot_centre", "stance_knee": "swing_knee", "hip": "hip",
            "swing_knee": "stance_knee", "swing_foot_centre": "stance_foot_centre"}
    for _ in range(10):
        q = touchdown_posture(biped, rng)
        v = rng.uniform(-2, 2, 4)
        before = biped.points(q)
        q2, v2 = biped.relabel(q, v)
        x_shift = before["swing_foot_centre"][0] - biped.foot_radius * q2[0]
        after = biped.points(q2, x0=x_shift)
        for old, new in swap.items():
            assert np.allclose(before[old], after[new], atol=1e-12), old
        q3, v3 = biped.relabel(q2, v2)
        assert np.allclose(np.angle(np.exp(1j * (q3 - q))), 0.0, atol=1e-12)
        assert np.allclose(v3, v)
        # The branch: stance links near 0, swing links near pi.
        assert np.all(np.abs(q2[:2]) < np.pi / 2) and np.all(np.abs(q2[2:] - np.pi) < np.pi / 2)
        qr2, vr2 = biped.relabel(*biped.to_relative(q, v), coords="relative")
        assert np.allclose(biped.to_absolute(qr2, vr2)[0], q2)


def test_relabel_matches_paper_equation_5(biped):
    q = np.array([0.3, 0.1, np.pi - 0.3, np.pi - 0.2])
    q2, _ = biped.relabel(q, np.zeros(4))
    expected = np.array([q[3] - np.pi, q[2] - np.pi, q[1] - np.pi + 2 * np.pi, q[0] - np.pi + 2 * np.pi])
    assert np.allclose(q2, expected)
    assert np.allclose(OFFSET, [0, 0, np.pi, np.pi])


def test_symmetric_from_upper_is_the_triangles_sum_bit_for_bit(biped, rng):
    """Pinocchio's upper triangle mirrored: the numbers of ``np.triu(U) + np.triu(U, 1).T``, a signed zero's sign
    included, whatever the lower triangle holds (a NaN there does not leak)."""
    from kneewalker.walker.impact import symmetric_from_upper

    data = biped.model.createData()
    for _ in range(5):
        qf = pin.randomConfiguration(biped.model, -np.ones(6), np.ones(6))
        upper = pin.crba(biped.model, data, qf).copy()
        upper[np.tril_indices(6, -1)] = 1e3 * rng.normal(size=15)
        upper[3, 1] = np.nan
        upper[0, 5] = -0.0
        full = symmetric_from_upper(upper)
        assert full.tobytes() == (np.triu(upper) + np.triu(upper, 1).T).tobytes()
        assert np.isfinite(full).all() and np.array_equal(full, full.T)
