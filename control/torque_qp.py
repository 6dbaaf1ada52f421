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
"""

from __future__ import annotations

import numpy as np
import proxsuite

from kneewalker.control.base import DynamicsModel, Reference, checked_state, finite_torques
from kneewalker.control.computed_torque import ComputedTorque
from kneewalker.control.laws import ControlLaw, single_limit_qp_law
from kneewalker.walker.errors import InvalidArgumentError


class TorqueQP(ComputedTorque):
    """Computed torque with a box-constrained QP when the limits bind.

    Args:
        dynamics, reference, omega_n: as :class:`ComputedTorque` (omega_n = 40 rad/s).
        torque_limits: (nu,) bounds on |T| (N m); ``inf`` for an unlimited joint, 0 for an unpowered one. Default:
            the model's ``effort_limits`` when it has them (a URDF's, :class:`kneewalker.control.PinocchioDynamics`),
            else none.
    """

    #: An underactuated robot (B with fewer columns than coordinates) is fine: the QP finds the torques whose
    #: acceleration is closest, in the mass-matrix metric, to the computed-torque one.
    square_actuation = False

    def __init__(self, dynamics: DynamicsModel, reference: Reference, omega_n: float = 40.0,
                 torque_limits: tuple[float, ...] | np.ndarray | None = None):
        super().__init__(dynamics, reference, omega_n)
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

    def symbolic_law(self) -> ControlLaw | None:
        """The law in closed form for a compiled closed loop: computed torque's when no limit is finite (the QP
        then returns it exactly), :func:`~kneewalker.control.laws.single_limit_qp_law` when one is; None
        (the Python path) for more."""
        if not self._square:
            return None
        finite = np.flatnonzero(np.isfinite(self.torque_limits))
        if finite.size == 0:
            return super().symbolic_law()
        if finite.size > 1:
            return None
        joint = int(finite[0])
        params = {**self._params, "limit": np.array(self.torque_limits[joint]), "B": self.dynamics.actuation.copy()}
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
