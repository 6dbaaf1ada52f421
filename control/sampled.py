"""A :class:`kneewalker.control.Reference` from sampled data: smooth splines through (t, q) and, if given, v, a.

With q, v and a at every sample the reference is the piecewise quintic Hermite spline through all three (C2,
exact at the samples: a planner's output, such as a collocation grid, is tracked as planned); with q and v the
cubic Hermite spline; with q alone a quintic interpolating B-spline (C4). The desired rate and acceleration are
the spline's derivatives, so they are consistent with the desired position (a computed-torque loop on an exact
model then keeps a zero error at zero). Scipy's splines do the work.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from kneewalker.control.base import Trajectory
from kneewalker.walker.errors import InvalidArgumentError


class SampledTrajectory(Trajectory):
    """A smooth reference through samples (SI units; t in s since the first sample).

    Args:
        t: (n,) s, strictly increasing sample times (n >= 2); the reference's time 0 is ``t[0]``.
        q: (n, nv) positions at the samples; with ``model``, (n, nq) configurations of it.
        v: optional (n, nv) rates; a: optional (n, nv) accelerations (needs ``v``).
        model: the robot's ``pin.Model`` (or anything with ``difference`` and ``integrate``, such as
            :class:`kneewalker.control.PinocchioDynamics`), for a robot whose configurations are not vectors
            (continuous joints, nq != nv): the splines then run through the samples' coordinates in the tangent
            space of the first one (``difference`` from sample to sample, unwrapped), ``q(t)`` is that first
            configuration integrated by them (nq entries) and ``v``, ``a`` have nv.

    Beyond the last sample the reference holds its last position at rest (rate and acceleration 0), and before
    the first its first.

    Raises:
        InvalidArgumentError: shapes that do not match, non-finite values, or times that do not increase.

    Example:
        >>> ref = SampledTrajectory([0.0, 1.0, 2.0], [[0.0, 0.0], [0.5, -0.2], [0.0, 0.0]])  # s; two joints, rad
        >>> ref.q(1.0).round(6).tolist(), ref.q(5.0).tolist(), ref.v(5.0).tolist()  # through the samples, then held
        ([0.5, -0.2], [0.0, 0.0], [0.0, 0.0])
    """

    def __init__(self, t: np.ndarray, q: np.ndarray, v: np.ndarray | None = None, a: np.ndarray | None = None, *,
                 model: Any = None):
        t = np.asarray(t, dtype=float).reshape(-1)
        q = np.asarray(q, dtype=float)
        if q.ndim == 1:
            q = q[:, None]
        self._space = None if model is None else _Space.of(model)
        self._origin = None
        if self._space is not None:
            if q.shape[1:] != (self._space.nq,) or not np.isfinite(q).all():
                raise InvalidArgumentError(f"SampledTrajectory: q must hold finite configurations of the model's "
                                           f"{self._space.nq} entries, got shape {q.shape}")
            self._origin = q[0].copy()
            steps = [self._space.difference(q[k - 1], q[k]) for k in range(1, len(q))]
            q = np.vstack([np.zeros(self._space.nv), np.cumsum(steps, axis=0)]) if steps else q[:, :0]
        if t.size < 2 or q.shape[0] != t.size:
            raise InvalidArgumentError(f"SampledTrajectory needs at least 2 samples of t and q with as many rows as "
                                       f"t, got t of {t.size} and q of shape {q.shape}")
        arrays = {"t": t, "q": q}
        for name, value in (("v", v), ("a", a)):
            if value is not None:
                arr = np.asarray(value, dtype=float).reshape(q.shape) if np.size(value) == q.size else None
                if arr is None:
                    raise InvalidArgumentError(f"SampledTrajectory: {name} must have the shape of q {q.shape}, got "
                                               f"{np.shape(value)}")
                arrays[name] = arr
        for name, arr in arrays.items():
            if not np.isfinite(arr).all():
                raise InvalidArgumentError(f"SampledTrajectory: {name} has non-finite values")
        if np.any(np.diff(t) <= 0):
            raise InvalidArgumentError("SampledTrajectory: the times t must increase strictly")
        if a is not None and v is None:
            raise InvalidArgumentError("SampledTrajectory: accelerations a need the rates v too")
        self.t0, self.duration = float(t[0]), float(t[-1] - t[0])
        self.nv = q.shape[1]
        times = t - t[0]
        # Imported here: scipy.interpolate takes about 0.4 s to import, which every CLI command (and the study,
        # which has no sampled reference) would otherwise pay at start.
        from scipy.interpolate import BPoly, make_interp_spline

        if v is None:
            spline = make_interp_spline(times, q, k=min(5, t.size - 1))
            zero = np.zeros(self.nv)
            self._q, self._v = spline, spline.derivative(1)
            # Two samples make a straight line: its acceleration is 0.
            self._a = spline.derivative(2) if spline.k >= 2 else (lambda _t: zero)
        else:
            derivatives = [arrays["q"], arrays["v"]] + ([arrays["a"]] if a is not None else [])
            stacked = np.stack(derivatives, axis=1)  # (n, orders, nv)
            spline = BPoly.from_derivatives(times, stacked)
            self._q, self._v, self._a = spline, spline.derivative(1), spline.derivative(2)

    def _clamp(self, t: float) -> float:
        return min(max(float(t), 0.0), self.duration)

    @property
    def nq(self) -> int:
        """Entries of a configuration (nv unless the reference runs on a model with continuous joints)."""
        return self.nv if self._space is None else self._space.nq

    def q(self, t: float) -> np.ndarray:
        """Desired position (nv,; nq on a model's configurations) at t s since the first sample."""
        x = np.asarray(self._q(self._clamp(t)), dtype=float).reshape(self.nv)
        return x if self._space is None else self._space.integrate(self._origin, x)

    def v(self, t: float) -> np.ndarray:
        """Desired rate (nv,) at t s (0 outside the samples' span)."""
        inside = 0.0 <= t <= self.duration
        return np.asarray(self._v(self._clamp(t)), dtype=float).reshape(self.nv) if inside else np.zeros(self.nv)

    def a(self, t: float) -> np.ndarray:
        """Desired acceleration (nv,) at t s (0 outside the samples' span)."""
        inside = 0.0 <= t <= self.duration
        return np.asarray(self._a(self._clamp(t)), dtype=float).reshape(self.nv) if inside else np.zeros(self.nv)


@dataclass(frozen=True)
class _Space:
    """A model's configuration space: its sizes and the moves between configurations and tangent vectors."""

    nq: int
    nv: int
    difference: Any
    integrate: Any

    @classmethod
    def of(cls, model: Any) -> _Space:
        if hasattr(model, "difference") and hasattr(model, "integrate") and hasattr(model, "nq"):
            return cls(int(model.nq), int(model.nv), model.difference, model.integrate)
        import pinocchio as pin

        if isinstance(model, pin.Model):
            return cls(model.nq, model.nv, lambda a, b: pin.difference(model, a, b),
                       lambda q, dv: pin.integrate(model, q, dv))
        raise InvalidArgumentError(f"SampledTrajectory: model must be a pinocchio.Model or have nq, difference and "
                                   f"integrate, got {type(model).__name__}")


def swing_reference(model: Any, amplitude: float = 0.2, duration: float = 1.0, samples: int = 11
                    ) -> SampledTrajectory:
    """A reference to try a controller on: every joint of ``model`` (a fixed-base ``pin.Model``) swings by
    ``amplitude`` (rad, or m for a prismatic joint) about the middle of its position range, ``sin(pi t / duration)``
    sampled at ``samples`` times over ``duration`` s.

    Example:
        >>> from kneewalker.control import load_robot
        >>> reference = swing_reference(load_robot("z1"))
        >>> reference.duration, reference.q(0.5).shape
        (1.0, (7,))

    Raises:
        InvalidArgumentError: a joint without finite position limits, or a non-positive amplitude, duration or
            sample count below 4.
    """
    low, high = np.asarray(model.lowerPositionLimit, float), np.asarray(model.upperPositionLimit, float)
    if low.shape != (model.nv,) or not (np.isfinite(low).all() and np.isfinite(high).all()):
        raise InvalidArgumentError("swing_reference needs finite position limits for every joint of the model")
    if not (amplitude > 0 and duration > 0) or isinstance(samples, bool) or not isinstance(samples, int) \
            or samples < 4:
        raise InvalidArgumentError(f"amplitude and duration must be > 0 and samples an integer >= 4, got "
                                   f"{amplitude!r}, {duration!r}, {samples!r}")
    t = np.linspace(0.0, duration, samples)
    return SampledTrajectory(t, 0.5 * (low + high) + amplitude * np.sin(np.pi * t / duration)[:, None])
