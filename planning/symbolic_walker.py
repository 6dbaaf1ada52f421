"""Symbolic twins of the walker's rolling dynamics, contact geometry, impact and relabeling.

Built on the walker layer's rolling stance (:class:`kneewalker.walker.rolling.RollingSymbolic`, the
same one the compiled closed loop uses), from the same floating Pinocchio model as
:class:`kneewalker.walker.Biped`, so
the numeric and symbolic walkers cannot drift apart (the tests compare them
at random states). Coordinates are the relative ones of ``kneewalker.walker.biped``;
positions are in the step frame with ``x0 = 0``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from kneewalker.walker import Biped
from kneewalker.walker.body import STANCE_FOOT_FRAME, SWING_FOOT_FRAME
from kneewalker.walker.coordinates import A_INV, A_MATRIX, OFFSET
from kneewalker.walker.rolling import RollingSymbolic

#: Absolute-angle branch after relabeling: swing links near +pi, as in the reference gait.
BRANCH = np.array([0.0, 0.0, 2.0 * np.pi, 2.0 * np.pi])
FLIP = np.fliplr(np.eye(4))


class SymbolicWalker:
    """CasADi functions of the rolling walker (relative coordinates, SI units).

    Functions (all CasADi ``Function``, SX inside):
        inverse_dynamics(q, v, a) -> T: joint torques for given accelerations.
        dynamics_residual(q, v, a, T) -> inverse_dynamics(q, v, a) - T.
        contact_force(q, v, a) -> (F_t, F_n): ground reaction at the contact point.
        stance_node(q, v, a, T) -> (dynamics residual (4), contact force (2)) from one RNEA.
        swing_foot(q) -> (x_centre, z_lowest): swing foot centre x and lowest-point height.
        swing_foot_velocity(q, v) -> (vx, vz) of the swing foot's lowest material point.
        stance_foot_x(q) -> x of the stance foot centre.
        energy(q, v) -> (kinetic, potential).
        impact_residual(q, v, v_plus, F) -> KKT residual (8,); zero at the impact solution.
        relabel(q, v_plus) -> (q0, v0): relabeled post-impact state (relative).
        double_support_node(q, v, a, u, lam) -> (dynamics residual (4), swing foot's rolling (2), stance force (2)).
        double_impact_residual(q, v, v_plus, F) -> KKT residual (10,) of a strike into double support.
        single_strike_separation(q, v) -> (vx, vz) m/s of the old stance foot's point after a single strike.

    In double support both feet roll: ``u`` holds the 5 torques (the fifth the swing foot's ankle), ``lam`` the
    swing foot's force (F_t, F_n) in N, and the rolling row is at the acceleration level; a strike into double
    support takes ``F``, the new stance foot's impulse then the old one's (N s).

    Example:
        >>> import numpy as np
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> walker = SymbolicWalker(biped)
        >>> q = np.array([0.1, -0.05, 0.3, -0.4])
        >>> T = np.array(walker.inverse_dynamics(q, np.zeros(4), np.zeros(4))).ravel()  # N m holding the pose
        >>> M, C, G = biped.dynamics(q, np.zeros(4), "relative")  # Pinocchio's, in the same coordinates
        >>> bool(np.allclose(T, G))
        True
    """

    def __init__(self, biped: Biped):
        self.biped = biped
        model = biped.model
        #: The rolling stance this walker's functions are built on (the one shared with the compiled loop).
        self.rolling = RollingSymbolic(biped)
        self.sym = self.rolling.sym
        E, R = self.rolling.E, self.rolling.R
        q = ca.SX.sym("q", 4)
        v = ca.SX.sym("v", 4)
        a = ca.SX.sym("a", 4)
        qf, vf = self.rolling.floating(q, v)
        tau_f = self.sym.rnea(qf, vf, E @ a)
        self.inverse_dynamics = ca.Function("inverse_dynamics", [q, v, a], [E.T @ tau_f], ["q", "v", "a"], ["T"])
        u = ca.SX.sym("u", 4)
        self.dynamics_residual = ca.Function("dynamics_residual", [q, v, a, u], [E.T @ tau_f - u],
                                             ["q", "v", "a", "u"], ["r"])
        # Floating rows x, z of the inverse dynamics are the constraint force at the contact point.
        self.contact_force = ca.Function("contact_force", [q, v, a], [tau_f[0:2]], ["q", "v", "a"], ["F"])
        self.stance_node = ca.Function("stance_node", [q, v, a, u], [ca.vertcat(E.T @ tau_f - u, tau_f[0:2])],
                                       ["q", "v", "a", "u"], ["r"])

        swing_id = model.getFrameId(SWING_FOOT_FRAME)
        stance_id = model.getFrameId(STANCE_FOOT_FRAME)
        Rsw, psw = self.sym.frame_placement(qf, swing_id)
        self.swing_foot = ca.Function("swing_foot", [q], [ca.vertcat(psw[0], psw[2] - R)], ["q"], ["xz"])
        self.stance_foot_x = ca.Function("stance_foot_x", [q], [self.sym.frame_position(qf, stance_id)[0]],
                                         ["q"], ["x"])

        qf_free = ca.SX.sym("qf", 6)
        J_new = self._point_jacobian(qf_free, swing_id, R)
        self._J_new = ca.Function("J_new", [qf_free], [J_new])
        self._J_old = ca.Function("J_old", [qf_free], [self._point_jacobian(qf_free, stance_id, R)])
        v_lowest = self._J_new(qf) @ vf
        self.swing_foot_velocity = ca.Function("swing_foot_velocity", [q, v], [v_lowest], ["q", "v"], ["v_point"])

        M_f = self.sym.crba(qf)
        ke = 0.5 * ca.dot(vf, M_f @ vf)
        pe = -ca.dot(ca.DM(np.array(model.gravity.linear)), self._com_moment(qf))
        self.energy = ca.Function("energy", [q, v], [ke, pe], ["q", "v"], ["kinetic", "potential"])

        v_plus = ca.SX.sym("v_plus", 6)
        F = ca.SX.sym("F", 2)
        Jq = self._J_new(qf)
        residual = ca.vertcat(M_f @ (v_plus - vf) - Jq.T @ F, Jq @ v_plus)
        self.impact_residual = ca.Function("impact_residual", [q, v, v_plus, F], [residual],
                                           ["q", "v", "v_plus", "F"], ["r"])
        # Double support: the swing disc rolls on the ground too (the trailing foot, after a strike into it).
        J_sw, drift = self.rolling.swing_rolling_terms(q, v)
        u5, lam = ca.SX.sym("u", 5), ca.SX.sym("lam", 2)
        # The floating rows hold both feet's forces; the swing foot's point moves one for one with the base.
        self.double_support_node = ca.Function(
            "double_support_node", [q, v, a, u5, lam],
            [ca.vertcat(E.T @ tau_f - (u5[:4] + u5[4]) - J_sw.T @ lam, J_sw @ a + drift, tau_f[0:2] - lam)],
            ["q", "v", "a", "u", "lam"], ["r"])
        F_both = ca.SX.sym("F", 4)
        J_both = ca.vertcat(Jq, self._J_old(qf))
        self.double_impact_residual = ca.Function(
            "double_impact_residual", [q, v, v_plus, F_both],
            [ca.vertcat(M_f @ (v_plus - vf) - J_both.T @ F_both, J_both @ v_plus)], ["q", "v", "v_plus", "F"], ["r"])
        Minv_Jt = ca.solve(M_f, Jq.T)
        v_single = vf - Minv_Jt @ ca.solve(Jq @ Minv_Jt, Jq @ vf)
        self.single_strike_separation = ca.Function("single_strike_separation", [q, v], [self._J_old(qf) @ v_single],
                                                    ["q", "v"], ["v_point"])
        q_abs = ca.DM(A_MATRIX) @ q + ca.DM(OFFSET)
        q_new_abs = ca.DM(FLIP) @ q_abs - np.pi + ca.DM(BRANCH)
        v_new_abs = ca.DM(FLIP) @ (ca.DM(A_MATRIX) @ v_plus[2:6])
        q_new = ca.DM(A_INV) @ (q_new_abs - ca.DM(OFFSET))
        v_new = ca.DM(A_INV) @ v_new_abs
        self.relabel = ca.Function("relabel", [q, v_plus], [q_new, v_new], ["q", "v_plus"], ["q0", "v0"])

    def _point_jacobian(self, qf, frame_id: int, R: float) -> ca.SX:
        """Jacobian (2 x 6) of the velocity of a foot's lowest material point."""
        Rw, p = self.sym.frame_placement(qf, frame_id)
        pitch = ca.atan2(Rw[0, 2], Rw[2, 2])  # rotation about +y of the frame
        Jp = ca.jacobian(ca.vertcat(p[0], p[2]), qf)
        Jw = ca.jacobian(pitch, qf)
        return ca.vertcat(Jp[0, :] - R * Jw, Jp[1, :])

    def _com_moment(self, qf) -> ca.SX:
        """Sum of m_i * c_i (world), kg m."""
        placements = self.sym.placements(qf)
        total = ca.SX.zeros(3)
        model = self.biped.model
        for i in range(1, model.njoints):
            R, p = placements[i]
            inertia = model.inertias[i]
            total = total + inertia.mass * (p + R @ ca.DM(np.array(inertia.lever)))
        return total
