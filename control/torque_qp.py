"""Torque-limited tracking by quadratic programming (proxsuite), beyond the paper.

Computed torque asks for the generalized force ``tau* = M qdd_r + C qd + G``;
with torque limits it may be out of reach. TorqueQP picks the physical
torques T within their box that come closest in acceleration, weighted by
the mass matrix (the kinetic-energy metric):

    min_T  (qdd(T) - qdd_r)' M (qdd(T) - qdd_r),   qdd(T) = M^-1 (B T - C qd - G)
    s.t.   -T_max <= T <= T_max

i.e. ``min (B T - tau*)' M^-1 (B T - tau*)``. When ``B^-1 tau*`` is inside
the box it is the minimizer and is returned as is, so TorqueQP equals
computed torque whenever no limit binds; otherwise proxsuite solves the box
QP and the result is projected on the box so the limits hold exactly.

In double support (a two-domain gait, :meth:`TorqueQP.double_support_torque`) the five torques, both feet's
reactions and the acceleration are found together: the acceleration closest to ``qdd_r`` in the same metric that
the closed chain can take, with both reactions inside their friction cones (``|F_t| <= mu F_n``) and the torques
within their limits (the trailing ankle's the ankle's), the trailing foot's reaction then as close as possible to
the plan's, and the torques to the plan's.
"""

from __future__ import annotations

import numpy as np
import proxsuite

from kneewalker.control.base import DynamicsModel, Reference, checked_state, finite_torques
from kneewalker.control.computed_torque import ComputedTorque
from kneewalker.control.double_support import DoubleSupportTerms, constrained_torques, require_two_domain
from kneewalker.control.laws import ControlLaw, box_qp_law, single_limit_qp_law
from kneewalker.walker.errors import InvalidArgumentError


class TorqueQP(ComputedTorque):
    """Computed torque with a box-constrained QP when the limits bind.

    Args:
        dynamics, reference, omega_n: as :class:`ComputedTorque` (omega_n = 40 rad/s).
        torque_limits: (nu,) bounds on |T| (N m); ``inf`` for an unlimited joint, 0 for an unpowered one. Default:
            the model's ``effort_limits`` when it has them (a URDF's, :class:`kneewalker.control.PinocchioDynamics`),
            else none.
        friction: mu, the friction coefficient both feet's reactions are kept within in double support.

    Example:
        >>> from kneewalker.control import FixedBaseSimulator, PinocchioDynamics, load_robot, swing_reference
        >>> arm = load_robot("z1")  # example-robot-data's Unitree Z1 arm
        >>> reference = swing_reference(arm)  # each joint swings 0.2 rad about the middle of its range, 1 s
        >>> import numpy as np
        >>> limits = np.array([np.inf, 10.0, np.inf, np.inf, np.inf, np.inf, np.inf])  # N m at the shoulder
        >>> qp = TorqueQP(PinocchioDynamics(arm), reference, torque_limits=limits)
        >>> run = FixedBaseSimulator(arm, qp, torque_limits=limits).run(1.0)
        >>> float(np.abs(run.T[:, 1]).max())  # computed torque would need 10.5 N m there
        10.0
    """

    #: Double support's priorities as weights of one cost (the acceleration's miss in the mass-matrix metric, kg m^2
    #: rad^2/s^4, comes first): the trailing reaction's distance from the plan's (per N^2), then the torques' from
    #: the plan's (per N^2 m^2), a tie-break.
    force_weight = 1e-4
    plan_weight = 1e-6

    #: An underactuated robot (B with fewer columns than coordinates) is fine: the QP finds the torques whose
    #: acceleration is closest, in the mass-matrix metric, to the computed-torque one.
    square_actuation = False

    def __init__(self, dynamics: DynamicsModel, reference: Reference, omega_n: float = 40.0,
                 torque_limits: tuple[float, ...] | np.ndarray | None = None, friction: float = 1.0):
        super().__init__(dynamics, reference, omega_n)
        if isinstance(friction, bool) or not isinstance(friction, int | float) or not 0 < friction < np.inf:
            raise InvalidArgumentError(f"friction must be a number > 0 (the coefficient mu), got {friction!r}")
        self.friction = float(friction)
        B = np.asarray(dynamics.actuation, dtype=float)
        self._square = B.shape[0] == B.shape[1] and np.linalg.matrix_rank(B) == B.shape[0]
        nu = dynamics.actuation.shape[1]
        if torque_limits is None:
            torque_limits = getattr(dynamics, "effort_limits", None)
            if torque_limits is not None and np.shape(torque_limits) != (nu,):
                torque_limits = None  # the model's limits are per coordinate; an actuation of its own needs its own
        limits = np.full(nu, np.inf) if torque_limits is None else np.asarray(torque_limits, float).reshape(-1)
        if limits.shape != (nu,) or np.any(~(limits >= 0)):
            raise InvalidArgumentError(f"torque_limits must be {nu} numbers >= 0 (N m), "
                                       f"got {np.asarray(torque_limits).tolist()}")
        self.torque_limits = limits
        self._box = np.where(np.isfinite(limits), limits, 1e20)
        self._qp = proxsuite.proxqp.dense.QP(nu, 0, 0, True)
        self._qp.settings.eps_abs = 1e-10
        self._qp.settings.eps_rel = 0.0
        self._initialized = False
        self.qp_solves = 0
        self._double_qp: proxsuite.proxqp.dense.QP | None = None

    def symbolic_law(self) -> ControlLaw | None:
        """The law in closed form for a compiled closed loop: computed torque's when no limit is finite (the QP
        then returns it exactly), :func:`~kneewalker.control.laws.single_limit_qp_law` when one is,
        :func:`~kneewalker.control.laws.box_qp_law` (the optimum over the box's faces) for more; None (the Python
        path) for an underactuated model."""
        if not self._square:
            return None
        finite = np.flatnonzero(np.isfinite(self.torque_limits))
        if finite.size == 0:
            return super().symbolic_law()
        B = self.dynamics.actuation.copy()
        if finite.size > 1:
            joints = tuple(int(j) for j in finite)
            params = {**self._params, "limits": self.torque_limits[finite].copy(), "B": B}
            return ControlLaw("qp" + "".join(str(j) for j in joints), box_qp_law(joints), params, 0)
        joint = int(finite[0])
        params = {**self._params, "limit": np.array(self.torque_limits[joint]), "B": B}
        return ControlLaw(f"qp{joint}", single_limit_qp_law(joint), params, 0)

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Physical torques within the limits, N m.

        Raises:
            InvalidArgumentError: t, q or v not finite or of the wrong size (before any QP is solved).
            NonFiniteError: non-finite torques from a finite state.
        """
        t, q, v = checked_state(t, q, v, self.dynamics.nv, self.nq)
        tau_star = self.generalized_force(t, q, v)
        if self._square:  # fully actuated: computed torque itself whenever no limit binds
            T_ctm = self._B_inv @ tau_star
            if not np.isfinite(T_ctm).all():
                finite_torques(T_ctm, t)
            if np.all(np.abs(T_ctm) <= self.torque_limits):
                return T_ctm
        elif not np.isfinite(tau_star).all():
            finite_torques(tau_star, t)
        M = self.dynamics.terms(q, v)[0]
        B = self.dynamics.actuation
        Minv_B = np.linalg.solve(M, B)
        H = B.T @ Minv_B
        H = 0.5 * (H + H.T)
        g = -Minv_B.T @ tau_star
        if not self._initialized:
            self._qp.init(H, g, None, None, None, None, None, -self._box, self._box)
            self._initialized = True
        else:
            self._qp.update(H=H, g=g, l_box=-self._box, u_box=self._box)
        self._qp.solve()
        self.qp_solves += 1
        return finite_torques(np.clip(self._qp.results.x, -self.torque_limits, self.torque_limits), t)

    def double_support_torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Five torques (N m: ankle, stance knee, hip, swing knee, trailing ankle) at t s into the step, in double
        support: the QP over acceleration, torques and both reactions (see the module's docstring).

        When no cone and no limit binds, this is the constrained form of
        :class:`~kneewalker.control.computed_torque.ComputedTorque`
        (:func:`kneewalker.control.double_support.constrained_torques`) to the weights' tie-break.
        """
        dynamics, reference = require_two_domain(self)
        t, q, v = checked_state(t, q, v, self.dynamics.nv, self.nq)
        tau_star = self.generalized_force(t, q, v)
        terms = dynamics.double_support_terms(q, v)
        T_plan = np.asarray(reference.double_support_torque(t), dtype=float)
        f_plan = np.asarray(reference.double_support_force(t), dtype=float)
        limits = np.append(self.torque_limits, self.torque_limits[0])  # the trailing ankle is an ankle
        T = self._double_support_qp(terms, np.linalg.solve(terms.mass, tau_star - terms.bias), T_plan, f_plan,
                                    limits)
        if T is None:  # infeasible within the cones and limits: the constrained form, clipped
            T = constrained_torques(terms, tau_star, T_plan, f_plan)
        return finite_torques(np.clip(T, -limits, limits), t)

    def _double_support_qp(self, terms: DoubleSupportTerms, a_r: np.ndarray, T_plan: np.ndarray, f_plan: np.ndarray,
                           limits: np.ndarray) -> np.ndarray | None:
        """The QP over z = (a (4), T (5), f (2)); the torques, or None if proxsuite finds no solution."""
        M, B, J = terms.mass, terms.actuation, terms.jacobian
        nv, nu, nf = M.shape[0], B.shape[1], J.shape[0]
        n = nv + nu + nf
        H = np.zeros((n, n))
        H[:nv, :nv] = 0.5 * (M + M.T)
        H[nv:nv + nu, nv:nv + nu] = self.plan_weight * np.eye(nu)
        H[nv + nu:, nv + nu:] = self.force_weight * np.eye(nf)
        g = np.concatenate((-M @ a_r, -self.plan_weight * T_plan, -self.force_weight * f_plan))
        A = np.vstack((np.hstack((M, -B, -J.T)), np.hstack((J, np.zeros((nf, nu + nf))))))
        b = np.concatenate((-terms.bias, -terms.drift))
        mu = self.friction
        cone = np.array([[1.0, -mu], [-1.0, -mu], [0.0, -1.0]])  # |F_t| <= mu F_n, F_n >= 0
        trailing = np.zeros((3, n))
        trailing[:, nv + nu:] = cone
        C = np.vstack((trailing, cone @ terms.stance_force_matrix))
        upper = np.concatenate((np.zeros(3), -cone @ terms.stance_force_offset))
        lower = np.full(6, -1e20)
        box = np.concatenate((np.full(nv, 1e20), np.where(np.isfinite(limits), limits, 1e20), np.full(nf, 1e20)))
        if self._double_qp is None:
            self._double_qp = proxsuite.proxqp.dense.QP(n, A.shape[0], C.shape[0], True)
            self._double_qp.settings.eps_abs = 1e-9
            self._double_qp.settings.eps_rel = 0.0
            self._double_qp.init(H, g, A, b, C, lower, upper, -box, box)
        else:
            self._double_qp.update(H=H, g=g, A=A, b=b, C=C, l=lower, u=upper, l_box=-box, u_box=box)
        self._double_qp.solve()
        self.qp_solves += 1
        results = self._double_qp.results
        if results.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
            return None
        return _on_active_set(H, g, A, b, C, upper, box, results.x, results.z)[nv:nv + nu].copy()


def _on_active_set(H: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray, C: np.ndarray, upper: np.ndarray,
                   box: np.ndarray, x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The solution of ``min x'Hx/2 + g'x``, ``A x = b``, ``C x <= upper``, ``|x| <= box`` on the active set that
    proxsuite found (the inequalities and bounds its solution ``x`` meets, to its tolerance, with a multiplier in
    ``z`` pushing against them: C's rows, then the box's), from the KKT system of that set, solved by numpy;
    ``x`` itself where that solution leaves a bound or a multiplier changes sign (the set was not the optimum's).

    proxsuite stops within its tolerance, which the double-support QP's small tie-break weights turn into about
    1e-3 N m of torque, and where it stops depends on its arguments' memory addresses (two runs of one walk
    differed by 1e-6 N m): on its active set the solution depends on the problem alone. (The box QP of single
    support is well scaled: proxsuite's solution is within 1e-10 of its optimum, and this solve, some 80 us, is not
    spent on it.)
    """
    n, rows = H.shape[0], C.shape[0]

    def near(value, bound):  # met to proxsuite's tolerance, relative to the bound's size
        return np.abs(value - bound) <= 1e-6 * (1.0 + np.abs(bound))

    active = (z[:rows] > 0.0) & near(C @ x, upper)
    high, low = (z[rows:] > 0.0) & near(x, box), (z[rows:] < 0.0) & near(x, -box)
    unit = np.eye(n)
    E = np.vstack((A, C[active], unit[high], unit[low]))  # the equalities, then the active bounds
    e = np.concatenate((b, upper[active], box[high], -box[low]))
    m = E.shape[0]
    K = np.block([[H, E.T], [E, np.zeros((m, m))]])
    rhs = np.concatenate((-g, e))
    try:
        solution = np.linalg.solve(K, rhs)
    except np.linalg.LinAlgError:  # bounds active twice over (a redundant row): the least-squares solution
        solution = np.linalg.lstsq(K, rhs, rcond=None)[0]
    x_new, multipliers = solution[:n], solution[n + A.shape[0]:]
    signs = np.concatenate((np.ones(int(active.sum()) + int(high.sum())), -np.ones(int(low.sum()))))
    margin, pull = 1e-9 * (1.0 + np.abs(x_new).max()), 1e-9 * (1.0 + np.abs(g).max())
    inside = np.all(C @ x_new <= upper + margin) and np.all(np.abs(x_new) <= box + margin)
    return x_new if np.isfinite(solution).all() and inside and np.all(signs * multipliers >= -pull) else x
