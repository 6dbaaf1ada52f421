"""Computed-torque control (paper eqs. 8, 10), with eq. 8's sign typo corrected.

    tau = M^ qdd_r + C^ qd + G^,   qdd_r = qdd_d - Kd (qd - qd_d) - Kp (q - q_d)

with Kd = 2 omega_n, Kp = omega_n^2. The paper prints eq. (8) as
``-C qd - G + M qdd_r``, which with its eq. (7) would not give qdd = qdd_r;
the signs of C and G are flipped here so that it does. Physical torques are
``T = B^-1 tau`` (``B = Phi`` for the walker in absolute coordinates).
"""

from __future__ import annotations

import numpy as np

from kneewalker.control import laws
from kneewalker.control.base import (
    Controller,
    DynamicsModel,
    Reference,
    chart,
    check_model_and_reference,
    checked_state,
    configuration_size,
    desired_state,
    finite_torques,
    pd_gains,
)
from kneewalker.control.double_support import ConstrainedTracking


class ComputedTorque(ConstrainedTracking, Controller):
    """Feedback linearization plus PD on the tracking error.

    Args:
        dynamics: the controller's own model (estimate) of the robot.
        reference: the trajectory to track.
        omega_n: rad/s, natural frequency of the designed error dynamics (paper: 40).

    On a two-domain gait,
    :meth:`~kneewalker.control.double_support.ConstrainedTracking.double_support_torque` gives the law's
    constrained form in double support
    (:mod:`kneewalker.control.double_support`).

    Example:
        >>> from kneewalker.control import FixedBaseSimulator, PinocchioDynamics, load_robot, swing_reference
        >>> arm = load_robot("z1")  # example-robot-data's Unitree Z1 arm
        >>> reference = swing_reference(arm)  # each joint swings 0.2 rad about the middle of its range, 1 s
        >>> ctm = ComputedTorque(PinocchioDynamics(arm), reference)
        >>> run = FixedBaseSimulator(arm, ctm).run(1.0)
        >>> bool(run.max_abs_error.max() < 1e-4)  # rad: on its own model it tracks to the reference's spline
        True
    """

    #: Whether the controller needs every coordinate actuated (B square and invertible).
    square_actuation = True

    def __init__(self, dynamics: DynamicsModel, reference: Reference, omega_n: float = 40.0):
        check_model_and_reference(dynamics, reference, type(self).__name__, self.square_actuation)
        self.dynamics = dynamics
        self.reference = reference
        self.Kd, self.Kp = pd_gains(omega_n, dynamics.nv)
        self.omega_n = float(omega_n)
        B = np.asarray(dynamics.actuation, dtype=float)
        self._B_inv = np.linalg.inv(B) if B.shape[0] == B.shape[1] else np.linalg.pinv(B)
        self._params = {"Kp": self.Kp, "Kd": self.Kd, "B_inv": self._B_inv}
        self._no_state = np.zeros(0)
        self.nq = configuration_size(dynamics)

    def reset(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """Stateless: nothing to clear (the arguments are still checked)."""
        checked_state(t, q, v, self.dynamics.nv, self.nq)

    def law_arguments(self, t: float, q: np.ndarray, v: np.ndarray):
        """``(inverse_dynamics, q, v, q_d, v_d, a_d)`` for a law at t s: the model's own, or, with continuous joints
        (nq != nv), those of the chart around q_d (:func:`kneewalker.control.base.chart`)."""
        qd, vd, ad = desired_state(self.reference, t, self.dynamics.nv)
        if self.nq == self.dynamics.nv:
            return self.dynamics.inverse_dynamics, q, v, qd, vd, ad
        error, origin, inverse_dynamics = chart(self.dynamics, q, qd)
        return inverse_dynamics, error, v, origin, vd, ad

    def reference_acceleration(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """qdd_r of eq. (10), rad/s^2."""
        _, q, v, qd, vd, ad = self.law_arguments(t, q, v)
        return laws.pd_reference_acceleration(q, v, qd, vd, ad, self.Kp, self.Kd)

    def generalized_force(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """tau of eq. (8), corrected signs, in the controller's coordinates.

        ``M a + C v + G`` is evaluated as the model's inverse dynamics at a = qdd_r (one RNEA).
        """
        inverse_dynamics, *state = self.law_arguments(t, q, v)
        return laws.computed_torque_force(inverse_dynamics, *state, self.Kp, self.Kd)

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Physical torques T = B^-1 tau (N m).

        Raises:
            InvalidArgumentError: t, q or v not finite or of the wrong size.
            NonFiniteError: the law gave non-finite torques (a state far outside its range).
        """
        t, q, v = checked_state(t, q, v, self.dynamics.nv, self.nq)
        inverse_dynamics, *state = self.law_arguments(t, q, v)
        return finite_torques(laws.computed_torque_law(laws.NUMPY, inverse_dynamics, *state, self._no_state, 0.0,
                                                       self._params)[0], t)

    def symbolic_law(self) -> laws.ControlLaw | None:
        """This controller's law for a compiled closed loop (its gains as parameters)."""
        return laws.ControlLaw("ctm", laws.computed_torque_law, dict(self._params), 0)
