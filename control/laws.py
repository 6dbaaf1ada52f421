"""The control laws, written once for numpy and for CasADi.

Each law is a function of plain arrays and an ``ops`` namespace (:data:`NUMPY`
or :func:`casadi_ops`) for the few operations that are not arithmetic
operators (abs, min, max, elementwise choice, expm1). The controllers call
them with numpy; a simulator that compiles the closed loop calls the same
functions with CasADi symbols, through the :class:`ControlLaw` a controller
offers (:meth:`kneewalker.control.ComputedTorque.symbolic_law`).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np

from kneewalker.walker.virtual_constraints import bezier

#: The operations the laws need, for numpy arrays.
NUMPY = SimpleNamespace(abs=np.abs, minimum=np.minimum, maximum=np.maximum, where=np.where, expm1=np.expm1,
                        solve=np.linalg.solve, stack=lambda columns: np.column_stack(columns),
                        vector=lambda entries: np.array(entries, dtype=float), dot=np.dot, outer=np.outer,
                        sign=np.sign, sqrt=np.sqrt, logical_and=np.logical_and, logical_or=np.logical_or,
                        logical_not=np.logical_not)


def casadi_ops() -> SimpleNamespace:
    """The same operations for CasADi expressions (imported on first use)."""
    import casadi as ca

    return SimpleNamespace(abs=ca.fabs, minimum=ca.fmin, maximum=ca.fmax, where=ca.if_else, expm1=ca.expm1,
                           solve=ca.solve, stack=lambda columns: ca.horzcat(*columns),
                           vector=lambda entries: ca.vertcat(*entries), dot=ca.dot, outer=lambda a, b: a @ b.T,
                           sign=ca.sign, sqrt=ca.sqrt, logical_and=ca.logic_and, logical_or=ca.logic_or,
                           logical_not=ca.logic_not)


def pd_reference_acceleration(q, v, qd, vd, ad, Kp, Kd):
    """qdd_r = qdd_d - Kd (qd - qd_d) - Kp (q - q_d), paper eq. (10) (rad/s^2)."""
    return ad - Kd * (v - vd) - Kp * (q - qd)


def saturation(ops, x):
    """Eq. (14): x clipped to [-1, 1]."""
    return ops.minimum(ops.maximum(x, -1.0), 1.0)


def regulated_eta(ops, s, epsilon, eta_c):
    """Eq. (16) as read in :mod:`kneewalker.control.sliding_mode`: 0 at s = 0, eta_c at and beyond |s| = eps."""
    a = ops.abs(s)
    return ops.where(a < epsilon, eta_c * ops.expm1(a) / ops.expm1(epsilon), eta_c + 0 * a)


def sliding_surface(q, v, qd, vd, integral, Kp, Kd):
    """Eq. (12): s = qd - qd_r with qd_r = qd_d - Kd e - Kp int(e); ``integral`` is int(q - q_d) dt (rad s)."""
    return v - (vd - Kd * (q - qd) - Kp * integral)


def sliding_mode_terms(ops, q, v, qd, vd, ad, integral, params):
    """Eqs. (12)-(16) but for the model term: (qdd_r, switching term (K + eta(s)) sat(s / eps)).

    ``tau = M qdd_r + C qd + G - switching``; ``params`` holds the gains ``Kp``, ``Kd`` (1/s^2, 1/s), the switching
    gains ``K`` and the ceiling ``eta_c`` (units of tau) and the boundary layer ``epsilon`` (units of s), as
    :class:`ControlLaw`'s parameters do.
    """
    Kp, Kd, epsilon = params["Kp"], params["Kd"], params["epsilon"]
    s = sliding_surface(q, v, qd, vd, integral, Kp, Kd)
    a_r = pd_reference_acceleration(q, v, qd, vd, ad, Kp, Kd)
    return a_r, (params["K"] + regulated_eta(ops, s, epsilon, params["eta_c"])) * saturation(ops, s / epsilon)


#: ``law(ops, inverse_dynamics, q, v, qd, vd, ad, state, elapsed, params) -> (T, new_state)``.
LawFunction = Callable[..., tuple[Any, Any]]


@dataclass(frozen=True)
class ControlLaw:
    """A controller's law in a form that can be evaluated symbolically (and compiled).

    Attributes:
        name: what it is ("ctm", "smc"); one compiled function serves every law of the same name.
        function: ``(ops, inverse_dynamics, q, v, qd, vd, ad, state, elapsed, params) -> (T, new_state)``:
            the physical torques and the internal state after the call;
            ``inverse_dynamics(q, v, a)`` is the controller's model, ``elapsed`` the time (s) since the
            previous call (0 for the first call after a reset), ``params`` a dict like ``parameters``.
        parameters: numeric values of the law's parameters (gains, boundary layer, ``B_inv`` with
            T = B^-1 tau...), by name.
        state_size: length of the internal state (0 for a memoryless law), zero after a reset.
    """

    name: str
    function: LawFunction
    parameters: dict[str, np.ndarray]
    state_size: int

    def symbolic(self, inverse_dynamics, q, v, qd, vd, ad, state, elapsed, params):
        """The law on CasADi expressions (``params`` holds symbols shaped like ``parameters``)."""
        return self.function(casadi_ops(), inverse_dynamics, q, v, qd, vd, ad, state, elapsed, params)


def computed_torque_force(inverse_dynamics, q, v, qd, vd, ad, Kp, Kd):
    """CTM's generalized force (eqs. 8, 10): tau = ID(q, qd, qdd_r) = M qdd_r + C qd + G."""
    return inverse_dynamics(q, v, pd_reference_acceleration(q, v, qd, vd, ad, Kp, Kd))


def computed_torque_law(ops, inverse_dynamics, q, v, qd, vd, ad, state, elapsed, params):
    """CTM: T = B^-1 tau; memoryless."""
    return params["B_inv"] @ computed_torque_force(inverse_dynamics, q, v, qd, vd, ad, params["Kp"],
                                                   params["Kd"]), state


def sliding_mode_law(ops, inverse_dynamics, q, v, qd, vd, ad, state, elapsed, params):
    """Integral SMC (eqs. 12-16); ``state`` is the error integral, accumulated by the rectangle rule."""
    integral = state + (q - qd) * elapsed
    a_r, switching = sliding_mode_terms(ops, q, v, qd, vd, ad, integral, params)
    return params["B_inv"] @ (inverse_dynamics(q, v, a_r) - switching), integral


def single_limit_qp_law(joint: int) -> LawFunction:
    """The torque QP's law when only ``joint`` is limited (``params["limit"]``, N m), in closed form.

    The QP ``min (B T - tau*)' M^-1 (B T - tau*)`` with one bound: if computed torque's T*
    respects it, T = T*; otherwise the bound is active (a convex quadratic under one linear
    constraint) and the free torques follow from the optimality of the rest:
    ``T_F = T*_F + H_FF^-1 H_Fj (T*_j - T_j)``, ``H = B' M^-1 B``. The same optimum as
    :class:`kneewalker.control.TorqueQP`'s proxsuite solve, without an iterative solver.
    """

    def law(ops, inverse_dynamics, q, v, qd, vd, ad, state, elapsed, params):
        tau_star = computed_torque_force(inverse_dynamics, q, v, qd, vd, ad, params["Kp"], params["Kd"])
        B_inv, B = params["B_inv"], params["B"]
        T_star = B_inv @ tau_star
        n = T_star.shape[0]
        M = mass_matrix(ops, inverse_dynamics, q)
        H = B.T @ ops.solve(M, B)
        free = [k for k in range(n) if k != joint]
        limit = params["limit"]
        T_j = ops.minimum(ops.maximum(T_star[joint], -limit), limit)
        correction = ops.solve(H[free, :][:, free], H[free, joint]) * (T_star[joint] - T_j)
        return ops.vector([T_j if k == joint else T_star[k] + correction[free.index(k)] for k in range(n)]), state

    return law


def box_qp_law(joints: tuple[int, ...]) -> LawFunction:
    """The torque QP's law with several limited ``joints`` (``params["limits"]``, N m, in their order), exactly.

    The QP ``min (T - T*)' H (T - T*)``, ``H = B' M^-1 B`` (the same as ``min (B T - tau*)' M^-1 (B T - tau*)``),
    within the box of the limited joints. Its optimum lies on one face of the box, where it is the unconstrained
    optimum restricted to that face: each limited joint at its lower bound, free or at its upper bound (3^k faces
    for k joints), the free torques ``T_F = T*_F - H_FF^-1 H_FA (T_A - T*_A)``. Of the faces' optima that respect
    the box, the one of least cost is the QP's optimum (strictly convex: it is unique), found without an
    iterative solver; computed torque's T* (every joint free) when it is inside the box. The limited torques are
    then held to the box against rounding, as :class:`kneewalker.control.TorqueQP` clips proxsuite's solution.
    """

    def law(ops, inverse_dynamics, q, v, qd, vd, ad, state, elapsed, params):
        tau_star = computed_torque_force(inverse_dynamics, q, v, qd, vd, ad, params["Kp"], params["Kd"])
        T_star = params["B_inv"] @ tau_star
        B, limits = params["B"], params["limits"]
        n = T_star.shape[0]
        H = B.T @ ops.solve(mass_matrix(ops, inverse_dynamics, q), B)
        bound = {joint: limits[i] for i, joint in enumerate(joints)}
        best = best_cost = found = None  # the least-cost face optimum inside the box so far, and whether one is
        for sides in itertools.product((0, -1, 1), repeat=len(joints)):  # the first face: every joint free (T*)
            active = {j: bound[j] * side for j, side in zip(joints, sides, strict=True) if side != 0}
            free = [k for k in range(n) if k not in active]
            entries = dict(active)
            if active and free:
                shift = ops.vector([T_a - T_star[j] for j, T_a in active.items()])
                correction = ops.solve(H[free, :][:, free], H[free, :][:, list(active)] @ shift)
                entries |= {k: T_star[k] - correction[i] for i, k in enumerate(free)}
            else:
                entries |= {k: T_star[k] for k in free}
            candidate = ops.vector([entries[k] for k in range(n)])
            d = candidate - T_star
            cost = ops.dot(d, H @ d)
            feasible = 1.0
            for j in joints:
                if j not in active:
                    feasible = ops.logical_and(feasible, ops.abs(candidate[j]) <= bound[j])
            if best is None:
                best, best_cost, found = candidate, cost, feasible
                continue
            take = ops.logical_and(feasible, ops.logical_or(ops.logical_not(found), cost < best_cost))
            best, best_cost = ops.where(take, candidate, best), ops.where(take, cost, best_cost)
            found = ops.logical_or(found, take)
        # Held to the box by comparisons, not min/max: a NaN torque stays NaN (the loop then reports it).
        held = [ops.where(best[k] < -bound[k], -bound[k], ops.where(best[k] > bound[k], bound[k], best[k]))
                if k in bound else best[k] for k in range(n)]
        return ops.vector(held), state

    return law


def mass_matrix(ops, inverse_dynamics, q):
    """M(q) by columns of the inverse dynamics without velocity and gravity: M e_k = ID(q, 0, e_k) - ID(q, 0, 0)."""
    zero = 0 * q
    gravity = inverse_dynamics(q, zero, zero)
    unit = np.eye(q.shape[0])
    return ops.stack([inverse_dynamics(q, zero, unit[:, k]) - gravity for k in range(q.shape[0])])


def _virtual_constraint_terms(ops, inverse_dynamics, q, v, params):
    """y, dy/dt, h''(s) s_dot^2 and the decoupling (J M^-1 B_a, J M^-1 (C v + G)) of the virtual constraints."""
    c, H, alpha, span = params["c"], params["H"], params["alpha"], params["span"]
    s = (ops.dot(c, q) - params["theta_start"]) / span
    s_dot = ops.dot(c, v) / span
    h, dh, ddh = bezier(alpha, s)
    y = H @ q - h
    dy = H @ v - dh * s_dot
    J = H - ops.outer(dh, c) / span  # dy/dq: y'' = J a - h''(s) s_dot^2
    M = mass_matrix(ops, inverse_dynamics, q)
    bias = inverse_dynamics(q, v, 0 * q)  # C v + G
    return y, dy, ddh * s_dot**2, J @ ops.solve(M, params["B_a"]), J @ ops.solve(M, bias)


def super_twisting_law(ops, inverse_dynamics, q, v, qd, vd, ad, state, elapsed, params):
    """Second-order sliding mode on the virtual constraints (super-twisting, Levant 1993).

    ``sigma = y' + lam y``; the outputs' acceleration is asked to be ``y'' = -lam y' + w`` with the continuous
    ``w = -k1 |sigma|^(1/2) sign(sigma) + z`` and ``z' = -k2 sign(sigma)`` (``state`` is z, integrated by the
    rectangle rule over ``elapsed``): sigma and sigma' reach 0 in finite time against a model error whose effect
    on sigma' has a bounded rate, and then y decays at the rate lam. The same decoupling as
    :func:`hybrid_zero_dynamics_law`; the passive joints' torque is exactly 0.
    """
    y, dy, drift, decoupling, bias = _virtual_constraint_terms(ops, inverse_dynamics, q, v, params)
    sigma = dy + params["lam"] * y
    z = state - params["k2"] * ops.sign(sigma) * elapsed
    w = -params["k1"] * ops.sqrt(ops.abs(sigma)) * ops.sign(sigma) + z
    u = ops.solve(decoupling, drift - params["lam"] * dy + w + bias)
    return params["S"] @ u, z


def hybrid_zero_dynamics_law(ops, inverse_dynamics, q, v, qd, vd, ad, state, elapsed, params):
    """Input-output linearization of the virtual constraints (see :mod:`kneewalker.control.hybrid_zero_dynamics`).

    The reference (qd, vd, ad) is not used: the law depends on the state alone. Memoryless.
    """
    y, dy, drift, decoupling, bias = _virtual_constraint_terms(ops, inverse_dynamics, q, v, params)
    u = ops.solve(decoupling, drift - params["Kp"] * y - params["Kd"] * dy + bias)
    return params["S"] @ u, state
