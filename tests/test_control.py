"""Controllers on a fixed-base example-robot-data robot (the double pendulum)."""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin
import pytest
from conftest import robot_data_urdf

from kneewalker.control import ComputedTorque, PinocchioDynamics, SlidingMode, TorqueQP, Trajectory, regulated_eta


class Sinusoid(Trajectory):
    """q_d = c + A sin(w t) per joint (rad)."""

    def __init__(self, centre, amplitude, omega):
        self.c, self.A, self.w = (np.asarray(x, float) for x in (centre, amplitude, omega))

    def q(self, t):
        return self.c + self.A * np.sin(self.w * t)

    def v(self, t):
        return self.A * self.w * np.cos(self.w * t)

    def a(self, t):
        return -self.A * self.w**2 * np.sin(self.w * t)


def pendulum(mass_scale: float = 1.0) -> pin.Model:
    model = pin.buildModelFromUrdf(str(robot_data_urdf("double_pendulum_description/urdf/double_pendulum.urdf")))
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        model.inertias[i] = pin.Inertia(inertia.mass * mass_scale, inertia.lever, inertia.inertia * mass_scale)
    return model


def run_fixed_base(plant: pin.Model, controller, q0, v0, duration=2.0, rate=1000.0, limits=None):
    """Zero-order-hold control of a fixed-base plant, RK4 with Pinocchio's ABA."""
    data = plant.createData()
    dt = 1.0 / rate
    q, v = np.array(q0, float), np.array(v0, float)
    controller.reset(0.0, q, v)
    ts, qs, vs, Ts = [], [], [], []
    for k in range(int(round(duration * rate))):
        t = k * dt
        T = controller.torque(t, q, v)
        if limits is not None:
            T = np.clip(T, -limits, limits)
        ts.append(t)
        qs.append(q.copy())
        vs.append(v.copy())
        Ts.append(T.copy())

        def f(q_, v_, T=T):
            return pin.aba(plant, data, q_, v_, T)

        a1 = f(q, v)
        a2 = f(q + 0.5 * dt * v, v + 0.5 * dt * a1)
        a3 = f(q + 0.5 * dt * (v + 0.5 * dt * a1), v + 0.5 * dt * a2)
        a4 = f(q + dt * (v + 0.5 * dt * a2), v + dt * a3)
        q = q + dt * v + dt**2 / 6.0 * (a1 + a2 + a3)
        v = v + dt / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
    return np.array(ts), np.array(qs), np.array(vs), np.array(Ts)


REF = Sinusoid([0.3, -0.2], [0.4, 0.3], [2.0, 3.0])


def test_ctm_error_decays_within_designed_envelope():
    # A fixed posture against gravity: the 1 ms hold then adds no steady-state lag.
    model = pendulum()
    omega = 20.0
    hold = Sinusoid([0.6, -0.4], [0.0, 0.0], [1.0, 1.0])
    ctm = ComputedTorque(PinocchioDynamics(model), hold, omega_n=omega)
    e0 = np.array([0.2, -0.15])
    ed0 = np.array([0.5, 0.3])
    t, q, v, _ = run_fixed_base(model, ctm, hold.q(0) + e0, hold.v(0) + ed0, duration=1.0)
    e = q - np.array([hold.q(ti) for ti in t])
    # Critically damped: e(t) = (e0 + (ed0 + w e0) t) exp(-w t). The 1 ms zero-order hold
    # perturbs it to first order in w dt (= 0.02 here) of the initial error.
    envelope = (np.abs(e0) + np.abs(ed0 + omega * e0) * t[:, None]) * np.exp(-omega * t[:, None])
    assert np.all(np.abs(e) <= envelope + omega * 1e-3 * np.abs(e0).max())
    assert np.abs(e[-1]).max() < 1e-6
    predicted = (e0 + (ed0 + omega * e0) * t[:, None]) * np.exp(-omega * t[:, None])
    assert np.abs(e - predicted).max() < 0.01 * np.abs(e0).max()


def _steady_rms(controller, plant):
    t, q, _, T = run_fixed_base(plant, controller, REF.q(0), REF.v(0), duration=4.0)
    e = q - np.array([REF.q(ti) for ti in t])
    late = t > 2.0
    return np.sqrt((e[late] ** 2).mean(axis=0)), T


def test_smc_beats_ctm_under_mass_error():
    nominal = PinocchioDynamics(pendulum())
    plant = pendulum(1.1)
    omega = 10.0
    rms_ctm, _ = _steady_rms(ComputedTorque(nominal, REF, omega_n=omega), plant)
    smc = SlidingMode(nominal, REF, omega_n=omega, epsilon=0.05, eta_c=0.01, K=(0.05, 0.02))
    rms_smc, _ = _steady_rms(smc, plant)
    assert np.all(rms_smc < 0.3 * rms_ctm), (rms_smc, rms_ctm)
    assert np.abs(smc.last_s).max() < smc.epsilon  # inside the boundary layer


def test_sliding_variable_enters_boundary_layer():
    model = pendulum()
    smc = SlidingMode(PinocchioDynamics(model), REF, omega_n=10.0, epsilon=0.05, eta_c=0.01, K=(0.05, 0.02))
    q0 = REF.q(0) + np.array([0.3, -0.3])
    history = []

    class Recorder:
        reference = REF

        def reset(self, t, q, v):
            smc.reset(t, q, v)

        def torque(self, t, q, v):
            T = smc.torque(t, q, v)
            history.append(np.abs(smc.last_s).max())
            return T

    run_fixed_base(model, Recorder(), q0, REF.v(0), duration=2.0)
    history = np.array(history)
    assert history[0] > smc.epsilon
    entered = np.flatnonzero(history < smc.epsilon)
    assert entered.size and np.all(history[entered[0]:] < smc.epsilon)


def test_regulated_eta_reading_of_eq16():
    eps, eta_c = 0.5, 1.0
    s = np.array([0.0, 0.25, 0.5, 0.75, -2.0])
    eta = regulated_eta(s, eps, eta_c)
    assert eta[0] == 0.0
    assert eta[1] == pytest.approx((np.exp(0.25) - 1) / (np.exp(0.5) - 1))
    assert eta[2] == pytest.approx(eta_c) and eta[3] == eta_c and eta[4] == eta_c
    assert np.all(np.diff(regulated_eta(np.linspace(0, 1, 50), eps, eta_c)) >= 0)


def test_torque_qp_equals_ctm_when_no_limit_binds():
    model = pendulum()
    dyn = PinocchioDynamics(model)
    ctm = ComputedTorque(dyn, REF, omega_n=20.0)
    qp = TorqueQP(dyn, REF, omega_n=20.0, torque_limits=(100.0, 100.0))
    rng = np.random.default_rng(3)
    for _ in range(50):
        q, v, t = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2), rng.uniform(0, 2)
        assert np.array_equal(qp.torque(t, q, v), ctm.torque(t, q, v))
    assert qp.qp_solves == 0


def _brute_force_box_qp(H, g, lim):
    """Exact minimizer of 1/2 x'Hx + g'x on a box by enumerating active sets."""
    n = len(g)
    best, best_val = None, np.inf
    for pattern in itertools.product((-1, 0, 1), repeat=n):
        x = np.zeros(n)
        free = [i for i in range(n) if pattern[i] == 0]
        for i in range(n):
            if pattern[i]:
                x[i] = pattern[i] * lim[i]
        if free:
            fixed = [i for i in range(n) if pattern[i]]
            rhs = -g[free] - H[np.ix_(free, fixed)] @ x[fixed]
            x[free] = np.linalg.solve(H[np.ix_(free, free)], rhs)
        if np.all(np.abs(x) <= lim + 1e-12):
            val = 0.5 * x @ H @ x + g @ x
            if val < best_val:
                best, best_val = x, val
    return best


def test_torque_qp_respects_binding_limits_and_is_optimal():
    model = pendulum()
    dyn = PinocchioDynamics(model)
    lim = np.array([0.05, 0.02])
    qp = TorqueQP(dyn, REF, omega_n=20.0, torque_limits=lim)
    ctm = ComputedTorque(dyn, REF, omega_n=20.0)
    rng = np.random.default_rng(5)
    bound = 0
    for _ in range(40):
        q, v, t = rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 2), rng.uniform(0, 2)
        T = qp.torque(t, q, v)
        assert np.all(np.abs(T) <= lim)
        tau_star = ctm.generalized_force(t, q, v)
        if np.any(np.abs(tau_star) > lim):
            bound += 1
            M, _, _ = dyn.terms(q, v)
            Minv = np.linalg.inv(M)
            expected = _brute_force_box_qp(Minv, -Minv @ tau_star, lim)
            assert np.allclose(T, expected, atol=1e-7)
    assert bound > 10


def test_torque_limits_hold_in_closed_loop():
    model = pendulum()
    lim = np.array([0.05, 0.02])
    ctm = ComputedTorque(PinocchioDynamics(model), REF, omega_n=20.0)
    _, _, _, T = run_fixed_base(model, ctm, REF.q(0) + 0.3, REF.v(0), duration=0.5, limits=lim)
    assert np.all(np.abs(T) <= lim)
    assert np.any(np.abs(T) == lim)


def test_the_box_qp_law_is_proxsuites_optimum():
    """box_qp_law's optimum over the torque box's faces equals proxsuite's solution of the same QP,
    ``min (B T - tau*)' M^-1 (B T - tau*)`` within the box, on random models where none to all of the limits bind
    (a linear inverse dynamics M a + b: the law reads M from it as the walker's)."""
    import proxsuite

    from kneewalker.control.laws import NUMPY, box_qp_law

    rng = np.random.default_rng(7)
    active_counts = set()
    for trial in range(200):
        n = 4
        L = rng.normal(size=(n, n))
        M = L @ L.T + 0.5 * np.eye(n)
        B = np.eye(n) + 0.3 * rng.normal(size=(n, n))
        b = rng.normal(size=n) * (0.05 if trial % 4 == 0 else 20.0)  # a quarter of them well inside the box
        joints = tuple(sorted(rng.choice(n, size=int(rng.integers(2, n + 1)), replace=False).tolist()))
        limits = rng.uniform(2.0, 30.0, size=len(joints))

        def inverse_dynamics(q, v, a, M=M, b=b):
            return M @ a + b

        params = {"Kp": np.full(n, 100.0), "Kd": np.full(n, 20.0), "B_inv": np.linalg.inv(B), "B": B,
                  "limits": limits}
        q, v, qd, vd, ad = (rng.normal(size=n) * (0.005 if trial % 4 == 0 else 1.0) for _ in range(5))
        T, _ = box_qp_law(joints)(NUMPY, inverse_dynamics, q, v, qd, vd, ad, None, 0.0, params)
        tau_star = inverse_dynamics(q, v, ad - 20.0 * (v - vd) - 100.0 * (q - qd))
        Minv_B = np.linalg.solve(M, B)
        box = np.full(n, 1e20)
        box[list(joints)] = limits
        qp = proxsuite.proxqp.dense.QP(n, 0, 0, True)
        qp.settings.eps_abs, qp.settings.eps_rel = 1e-12, 0.0
        qp.init(B.T @ Minv_B, -Minv_B.T @ tau_star, None, None, None, None, None, -box, box)
        qp.solve()
        expected = np.clip(qp.results.x, -box, box)
        assert np.abs(T - expected).max() <= 1e-7 * (1.0 + np.abs(expected).max()), trial
        assert np.all(np.abs(T[list(joints)]) <= limits)
        active_counts.add(int(np.sum(np.abs(T[list(joints)]) >= limits * (1 - 1e-12))))
    assert {0, 1, 2, 3} <= active_counts  # none, one and several limits binding at the optimum
