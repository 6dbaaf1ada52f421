"""A small closed-loop simulator for fixed-base Pinocchio robots: RK4 on ABA, torques held per control period.

For trying the controllers on a robot of your own: any :class:`kneewalker.control.Controller` (``reset`` and
``torque``) drives a ``pin.Model`` (the plant, which may differ from the controller's model), with optional
torque limits (the torques are clipped, never the generalized forces). The walker has its own hybrid simulator
(:class:`kneewalker.walker.Simulator`); this one has no contacts or impacts.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from kneewalker.control.pinocchio_dynamics import require_fixed_base
from kneewalker.walker.errors import InvalidArgumentError, NonFiniteError
from kneewalker.walker.validate import positive, positive_int, start_state


@dataclass(frozen=True)
class FixedBaseResult:
    """A closed-loop run, sampled at the control rate (SI units).

    Arrays (n samples): ``t`` (s), ``q``, ``v`` (the plant's coordinates and rates), ``T`` the applied torques,
    ``q_desired`` (the reference at each sample). ``failure`` is None, or why the run stopped (a non-finite
    torque or state), at ``t[-1]``.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    T: np.ndarray
    q_desired: np.ndarray
    failure: str | None
    wall_time: float
    saturated_samples: int

    @property
    def error(self) -> np.ndarray:
        """Tracking error q - q_desired, (n, nv)."""
        return self.q - self.q_desired

    @property
    def max_abs_error(self) -> np.ndarray:
        """Largest |error| per joint."""
        return np.abs(self.error).max(axis=0)

    @property
    def rms_error(self) -> np.ndarray:
        return np.sqrt((self.error**2).mean(axis=0))

    @property
    def max_abs_torque(self) -> np.ndarray:
        return np.abs(self.T).max(axis=0)

    @property
    def chatter(self) -> np.ndarray:
        """Torque total variation per second, per joint."""
        duration = float(self.t[-1] - self.t[0]) if len(self.t) > 1 else 0.0
        return np.abs(np.diff(self.T, axis=0)).sum(axis=0) / duration if duration > 0 else np.zeros(self.T.shape[1])


class FixedBaseSimulator:
    """Closed loop of a controller and a fixed-base Pinocchio plant.

    Args:
        plant: the simulated ``pin.Model`` (fixed base, one coordinate per joint).
        controller: ``reset(t, q, v)`` and ``torque(t, q, v)`` -> torques (nu,).
        actuation: (nv, nu) B, generalized force = B T; default the controller's model's, else the identity.
        torque_limits: (nu,) bounds on |T| (inf: none); None = unlimited.
        control_rate: Hz; the torque is held over each period.
        substeps: RK4 steps per period.
    """

    def __init__(self, plant: pin.Model, controller, *, actuation: np.ndarray | None = None,
                 torque_limits: np.ndarray | None = None, control_rate: float = 1000.0, substeps: int = 4):
        require_fixed_base(plant)
        self.plant, self.data = plant, plant.createData()
        self.controller = controller
        if actuation is None:
            actuation = getattr(getattr(controller, "dynamics", None), "actuation", None)
        B = np.eye(plant.nv) if actuation is None else np.asarray(actuation, dtype=float)
        if B.ndim != 2 or B.shape[0] != plant.nv:
            raise InvalidArgumentError(f"actuation must be {plant.nv} x nu, got shape {B.shape}")
        self.B = B
        nu = B.shape[1]
        limits = np.full(nu, np.inf) if torque_limits is None else np.asarray(torque_limits, float).reshape(-1)
        if limits.shape != (nu,) or np.any(~(limits >= 0)):
            raise InvalidArgumentError(f"torque_limits must be {nu} numbers >= 0, got {torque_limits!r}")
        self.torque_limits = limits
        self.control_rate = positive("control_rate (Hz)", control_rate)
        self.substeps = positive_int("substeps", substeps)

    def _rk4(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        model, data = self.plant, self.data

        def f(q_, v_):
            return v_, pin.aba(model, data, q_, v_, tau)

        k1q, k1v = f(q, v)
        k2q, k2v = f(q + 0.5 * h * k1q, v + 0.5 * h * k1v)
        k3q, k3v = f(q + 0.5 * h * k2q, v + 0.5 * h * k2v)
        k4q, k4v = f(q + h * k3q, v + h * k3v)
        return (q + h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q), v + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v))

    def run(self, duration: float, q0: np.ndarray | None = None, v0: np.ndarray | None = None) -> FixedBaseResult:
        """Simulate ``duration`` s from (q0, v0) (default: the controller's reference's start state)."""
        duration = positive("duration (s)", duration)
        reference = getattr(self.controller, "reference", None)
        q0, v0 = start_state(reference, q0, v0)
        nv = self.plant.nv
        q, v = (np.asarray(x, dtype=float).reshape(-1).copy() for x in (q0, v0))
        if q.shape != (nv,) or v.shape != (nv,) or not (np.isfinite(q).all() and np.isfinite(v).all()):
            raise InvalidArgumentError(f"q0 and v0 must be {nv} finite numbers each")
        dt = 1.0 / self.control_rate
        periods = int(math.ceil(duration * self.control_rate - 1e-9))
        ts, qs, vs, Ts, qds = [], [], [], [], []
        failure, saturated = None, 0
        wall = time.perf_counter()
        self.controller.reset(0.0, q, v)
        for k in range(periods + 1):
            t = k * dt
            try:
                T_cmd = np.asarray(self.controller.torque(t, q, v), dtype=float).reshape(-1)
            except NonFiniteError as exc:
                failure = f"non-finite torque at t = {t:.4f} s ({exc})"
                break
            T = np.clip(T_cmd, -self.torque_limits, self.torque_limits)
            saturated += int(not np.array_equal(T, T_cmd))
            ts.append(t)
            qs.append(q.copy())
            vs.append(v.copy())
            Ts.append(T)
            qds.append(reference.q(t) if reference is not None else q.copy())
            if k == periods:
                break
            tau = self.B @ T
            for _ in range(self.substeps):
                q, v = self._rk4(q, v, tau, dt / self.substeps)
            if not (np.isfinite(q).all() and np.isfinite(v).all()):
                failure = f"non-finite state at t = {t + dt:.4f} s"
                break
        return FixedBaseResult(np.array(ts), np.array(qs), np.array(vs), np.array(Ts), np.array(qds), failure,
                               time.perf_counter() - wall, saturated)
