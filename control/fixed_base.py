"""A small closed-loop simulator for fixed-base Pinocchio robots: RK4 on ABA, torques held per control period.

For trying the controllers on a robot of your own: any :class:`kneewalker.control.Controller` (``reset`` and
``torque``) drives a ``pin.Model`` (the plant, which may differ from the controller's model), with optional
torque limits (the torques are clipped, never the generalized forces). The walker has its own hybrid simulator
(:class:`kneewalker.walker.Simulator`); this one has no contacts or impacts.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from kneewalker.control.pinocchio_dynamics import joint_of, load_model, require_fixed_base
from kneewalker.walker.errors import ChatterWarning, InvalidArgumentError, LimitWarning, NonFiniteError
from kneewalker.walker.tracking import TrackingMetrics
from kneewalker.walker.validate import positive, positive_int, start_state


@dataclass(frozen=True)
class LimitExcess:
    """A joint that left its URDF range during a run.

    Attributes:
        joint: the joint's name.
        kind: "position" or "velocity".
        value: the worst value reached (rad, m, rad/s or m/s); limit: the bound it passed.
        time: s, when.
    """

    joint: str
    kind: str
    value: float
    limit: float
    time: float


@dataclass(frozen=True)
class FixedBaseResult:
    """A closed-loop run, sampled at the control rate (SI units).

    Arrays (n samples): ``t`` (s), ``q``, ``v`` (the plant's configurations and rates), ``T`` the applied torques,
    ``q_desired`` (the reference at each sample), ``error`` (n, nv) the tracking error in the model's tangent
    space (``difference(q_desired, q)``: ``q - q_desired`` unless a joint is continuous). ``failure`` is None, or
    why the run stopped (a non-finite torque or state), at ``t[-1]``. ``saturated_samples`` counts the samples
    where a torque sat on a bound (the simulator's clip or the controller's own limits), ``limit_excesses`` the
    joints that left their URDF position or velocity range.

    Example:
        >>> from kneewalker.control import (ComputedTorque, FixedBaseSimulator, PinocchioDynamics, load_robot,
        ...                                 swing_reference)
        >>> arm = load_robot("z1")
        >>> run = FixedBaseSimulator(arm, ComputedTorque(PinocchioDynamics(arm), swing_reference(arm))).run(0.2)
        >>> isinstance(run, FixedBaseResult), run.error.shape == run.v.shape, bool(run.max_abs_error.max() < 1e-3)
        (True, True, True)
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    T: np.ndarray
    q_desired: np.ndarray
    failure: str | None
    wall_time: float
    saturated_samples: int
    error: np.ndarray
    limit_excesses: tuple[LimitExcess, ...] = ()

    @property
    def max_abs_error(self) -> np.ndarray:
        """Largest |error| per joint (rad, m)."""
        return np.abs(self.error).max(axis=0)

    @property
    def rms_error(self) -> np.ndarray:
        """RMS of the error per joint (rad, m)."""
        return np.sqrt((self.error**2).mean(axis=0))

    @property
    def max_abs_torque(self) -> np.ndarray:
        """Largest |T| per joint (N m, N)."""
        return np.abs(self.T).max(axis=0)

    @property
    def chatter(self) -> np.ndarray:
        """Torque total variation per second, per joint (N m/s)."""
        duration = float(self.t[-1] - self.t[0]) if len(self.t) > 1 else 0.0
        return np.abs(np.diff(self.T, axis=0)).sum(axis=0) / duration if duration > 0 else np.zeros(self.T.shape[1])

    def metrics(self) -> TrackingMetrics:
        """The run's summary figures, the same record a walk's metrics extend (:class:`TrackingMetrics`)."""
        duration = float(self.t[-1] - self.t[0]) if len(self.t) > 1 else 0.0
        return TrackingMetrics(tuple(self.max_abs_error.tolist()), tuple(self.rms_error.tolist()),
                               tuple(self.max_abs_torque.tolist()), tuple(self.chatter.tolist()), self.wall_time,
                               duration / self.wall_time if self.wall_time > 0 else float("inf"))


def limit_excesses(model: pin.Model, t: np.ndarray, q: np.ndarray, v: np.ndarray) -> tuple[LimitExcess, ...]:
    """The joints of ``model`` whose samples (t s, q, v) leave the URDF's position or velocity range, at their worst.

    A position range counts where it is finite and not empty (a continuous joint's is neither), a velocity limit
    where it is positive.
    """
    out = []
    lower, upper, speed = model.lowerPositionLimit, model.upperPositionLimit, model.velocityLimit
    for j in range(1, model.njoints):
        if model.nqs[j] != 1 or model.nvs[j] != 1 or not len(t):
            continue
        iq, iv = model.idx_qs[j], model.idx_vs[j]
        lo, hi = float(lower[iq]), float(upper[iq])
        if np.isfinite(lo) and np.isfinite(hi) and lo < hi:
            below, above = lo - q[:, iq], q[:, iq] - hi
            worst = np.maximum(below, above)
            k = int(np.argmax(worst))
            if worst[k] > 1e-9:
                out.append(LimitExcess(joint_of(model, iv), "position", float(q[k, iq]), hi if above[k] > 0 else lo,
                                       float(t[k])))
        if speed[iv] > 0:
            k = int(np.argmax(np.abs(v[:, iv])))
            if abs(v[k, iv]) > speed[iv] * (1 + 1e-9):
                out.append(LimitExcess(joint_of(model, iv), "velocity", float(v[k, iv]), float(speed[iv]),
                                       float(t[k])))
    return tuple(out)


#: A joint chatters when more than this share of its torque increments reverse the one before (counting the
#: increments above 1e-6 of its peak torque): a smooth command turns a few times per motion, chatter every period.
CHATTER_SHARE = 0.5


def chattering(T: np.ndarray) -> np.ndarray:
    """(nu,) whether each joint's torque samples ``T`` (n, nu) chatter (see :data:`CHATTER_SHARE`)."""
    T = np.asarray(T, dtype=float)
    if T.ndim != 2 or len(T) < 4:
        return np.zeros(T.shape[-1] if T.ndim == 2 else 0, bool)
    steps = np.diff(T, axis=0)
    significant = np.abs(steps) > 1e-6 * np.abs(T).max(axis=0) + 1e-12
    pairs = significant[1:] & significant[:-1]
    reversed_ = pairs & (np.sign(steps[1:]) != np.sign(steps[:-1]))
    with np.errstate(invalid="ignore", divide="ignore"):
        share = reversed_.sum(axis=0) / np.maximum(pairs.sum(axis=0), 1)
    return (share > CHATTER_SHARE) & (pairs.sum(axis=0) >= 3)


class FixedBaseSimulator:
    """Closed loop of a controller and a fixed-base Pinocchio plant.

    Args:
        plant: the simulated ``pin.Model`` (fixed base, one coordinate per joint).
        controller: ``reset(t, q, v)`` and ``torque(t, q, v)`` -> torques (nu,).
        actuation: (nv, nu) B, generalized force = B T; default the controller's model's, else the identity.
        torque_limits: (nu,) bounds on |T| (inf: none); None = unlimited.
        control_rate: Hz; the torque is held over each period.
        substeps: RK4 steps per period.

    Example:
        >>> from kneewalker.control import FixedBaseSimulator, PinocchioDynamics, load_robot, swing_reference
        >>> arm = load_robot("z1")  # example-robot-data's Unitree Z1 arm
        >>> reference = swing_reference(arm)  # each joint swings 0.2 rad about the middle of its range, 1 s
        >>> from kneewalker.control import ComputedTorque
        >>> run = FixedBaseSimulator(arm, ComputedTorque(PinocchioDynamics(arm), reference)).run(0.5)
        >>> run.q.shape, run.failure  # 1 kHz samples of the 7 joints (rad), no failure
        ((501, 7), None)
    """

    def __init__(self, plant: pin.Model, controller, *, actuation: np.ndarray | None = None,
                 torque_limits: np.ndarray | None = None, control_rate: float = 1000.0, substeps: int = 4):
        plant = load_model(plant)
        require_fixed_base(plant)
        self.plant, self.data = plant, plant.createData()
        self.controller = controller
        model = getattr(controller, "dynamics", None)
        model_nv = getattr(model, "nv", None)
        if isinstance(model_nv, int) and model_nv != plant.nv:
            raise InvalidArgumentError(
                f"the controller's model has {model_nv} coordinates and the plant '{plant.name}' {plant.nv}: a "
                "controller and a plant of different robots (build both from the same URDF, the plant perturbed "
                "with kneewalker.control.scaled_inertias)")
        if actuation is None:
            actuation = getattr(model, "actuation", None)
        B = np.eye(plant.nv) if actuation is None else np.asarray(actuation, dtype=float)
        if B.ndim != 2 or B.shape[0] != plant.nv:
            raise InvalidArgumentError(f"actuation must be {plant.nv} x nu (the plant '{plant.name}' has {plant.nv} "
                                       f"coordinates), got shape {B.shape}")
        self.B = B
        nu = B.shape[1]
        limits = np.full(nu, np.inf) if torque_limits is None else np.asarray(torque_limits, float).reshape(-1)
        if limits.shape != (nu,) or np.any(~(limits >= 0)):
            raise InvalidArgumentError(f"torque_limits must be {nu} numbers >= 0, got {torque_limits!r}")
        self.torque_limits = limits
        own = getattr(controller, "torque_limits", None)
        #: The bounds in effect: the simulator's clip and the controller's own limits (a QP's), whichever is lower.
        self.bounds = np.minimum(limits, np.asarray(own, float)) if own is not None and np.shape(own) == (nu,) \
            else limits
        self.control_rate = positive("control_rate (Hz)", control_rate)
        self.substeps = positive_int("substeps", substeps)
        self._manifold = plant.nq != plant.nv

    def _moved(self, q: np.ndarray):
        """``dq -> q`` moved by dq: ``pin.integrate`` with continuous joints, else the sum."""
        if self._manifold:
            return lambda dq: pin.integrate(self.plant, q, dq)
        return q.__add__

    def _rk4(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        """One classical RK4 step on ABA; with continuous joints the positions move by ``pin.integrate``."""
        model, data = self.plant, self.data

        def f(q_, v_):
            return v_, pin.aba(model, data, q_, v_, tau)

        moved = self._moved(q)
        k1q, k1v = f(q, v)
        k2q, k2v = f(moved(0.5 * h * k1q), v + 0.5 * h * k1v)
        k3q, k3v = f(moved(0.5 * h * k2q), v + 0.5 * h * k2v)
        k4q, k4v = f(moved(h * k3q), v + h * k3v)
        return (moved(h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)), v + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v))

    def run(self, duration: float, q0: np.ndarray | None = None, v0: np.ndarray | None = None) -> FixedBaseResult:
        """Simulate ``duration`` s from (q0, v0) (default: the controller's reference's start state)."""
        duration = positive("duration (s)", duration)
        reference = getattr(self.controller, "reference", None)
        q0, v0 = start_state(reference, q0, v0)
        nq, nv = self.plant.nq, self.plant.nv
        q, v = (np.asarray(x, dtype=float).reshape(-1).copy() for x in (q0, v0))
        if q.shape != (nq,) or v.shape != (nv,) or not (np.isfinite(q).all() and np.isfinite(v).all()):
            raise InvalidArgumentError(f"q0 must be {nq} and v0 {nv} finite numbers (the plant '{self.plant.name}'), "
                                       f"got {q.size} and {v.size}")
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
            held = np.isfinite(self.bounds) & (np.abs(T) >= self.bounds * (1.0 - 1e-9))
            saturated += int(not np.array_equal(T, T_cmd) or bool(held.any()))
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
        qs_, qds_ = np.array(qs), np.array(qds)
        if self._manifold:
            error = np.array([pin.difference(self.plant, d, x) for d, x in zip(qds_, qs_, strict=True)])
        else:
            error = qs_ - qds_
        excesses = limit_excesses(self.plant, np.array(ts), qs_, np.array(vs))
        result = FixedBaseResult(np.array(ts), qs_, np.array(vs), np.array(Ts), qds_, failure,
                                 time.perf_counter() - wall, saturated, error, excesses)
        for excess in excesses:
            warnings.warn(LimitWarning(f"joint '{excess.joint}' of '{self.plant.name}' reached {excess.value:.4g} at "
                                       f"t = {excess.time:.3f} s, beyond its {excess.kind} limit {excess.limit:.4g}"),
                          stacklevel=2)
        noisy = np.flatnonzero(chattering(result.T))
        if noisy.size:
            rates = ", ".join(f"{result.chatter[j]:.3g}" for j in noisy)
            warnings.warn(ChatterWarning(
                f"{type(self.controller).__name__}'s torque chatters on joint(s) {', '.join(map(str, noisy))} "
                f"(their increments reverse period after period; torque rate {rates} N m/s): for a sliding mode, a "
                "wider boundary layer or a smaller eta_c (its defaults scale both to the robot and the rate)"),
                stacklevel=2)
        return result
