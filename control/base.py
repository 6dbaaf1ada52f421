"""The controller and model interfaces shared by every controller.

A controller is anything with ``reset(t, q, v)`` and ``torque(t, q, v)``
returning physical joint torques. Model-based controllers see the robot only
through a :class:`DynamicsModel` (their own estimate, never the plant) and
follow a :class:`Reference`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Protocol, runtime_checkable

import numpy as np

from kneewalker.walker.errors import InvalidArgumentError, NonFiniteError


@runtime_checkable
class DynamicsModel(Protocol):
    """What a model-based controller needs to know about a robot.

    Attributes:
        nv: number of generalized coordinates.
        actuation: (nv, nu) matrix B, generalized force = B T for physical torques T.

    Example:
        The biped's model and :class:`kneewalker.control.PinocchioDynamics` (any fixed-base robot) both are one:

        >>> import numpy as np
        >>> from kneewalker.walker import Biped
        >>> dynamics = Biped.default().dynamics_model()
        >>> isinstance(dynamics, DynamicsModel), dynamics.nv
        (True, 4)
        >>> M, C, G = dynamics.terms(np.zeros(4), np.zeros(4))
        >>> bool(np.allclose(dynamics.inverse_dynamics(np.zeros(4), np.zeros(4), np.zeros(4)), G))
        True
    """

    nv: int
    actuation: np.ndarray

    def terms(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M, C, G) with M qdd + C v + G = B T, in the controller's coordinates (SI units)."""

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """M(q) a + C(q, v) v + G(q), the same generalized force as from :meth:`terms` (one RNEA)."""


@runtime_checkable
class Reference(Protocol):
    """A desired trajectory in the controller's coordinates (SI units), t in s.

    ``q``, ``v``, ``a`` give the (nv,) position, rate and acceleration;
    ``desired`` all three stacked (3 nv,) in one evaluation, the controllers'
    hot path; ``start_state`` the (q, v) a run starts from. :class:`Trajectory`
    derives the last two from the first three.

    Example:
        A gait is one; so is any :class:`Trajectory`:

        >>> from kneewalker.control import SampledTrajectory
        >>> reference = SampledTrajectory([0.0, 1.0], [[0.0], [1.0]])
        >>> isinstance(reference, Reference), reference.desired(1.0).shape  # (q, v, a) stacked
        (True, (3,))
    """

    def q(self, t: float) -> np.ndarray:
        """Desired position (nv,) at t s."""

    def v(self, t: float) -> np.ndarray:
        """Desired rate (nv,) at t s."""

    def a(self, t: float) -> np.ndarray:
        """Desired acceleration (nv,) at t s."""

    def desired(self, t: float) -> np.ndarray:
        """(3 nv,) = q, v, a at t s."""

    def start_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) at t = 0."""


class Trajectory(ABC):
    """Base of a :class:`Reference` given by its ``q``, ``v`` and ``a``.

    Example:
        >>> import numpy as np
        >>> class Sine(Trajectory):  # q = sin t on one joint
        ...     def q(self, t):
        ...         return np.array([np.sin(t)])
        ...     def v(self, t):
        ...         return np.array([np.cos(t)])
        ...     def a(self, t):
        ...         return np.array([-np.sin(t)])
        >>> Sine().desired(0.0).tolist(), [x.tolist() for x in Sine().start_state()]
        ([0.0, 1.0, -0.0], [[0.0], [1.0]])
    """

    @abstractmethod
    def q(self, t: float) -> np.ndarray:
        """Desired position (nv,) at t s."""

    @abstractmethod
    def v(self, t: float) -> np.ndarray:
        """Desired rate (nv,) at t s."""

    @abstractmethod
    def a(self, t: float) -> np.ndarray:
        """Desired acceleration (nv,) at t s."""

    def desired(self, t: float) -> np.ndarray:
        """(3 nv,) = q, v, a at t s."""
        return np.concatenate((self.q(t), self.v(t), self.a(t)))

    def start_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) at t = 0."""
        return self.q(0.0), self.v(0.0)


def desired_state(reference: Reference, t: float, nv: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q_d, v_d, a_d at t s, from one ``desired(t)`` evaluation; ``nv``: the rates' size, when the configuration has
    more entries (continuous joints: q_d has nq, v_d and a_d nv); default a third each.

    Example:
        >>> from kneewalker.control import SampledTrajectory
        >>> reference = SampledTrajectory([0.0, 1.0], [[0.0], [1.0]], [[1.0], [1.0]])  # a ramp, 1 rad/s
        >>> [abs(x).round(6).tolist() for x in desired_state(reference, 0.5)]  # |q_d|, |v_d|, |a_d|
        [[0.5], [1.0], [0.0]]
    """
    x = reference.desired(t)
    n = x.shape[0] // 3 if nv is None else nv
    k = x.shape[0] - 2 * n
    return x[:k], x[k:k + n], x[k + n:]


def desired_states(reference: Reference, times: np.ndarray, nv: int | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q_d, v_d, a_d at each of ``times`` (s): (n, nq), (n, nv), (n, nv) arrays, as :func:`desired_state` row by
    row; one call for a reference with ``desired_at(times)`` (a gait), else one ``desired(t)`` each.

    Example:
        >>> from kneewalker.control import SampledTrajectory
        >>> reference = SampledTrajectory([0.0, 1.0], [[0.0], [1.0]], [[1.0], [1.0]])  # a ramp, 1 rad/s
        >>> q, v, a = desired_states(reference, [0.0, 0.5, 1.0])
        >>> q.round(6).ravel().tolist(), q.shape, v.shape
        ([0.0, 0.5, 1.0], (3, 1), (3, 1))
    """
    times = np.asarray(times, dtype=float).reshape(-1)
    many = getattr(reference, "desired_at", None)
    x = many(times) if many is not None else np.array([reference.desired(float(t)) for t in times])
    n = x.shape[1] // 3 if nv is None else nv
    k = x.shape[1] - 2 * n
    return x[:, :k], x[:, k:k + n], x[:, k + n:]


def configuration_size(dynamics: object) -> int:
    """nq of a dynamics model: its ``nq`` if it has one (a model with continuous joints), else its ``nv``."""
    return int(getattr(dynamics, "nq", dynamics.nv))


def chart(dynamics, q: np.ndarray, qd: np.ndarray):
    """A law's arguments in the chart of a model whose configurations are not vectors (continuous joints).

    Returns ``(e, 0, inverse_dynamics)``: the error ``e = difference(q_d, q)`` (nv,) as the chart's position, the
    desired position at the chart's origin, and the model's inverse dynamics of a chart position
    (``integrate(q_d, e)``), so that a law written with ``q - q_d`` works unchanged.
    """
    error = dynamics.difference(qd, q)

    def inverse_dynamics(position, v, a):
        return dynamics.inverse_dynamics(dynamics.integrate(qd, position), v, a)

    return error, np.zeros_like(error), inverse_dynamics


class Controller(ABC):
    """Base of all controllers: ``reset`` at the start of a run (or step), then ``torque`` each period.

    Attributes:
        reference: the trajectory tracked (None for a controller that tracks none).

    Example:
        A controller is ``reset`` plus ``torque``; a PD law holding zero, on any fixed-base robot:

        >>> import numpy as np
        >>> class HoldZero(Controller):
        ...     def reset(self, t, q, v):
        ...         pass
        ...     def torque(self, t, q, v):
        ...         return -100.0 * np.asarray(q) - 20.0 * np.asarray(v)  # N m
        >>> HoldZero().torque(0.0, np.array([0.1, -0.2]), np.zeros(2)).tolist()
        [-10.0, 20.0]
    """

    reference: Reference | None = None

    @abstractmethod
    def reset(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """Clear internal state at time t (s) from state (q, v)."""

    @abstractmethod
    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Physical joint torques (N m, or N for prismatic joints) at time t for state (q, v)."""


#: rad/s, the largest natural frequency a controller accepts (beyond it Kp = omega^2 loses all meaning).
MAX_OMEGA_N = 1.0e4


def pd_gains(omega_n: float, nv: int) -> tuple[np.ndarray, np.ndarray]:
    """Critically damped gains: Kd = 2 omega_n, Kp = omega_n^2 (paper eq. 11), per joint.

    Example:
        >>> Kd, Kp = pd_gains(40.0, 2)  # rad/s, two joints
        >>> Kd.tolist(), Kp.tolist()
        ([80.0, 80.0], [1600.0, 1600.0])
    """
    if isinstance(omega_n, bool) or not isinstance(omega_n, int | float | np.floating | np.integer) \
            or not 0 < omega_n <= MAX_OMEGA_N:
        raise InvalidArgumentError(f"omega_n must be a number in (0, {MAX_OMEGA_N:g}] rad/s, got {omega_n!r}")
    return np.full(nv, 2.0 * omega_n), np.full(nv, float(omega_n) ** 2)


def checked_state(t: object, q: object, v: object, nv: int, nq: int | None = None
                  ) -> tuple[float, np.ndarray, np.ndarray]:
    """A controller call's arguments as (finite t in s, finite q of nq entries (default nv) and v of nv), or
    InvalidArgumentError."""
    if isinstance(t, bool) or not isinstance(t, int | float | np.floating | np.integer) or not np.isfinite(t):
        raise InvalidArgumentError(f"t must be a finite time in s, got {t!r}")
    out = []
    for name, value, size in (("q", q, nv if nq is None else nq), ("v", v, nv)):
        if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (size,):
            arr = value  # the hot path: already a float vector
        else:
            try:
                arr = np.asarray(value, dtype=float).reshape(-1)
            except (TypeError, ValueError) as exc:
                raise InvalidArgumentError(f"{name} must be a vector of {size} numbers, got {value!r}") from exc
        if arr.shape != (size,) or not np.isfinite(arr).all():
            raise InvalidArgumentError(f"{name} must be {size} finite numbers, got {np.asarray(value).tolist()}")
        out.append(arr)
    return float(t), out[0], out[1]


def finite_torques(T: np.ndarray, t: float) -> np.ndarray:
    """``T`` if finite; NonFiniteError otherwise (finite inputs must not give NaN or inf torques)."""
    if not np.isfinite(T).all():
        raise NonFiniteError(f"the control law gave non-finite torques {T.tolist()} at t = {t} s from a finite "
                             "state: the state is far outside the controller's range")
    return T


def reference_span(reference: object) -> float | None:
    """s, how long a reference lasts (its ``duration``, or a gait's ``step_time``), or None if it does not say."""
    for name in ("duration", "step_time"):
        value = getattr(reference, name, None)
        if isinstance(value, int | float) and np.isfinite(value) and value > 0:
            return float(value)
    return None


def check_model_and_reference(dynamics: object, reference: object, controller: str,
                              square_actuation: bool = True) -> None:
    """Every argument a model-based controller is built from, checked at construction (InvalidArgumentError).

    The model must offer ``nv``, ``actuation`` (nv x nu), ``terms`` and ``inverse_dynamics``; the reference
    ``q``, ``v``, ``a``, ``desired`` of nv entries each. With ``square_actuation``, B must be square and
    invertible: every coordinate actuated (an underactuated robot needs :class:`kneewalker.control.TorqueQP` or
    :class:`kneewalker.control.HybridZeroDynamics`).
    """
    missing = [name for name in ("nv", "actuation", "terms", "inverse_dynamics") if not hasattr(dynamics, name)]
    if missing:
        raise InvalidArgumentError(f"{controller}: the dynamics model has no {', '.join(missing)} (see "
                                   "kneewalker.control.DynamicsModel; PinocchioDynamics wraps a Pinocchio model)")
    nv = dynamics.nv
    if isinstance(nv, bool) or not isinstance(nv, int | np.integer) or nv < 1:
        raise InvalidArgumentError(f"{controller}: the dynamics model's nv must be a positive whole number, "
                                   f"got {nv!r}")
    B = np.asarray(dynamics.actuation, dtype=float)
    if B.ndim != 2 or B.shape[0] != nv or not np.isfinite(B).all():
        raise InvalidArgumentError(f"{controller}: the actuation matrix B must be {nv} x nu and finite, got shape "
                                   f"{B.shape}")
    if square_actuation and (B.shape[0] != B.shape[1] or np.linalg.matrix_rank(B) < nv):
        raise InvalidArgumentError(
            f"{controller}: the actuation matrix B is {B.shape[0]} x {B.shape[1]} of rank "
            f"{np.linalg.matrix_rank(B)}: computed torque and sliding mode need every coordinate actuated (B square "
            "and invertible); for an underactuated robot use TorqueQP (the torques closest to the computed-torque "
            "acceleration) or HybridZeroDynamics")
    missing = [name for name in ("q", "v", "a", "desired", "start_state") if not hasattr(reference, name)]
    if missing:
        raise InvalidArgumentError(f"{controller}: the reference has no {', '.join(missing)} (see "
                                   "kneewalker.control.Reference, or SampledTrajectory for sampled data)")
    try:
        sizes = {name: np.asarray(getattr(reference, name)(0.0), dtype=float).shape for name in ("q", "v", "a")}
    except (TypeError, ValueError) as exc:
        raise InvalidArgumentError(f"{controller}: the reference cannot be evaluated at t = 0 ({exc})") from exc
    nq = configuration_size(dynamics)
    expected = {"q": (nq,), "v": (nv,), "a": (nv,)}
    wrong = {name: shape for name, shape in sizes.items() if shape != expected[name]}
    if wrong:
        shapes = ", ".join(f"{k} of shape {v}" for k, v in wrong.items())
        sizes_text = f"{nv} coordinates" if nq == nv else f"{nq} configuration entries and {nv} rates"
        hint = " (a model with continuous joints takes a reference in its configuration space: SampledTrajectory's " \
            "model=)" if nq != nv else ""
        raise InvalidArgumentError(f"{controller}: the reference gives {shapes} at t = 0, the model has "
                                   f"{sizes_text}{hint}")
