"""The rolling stance of the walker as CasADi expressions: embedding, dynamics, step kinematics.

One symbolic model of the rolling foot, in the walker layer: the compiled closed loop
(:mod:`kneewalker.walker.compiled`) and the planner's symbolic walker (:mod:`kneewalker.planning.symbolic_walker`)
are both built on :class:`RollingSymbolic`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca

from kneewalker.walker.body import STANCE_SHANK_JOINT, SWING_FOOT_FRAME
from kneewalker.walker.symbolic import SymbolicModel, inertia_vector

if TYPE_CHECKING:  # the model reads a walker's description; the walker builds its own dynamics on this one
    from kneewalker.walker.biped import Biped


class RollingSymbolic:
    """The walker's rolling stance in CasADi (SX): the one symbolic model of the rolling foot.

    The stance coordinates (relative, as :class:`kneewalker.walker.Biped`'s) embed into the floating planar model
    as ``q_f = E q + c`` and ``v_f = E v`` (``E`` the constant embedding Jacobian, ``c`` the foot-arc centre's
    height R); the stance dynamics are the floating model's projected by ``E``. The inertias can be symbolic
    parameters (the compiled closed loop's plant and model) or the model's own numbers (the planner's walker,
    :class:`kneewalker.planning.SymbolicWalker`, which builds its functions on this one).

    Attributes:
        sym: the Pinocchio model's transcription (:class:`kneewalker.walker.symbolic.SymbolicModel`).
        E, c: the embedding (6 x 4) and offset (6,); R: m, the foot radius.
    """

    def __init__(self, biped: Biped):
        self._swing_terms: ca.Function | None = None
        self.sym = SymbolicModel(biped.model)
        self.n_inertia = self.sym.n_inertia_parameters
        #: Which inertial parameters are non-zero: the others are the constant 0 in the generated code, so
        #: that the planar walker's many zero products vanish (a mass-scaled body has the same pattern).
        self.pattern = inertia_vector(biped.model) != 0.0
        self.E = ca.DM(biped.embedding)
        self.c = ca.DM([0.0, biped.foot_radius, 0.0, 0.0, 0.0, 0.0])
        self.R = biped.foot_radius
        self.swing_frame = biped.model.getFrameId(SWING_FOOT_FRAME)

    def position(self, q):
        """The floating model's q_f of the stance configuration (relative q)."""
        return self.E @ q + self.c

    def floating(self, q, v):
        """The floating model's (q_f, v_f) of the stance state (relative q, v)."""
        return self.position(q), self.E @ v

    def structural(self, inertias):
        """The parameter vector with the pattern's zeros as constants."""
        return ca.vertcat(*[inertias[i] if nonzero else 0.0 for i, nonzero in enumerate(self.pattern)])

    def inverse_dynamics(self, q, v, a, inertias):
        """Relative-coordinate generalized force (= joint torques T) and the floating rows (contact force)."""
        inertias = self.structural(inertias)
        qf, vf = self.floating(q, v)
        tau_f = self.sym.inverse_dynamics(qf, vf, self.E @ a, inertias)
        return self.E.T @ tau_f, tau_f[0:2]

    def forward_dynamics(self, q, v, T, inertias):
        """a = M_r^-1 (T - h_r), M_r = E' M E (columns by RNEA without gravity and velocity)."""
        qf, vf = self.floating(q, v)
        inertias = self.structural(inertias)
        zero = ca.SX.zeros(6)
        h = self.E.T @ self.sym.inverse_dynamics(qf, vf, zero, inertias)
        columns = [self.E.T @ self.sym.inverse_dynamics(qf, zero, self.E[:, k], inertias, gravity=False)
                   for k in range(4)]
        return ca.solve(ca.horzcat(*columns), T - h)

    def sliding_dynamics(self, q, v, slip_rate, T, sigma, inertias):
        """The stance foot sliding (:meth:`kneewalker.walker.Biped.sliding_dynamics` in CasADi):
        ``(q_rel'', s'', F_n)``, the mass matrix's columns along the sliding embedding by RNEA."""
        inertias = self.structural(inertias)
        E_s = ca.horzcat(ca.DM([1.0, 0.0, 0.0, 0.0, 0.0, 0.0]), self.E)
        qf = self.position(q)
        vf = self.E @ v + ca.vertcat(slip_rate, ca.SX.zeros(5))
        zero = ca.SX.zeros(6)
        h = self.sym.inverse_dynamics(qf, vf, zero, inertias)
        columns = [self.sym.inverse_dynamics(qf, zero, E_s[:, k], inertias, gravity=False) for k in range(5)]
        force = -ca.vertcat(sigma, 1.0, -self.R * sigma, 0.0, 0.0, 0.0)
        rhs = ca.vertcat(0.0, 0.0, T) - h
        solution = ca.solve(ca.horzcat(*columns, force), rhs)
        return solution[1:5], solution[0], solution[5]

    def swing_rolling_constraint(self, q):
        """``g(q) = (x_c - R phi, z_c - R)`` of the swing disc (m): constant while the swing foot rolls on the ground
        (phi, rad, the swing shank's pitch: the sum of the relative coordinates)."""
        _, centre = self.sym.frame_placement(self.position(q), self.swing_frame)
        return ca.vertcat(centre[0] - self.R * ca.sum1(q), centre[2] - self.R)

    def swing_rolling_terms(self, q, v):
        """The swing disc's rolling constraint at the velocity and acceleration levels: its Jacobian
        ``J = dg/dq`` (2 x 4, the contact point's velocity (x, z) per relative rate) and its drift ``J' v`` (2,),
        so that ``J a + J' v = 0`` while the swing foot rolls (:meth:`swing_rolling_constraint`); q and v may be
        any expressions (an RK4 stage's state)."""
        if self._swing_terms is None:  # differentiated once, on symbols
            qs, vs = ca.SX.sym("q", 4), ca.SX.sym("v", 4)
            J = ca.jacobian(self.swing_rolling_constraint(qs), qs)
            self._swing_terms = ca.Function("swing_rolling_terms", [qs, vs], [J, ca.jacobian(J @ vs, qs) @ vs])
        J, drift = self._swing_terms(q, v)
        return J, drift

    def double_support_dynamics(self, q, v, T, inertias):
        """Both feet rolling (:meth:`kneewalker.walker.Biped.double_support_dynamics` in CasADi).

        The stance dynamics ``M_r a + h_r = T_r + J' lambda`` (mass-matrix columns by RNEA, as
        :meth:`forward_dynamics`) with the swing disc's constraint ``J a + J' v = 0``, ``J = dg/dq``
        (:meth:`swing_rolling_constraint`), solved together. T: (5,) N m, the fifth the swing foot's ankle torque.

        Returns:
            (q_rel'' (4,), contact forces (4,): (F_t, F_n) at the stance foot, then at the swing foot, N).
        """
        inertias = self.structural(inertias)
        qf, vf = self.floating(q, v)
        zero = ca.SX.zeros(6)
        h = self.E.T @ self.sym.inverse_dynamics(qf, vf, zero, inertias)
        columns = [self.E.T @ self.sym.inverse_dynamics(qf, zero, self.E[:, k], inertias, gravity=False)
                   for k in range(4)]
        J, drift = self.swing_rolling_terms(q, v)
        kkt = ca.blockcat([[ca.horzcat(*columns), -J.T], [J, ca.SX.zeros(2, 2)]])
        generalized = T[:4] + T[4]
        solution = ca.solve(kkt, ca.vertcat(generalized - h, -drift))
        a, swing = solution[:4], solution[4:]
        stance = self.sym.inverse_dynamics(qf, vf, self.E @ a, inertias)[0:2] - swing
        return a, ca.vertcat(stance, swing)

    def kinematics(self, q):
        """(swing-foot height, swing-foot lead over the stance-foot centre, hip height), m."""
        qf = self.position(q)
        placements = self.sym.placements(qf)
        _, p_swing = self.sym.frame_placement(qf, self.swing_frame)
        hip_z = placements[STANCE_SHANK_JOINT + 2][1][2]
        return ca.vertcat(p_swing[2] - self.R, p_swing[0] - qf[0], hip_z)
