"""Integral sliding-mode control (paper eqs. 12-16, after Moosavian et al.).

    s = qd - qd_r,  qd_r = qd_d - Kd e - Kp int(e),  e = q - q_d            (12)
    tau = M^ qdd_r + C^ qd + G^ - (K + eta(s)) sat(s / eps)                  (13, 14)
    qdd_r = qdd_d - Kd e_dot - Kp e

Eq. (16) is garbled in the paper; it is read here as

    eta_i = eta_c / 2 [(1 - sigma)(e^|s_i| - 1)/(e^eps - 1) + (1 + sigma)],
    sigma = sgn(|s_i| / eps - 1),

which rises from 0 at s = 0 to eta_c at the boundary layer and is eta_c
outside it. The integral of e is accumulated between calls (rectangle rule
over the actual call times) and cleared by :meth:`SlidingMode.reset`, which
the walker's simulator calls at the start of every step.
"""

from __future__ import annotations

import numpy as np

from kneewalker.control import laws
from kneewalker.control.base import (
    Controller,
    DynamicsModel,
    Reference,
    check_model_and_reference,
    checked_state,
    desired_state,
    finite_torques,
    pd_gains,
)
from kneewalker.walker.errors import InvalidArgumentError


def regulated_eta(s: np.ndarray, epsilon: float, eta_c: float) -> np.ndarray:
    """Eq. (16) in the reading above: 0 at s = 0, eta_c at and beyond |s| = epsilon.

    (With sigma = -1 inside the layer the bracket is 2 (e^|s| - 1)/(e^eps - 1); with
    sigma = +1 outside it is 2; at |s| = eps both give eta_c.)
    """
    return laws.regulated_eta(laws.NUMPY, s, epsilon, eta_c)


def saturation(x: np.ndarray) -> np.ndarray:
    """Eq. (14): x clipped to [-1, 1]."""
    return laws.saturation(laws.NUMPY, x)


class SlidingMode(Controller):
    """Integral sliding-mode tracking controller.

    Args:
        dynamics: the controller's own model (estimate).
        reference: the trajectory to track.
        omega_n: rad/s (paper: 15); Kd = 2 omega_n, Kp = omega_n^2.
        epsilon: boundary-layer thickness of sat(s / eps) (paper: 0.5, rad/s).
        eta_c: regulated-eta ceiling (paper: 1), in units of tau.
        K: switching gains per coordinate, units of tau; default: by the paper's rule (eq. 15, 10% model
            error along the reference, :func:`kneewalker.control.gains.switching_gains`), for any number of
            joints. The paper's walker used (21, 16, 5, 5), which the study passes.
    """

    def __init__(self, dynamics: DynamicsModel, reference: Reference, omega_n: float = 15.0, epsilon: float = 0.5,
                 eta_c: float = 1.0, K: tuple[float, ...] | np.ndarray | None = None):
        check_model_and_reference(dynamics, reference, "SlidingMode")
        self.dynamics = dynamics
        self.reference = reference
        self.Kd, self.Kp = pd_gains(omega_n, dynamics.nv)
        self.omega_n = float(omega_n)
        if K is None:
            from kneewalker.control.gains import switching_gains

            K = switching_gains(dynamics, reference, eta_c=eta_c if np.isfinite(eta_c) and eta_c >= 0 else 1.0)
        self.K = np.asarray(K, dtype=float).reshape(-1)
        if self.K.shape != (dynamics.nv,) or np.any(self.K < 0):
            raise InvalidArgumentError(f"K must be {dynamics.nv} non-negative gains, got {np.asarray(K).tolist()}")
        if not np.isfinite(self.K).all():
            raise InvalidArgumentError(f"K must be finite, got {self.K.tolist()}")
        if not (isinstance(epsilon, int | float) and isinstance(eta_c, int | float) and np.isfinite(epsilon)
                and np.isfinite(eta_c) and epsilon > 0 and eta_c >= 0):
            raise InvalidArgumentError(f"epsilon must be > 0 and eta_c >= 0 (finite numbers), got {epsilon!r}, "
                                       f"{eta_c!r}")
        self.epsilon = float(epsilon)
        self.eta_c = float(eta_c)
        self._B_inv = np.linalg.inv(dynamics.actuation)
        self._params = {"Kp": self.Kp, "Kd": self.Kd, "K": self.K, "epsilon": np.array(self.epsilon),
                        "eta_c": np.array(self.eta_c), "B_inv": self._B_inv}
        self.integral = np.zeros(dynamics.nv)
        self._t_last: float | None = None
        self.last_s = np.zeros(dynamics.nv)

    def reset(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """Clear the error integral (each step starts afresh)."""
        checked_state(t, q, v, self.dynamics.nv)
        self.integral = np.zeros(self.dynamics.nv)
        self._t_last = None

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Physical torques of eq. (13), N m.

        Raises:
            InvalidArgumentError: t, q or v not finite or of the wrong size.
            NonFiniteError: the law gave non-finite torques (a state far outside its range).
        """
        t, q, v = checked_state(t, q, v, self.dynamics.nv)
        qd, vd, ad = desired_state(self.reference, t)
        elapsed = 0.0 if self._t_last is None else t - self._t_last
        self._t_last = t
        T, self.integral = laws.sliding_mode_law(laws.NUMPY, self.dynamics.inverse_dynamics, q, v, qd, vd, ad,
                                                   self.integral, elapsed, self._params)
        self.last_s = laws.sliding_surface(q, v, qd, vd, self.integral, self.Kp, self.Kd)
        return finite_torques(T, t)

    def symbolic_law(self) -> laws.ControlLaw:
        """This controller's law for a compiled closed loop (its gains as parameters)."""
        return laws.ControlLaw("smc", laws.sliding_mode_law, dict(self._params), self.dynamics.nv)
