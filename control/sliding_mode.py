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
    chart,
    check_model_and_reference,
    checked_state,
    configuration_size,
    desired_state,
    finite_torques,
    pd_gains,
)
from kneewalker.control.double_support import ConstrainedTracking
from kneewalker.walker.errors import InvalidArgumentError


def regulated_eta(s: np.ndarray, epsilon: float, eta_c: float) -> np.ndarray:
    """Eq. (16) in the reading above: 0 at s = 0, eta_c at and beyond |s| = epsilon.

    (With sigma = -1 inside the layer the bracket is 2 (e^|s| - 1)/(e^eps - 1); with
    sigma = +1 outside it is 2; at |s| = eps both give eta_c.)

    Example:
        >>> import numpy as np
        >>> regulated_eta(np.array([0.0, 0.25, 0.5, 2.0]), epsilon=0.5, eta_c=1.0).round(4).tolist()  # rad/s in
        [0.0, 0.4378, 1.0, 1.0]
    """
    return laws.regulated_eta(laws.NUMPY, s, epsilon, eta_c)


def _one_or_each(value: float | np.ndarray) -> float | np.ndarray:
    """A float when every entry of ``value`` is the same (the compiled law keeps a scalar parameter), else the array."""
    arr = np.asarray(value, dtype=float)
    return float(arr.reshape(-1)[0]) if arr.size == 1 or np.all(arr == arr.reshape(-1)[0]) else arr.copy()


def saturation(x: np.ndarray) -> np.ndarray:
    """Eq. (14): x clipped to [-1, 1].

    Example:
        >>> import numpy as np
        >>> saturation(np.array([-3.0, -0.5, 0.0, 0.5, 3.0])).tolist()
        [-1.0, -0.5, 0.0, 0.5, 1.0]
    """
    return laws.saturation(laws.NUMPY, x)


class SlidingMode(ConstrainedTracking, Controller):
    """Integral sliding-mode tracking controller.

    Args:
        dynamics: the controller's own model (estimate).
        reference: the trajectory to track.
        omega_n: rad/s (paper: 15); Kd = 2 omega_n, Kp = omega_n^2.
        epsilon: boundary-layer thickness of sat(s / eps), rad/s; default: the paper's 0.5, widened per
            coordinate where the robot's inertia and the control rate ask for it
            (:func:`kneewalker.control.gains.boundary_layer`).
        eta_c: regulated-eta ceiling, units of tau; default: the paper's 1, shrunk per coordinate with the
            joint's inertia and the control period (the same rule).
        K: switching gains per coordinate, units of tau; default: by the paper's rule (eq. 15, 10% model
            error along the reference, :func:`kneewalker.control.gains.switching_gains`), for any number of
            joints. The paper's walker used (21, 16, 5, 5), which the study passes.
        control_rate: Hz, the rate the controller will run at: the defaults of ``epsilon`` and ``eta_c`` keep the
            boundary layer's loop smooth at this rate (a given ``epsilon``, ``eta_c`` and ``K`` ignore it).

    On a two-domain gait,
    :meth:`~kneewalker.control.double_support.ConstrainedTracking.double_support_torque` gives the law's
    constrained form in double support
    (:mod:`kneewalker.control.double_support`), the error integral running on through it.

    On the walker the defaults are the paper's eta_c and epsilon; on a light arm (a wrist of 3e-4 kg m^2 at
    1 kHz) the paper's would chatter, and the defaults scale them down.

    Example:
        >>> from kneewalker.control import FixedBaseSimulator, PinocchioDynamics, load_robot, swing_reference
        >>> arm = load_robot("z1")  # example-robot-data's Unitree Z1 arm
        >>> reference = swing_reference(arm)  # each joint swings 0.2 rad about the middle of its range, 1 s
        >>> from kneewalker.control import scaled_inertias
        >>> smc = SlidingMode(PinocchioDynamics(arm), reference)
        >>> run = FixedBaseSimulator(scaled_inertias(arm, 1.1), smc).run(1.0)  # a plant 10% heavier
        >>> bool(run.max_abs_error.max() < 5e-3)  # rad
        True
    """

    def __init__(self, dynamics: DynamicsModel, reference: Reference, omega_n: float = 15.0,
                 epsilon: float | None = None, eta_c: float | None = None,
                 K: tuple[float, ...] | np.ndarray | None = None, control_rate: float = 1000.0):
        check_model_and_reference(dynamics, reference, "SlidingMode")
        self.dynamics = dynamics
        self.reference = reference
        self.Kd, self.Kp = pd_gains(omega_n, dynamics.nv)
        self.omega_n = float(omega_n)
        for name, value, low in (("epsilon", epsilon, 0.0), ("eta_c", eta_c, None)):
            if value is not None and not (isinstance(value, int | float) and not isinstance(value, bool)
                                          and np.isfinite(value) and (value > low if low is not None else value >= 0)):
                raise InvalidArgumentError(f"{name} must be a finite number {'> 0' if low is not None else '>= 0'}, "
                                           f"got {value!r}")
        if K is None or epsilon is None or eta_c is None:
            from kneewalker.control.gains import LAYER_GAIN, PAPER_EPSILON, boundary_layer

            layer = boundary_layer(dynamics, reference, control_rate, epsilon=epsilon, eta_c=eta_c)
            gains = layer.K if K is None else np.asarray(K, dtype=float).reshape(-1)
            widths = layer.epsilon
            if epsilon is None and K is not None and gains.shape == layer.inertia.shape:  # the layer for these K
                widths = np.maximum(PAPER_EPSILON, gains / (control_rate * LAYER_GAIN * layer.inertia))
            K, epsilon, eta_c = gains, widths, layer.eta_c
        self.K = np.asarray(K, dtype=float).reshape(-1)
        if self.K.shape != (dynamics.nv,) or np.any(self.K < 0):
            raise InvalidArgumentError(f"K must be {dynamics.nv} non-negative gains, got {np.asarray(K).tolist()}")
        if not np.isfinite(self.K).all():
            raise InvalidArgumentError(f"K must be finite, got {self.K.tolist()}")
        #: rad/s and units of tau: one number when every coordinate has the same, else one per coordinate.
        self.epsilon = _one_or_each(epsilon)
        self.eta_c = _one_or_each(eta_c)
        self._B_inv = np.linalg.inv(dynamics.actuation)
        self._params = {"Kp": self.Kp, "Kd": self.Kd, "K": self.K, "epsilon": np.array(self.epsilon),
                        "eta_c": np.array(self.eta_c), "B_inv": self._B_inv}
        self.integral = np.zeros(dynamics.nv)
        self._t_last: float | None = None
        self.last_s = np.zeros(dynamics.nv)
        self.nq = configuration_size(dynamics)

    def reset(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """Clear the error integral (each step starts afresh)."""
        checked_state(t, q, v, self.dynamics.nv, self.nq)
        self.integral = np.zeros(self.dynamics.nv)
        self._t_last = None

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Physical torques of eq. (13), N m.

        Raises:
            InvalidArgumentError: t, q or v not finite or of the wrong size.
            NonFiniteError: the law gave non-finite torques (a state far outside its range).
        """
        t, q, v = checked_state(t, q, v, self.dynamics.nv, self.nq)
        qd, vd, ad = desired_state(self.reference, t, self.dynamics.nv)
        inverse_dynamics = self.dynamics.inverse_dynamics
        if self.nq != self.dynamics.nv:  # continuous joints: the law in the chart around q_d
            q, qd, inverse_dynamics = chart(self.dynamics, q, qd)
        elapsed = 0.0 if self._t_last is None else t - self._t_last
        self._t_last = t
        T, self.integral = laws.sliding_mode_law(laws.NUMPY, inverse_dynamics, q, v, qd, vd, ad,
                                                   self.integral, elapsed, self._params)
        self.last_s = laws.sliding_surface(q, v, qd, vd, self.integral, self.Kp, self.Kd)
        return finite_torques(T, t)

    def symbolic_law(self) -> laws.ControlLaw:
        """This controller's law for a compiled closed loop (its gains as parameters)."""
        return laws.ControlLaw("smc", laws.sliding_mode_law, dict(self._params), self.dynamics.nv)
