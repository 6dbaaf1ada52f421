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

import math

import numpy as np

from kneewalker.control.base import Controller, DynamicsModel, Reference, desired_state, pd_gains
from kneewalker.walker.errors import InvalidArgumentError


def regulated_eta(s: np.ndarray, epsilon: float, eta_c: float) -> np.ndarray:
    """Eq. (16) in the reading above: 0 at s = 0, eta_c at and beyond |s| = epsilon.

    (With sigma = -1 inside the layer the bracket is 2 (e^|s| - 1)/(e^eps - 1); with
    sigma = +1 outside it is 2; at |s| = eps both give eta_c.)
    """
    a = np.abs(s)
    return np.where(a < epsilon, eta_c * np.expm1(a) / math.expm1(epsilon), eta_c)


def saturation(x: np.ndarray) -> np.ndarray:
    """Eq. (14): x clipped to [-1, 1]."""
    return np.minimum(np.maximum(x, -1.0), 1.0)


class SlidingMode(Controller):
    """Integral sliding-mode tracking controller.

    Args:
        dynamics: the controller's own model (estimate).
        reference: the trajectory to track.
        omega_n: rad/s (paper: 15); Kd = 2 omega_n, Kp = omega_n^2.
        epsilon: boundary-layer thickness of sat(s / eps) (paper: 0.5, rad/s).
        eta_c: regulated-eta ceiling (paper: 1), in units of tau.
        K: switching gains per coordinate (paper: 21, 16, 5, 5), units of tau.
    """

    def __init__(self, dynamics: DynamicsModel, reference: Reference, omega_n: float = 15.0, epsilon: float = 0.5,
                 eta_c: float = 1.0, K: tuple[float, ...] | np.ndarray = (21.0, 16.0, 5.0, 5.0)):
        self.dynamics = dynamics
        self.reference = reference
        self.omega_n = float(omega_n)
        self.Kd, self.Kp = pd_gains(self.omega_n, dynamics.nv)
        self.K = np.asarray(K, dtype=float).reshape(-1)
        if self.K.shape != (dynamics.nv,) or np.any(self.K < 0):
            raise InvalidArgumentError(f"K must be {dynamics.nv} non-negative gains, got {np.asarray(K).tolist()}")
        if not epsilon > 0 or not eta_c >= 0:
            raise InvalidArgumentError(f"epsilon must be > 0 and eta_c >= 0, got {epsilon}, {eta_c}")
        self.epsilon = float(epsilon)
        self.eta_c = float(eta_c)
        self._B_inv = np.linalg.inv(dynamics.actuation)
        self.integral = np.zeros(dynamics.nv)
        self._t_last: float | None = None
        self.last_s = np.zeros(dynamics.nv)

    def reset(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """Clear the error integral (each step starts afresh)."""
        self.integral = np.zeros(self.dynamics.nv)
        self._t_last = None

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Physical torques of eq. (13)."""
        qd, vd, ad = desired_state(self.reference, t)
        e = q - qd
        if self._t_last is not None:
            self.integral = self.integral + e * (t - self._t_last)
        self._t_last = t
        e_dot = v - vd
        v_r = vd - self.Kd * e - self.Kp * self.integral
        a_r = ad - self.Kd * e_dot - self.Kp * e
        s = v - v_r
        self.last_s = s
        gain = self.K + regulated_eta(s, self.epsilon, self.eta_c)
        tau = self.dynamics.inverse_dynamics(q, v, a_r) - gain * saturation(s / self.epsilon)
        return self._B_inv @ tau
