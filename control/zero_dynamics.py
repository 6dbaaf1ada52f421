"""The hybrid zero dynamics of virtual constraints: the walk that remains where y = 0, and its stability.

On the zero-dynamics manifold of :class:`VirtualConstraints` the configuration
is a function of the phase, ``q = q(s)``, so ``v = q'(s) s_dot`` and
``a = q'(s) s_ddot + q''(s) s_dot^2``. The passive joints' torque is zero, so
the generalized force ``M a + C v + G`` has no component along ``w``, the
direction no actuator reaches (``w' B S = 0``):

    m(s) s_ddot + k(s) s_dot^2 + g(s) = 0,
    m = w' M q',   k = w' (M q'' + C(q, q') q'),   g = w' G.

With ``zeta = s_dot^2 / 2`` this is linear in zeta along s,
``dzeta/ds = -(2 k zeta + g) / m``, so the flow from the step's start (s = 0)
to its end (s = 1) is affine: ``zeta_end = a zeta_start + b``. On the manifold
the step ends at the same configuration q(1) whatever the speed, and the
impact map is linear in the velocity, so the impact scales the phase rate by
a fixed ratio ``delta = s_dot_plus / s_dot_minus``. The restricted Poincaré
map from one step's start to the next is therefore

    zeta_next = delta^2 (a zeta + b),

with its fixed point ``zeta* = delta^2 b / (1 - delta^2 a)`` and multiplier
``delta^2 a``: the orbit is stable when it lies below 1 (Westervelt, Grizzle
and Koditschek, IEEE TAC 2003, in these coordinates).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from kneewalker.control.base import DynamicsModel
from kneewalker.control.hybrid_zero_dynamics import actuated_selection
from kneewalker.walker.errors import InvalidArgumentError
from kneewalker.walker.virtual_constraints import VirtualConstraints

#: RK4 steps in s over one step (the ODE is smooth; 400 steps put its error far below the gait's).
PHASE_STEPS = 400

#: ``impact(q_minus, v_minus) -> (q_plus, v_plus)``: the impact map with the legs relabeled (the model's coordinates).
ImpactMap = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class ZeroDynamicsOrbit:
    """The periodic orbit of the hybrid zero dynamics and its restricted Poincaré map.

    Attributes:
        multiplier: d zeta_next / d zeta at the fixed point (the restricted map's Floquet multiplier);
            below 1 the orbit is stable.
        s_dot_start, s_dot_end: 1/s, ds/dt at the fixed point just after the impact and just before the next.
        impact_ratio: delta = s_dot after / s_dot before an impact on the manifold.
        flow: (a, b) of the step's flow zeta_end = a zeta_start + b (zeta = s_dot^2 / 2, 1/s^2).
        step_time: s, the duration of the orbit's step.
        min_s_dot: 1/s, the smallest ds/dt over the orbit's step (the phase keeps rising if > 0).
        invariance_error: largest |y| or |dy/dt| just after the impact, at the fixed point: how well the
            impact maps the manifold onto itself (0 for exactly impact-invariant constraints).
        exists: a fixed point with zeta* > 0 and a phase that rises throughout the step.

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> gait = optimize_gait(biped, passive_ankle=True, virtual_constraint_degree=6)
        >>> orbit = zero_dynamics_orbit(biped.dynamics_model("absolute"), gait.virtual_constraints,
        ...                             lambda q, v: (lambda r: (r.q, r.v))(biped.impact(q, v)))
        >>> isinstance(orbit, ZeroDynamicsOrbit), bool(abs(orbit.step_time - gait.step_time) < 0.05)  # s
        (True, True)
    """

    multiplier: float
    s_dot_start: float
    s_dot_end: float
    impact_ratio: float
    flow: tuple[float, float]
    step_time: float
    min_s_dot: float
    invariance_error: float
    exists: bool

    def start_state(self, constraints: VirtualConstraints) -> tuple[np.ndarray, np.ndarray]:
        """The orbit's state (q, v) just after the impact."""
        return constraints.manifold_state(0.0, self.s_dot_start)


def unactuated_direction(actuation: np.ndarray, passive: tuple[int, ...]) -> np.ndarray:
    """w (nv,) with w' B S = 0: the generalized-force direction no actuator reaches (one passive joint)."""
    B_a = np.asarray(actuation, dtype=float) @ actuated_selection(actuation.shape[1], passive)
    if B_a.shape[0] - B_a.shape[1] != 1:
        raise InvalidArgumentError(f"the zero dynamics here need exactly one unactuated direction, got "
                                   f"{B_a.shape[0] - B_a.shape[1]}")
    _, _, vt = np.linalg.svd(B_a.T)
    return vt[-1]


def phase_coefficients(dynamics: DynamicsModel, constraints: VirtualConstraints, w: np.ndarray, s: float
                       ) -> tuple[float, float, float]:
    """(m, k, g) of the zero dynamics ``m s_ddot + k s_dot^2 + g = 0`` at phase s."""
    q, dq, ddq = constraints.manifold(s)
    zero = np.zeros_like(q)
    gravity = dynamics.inverse_dynamics(q, zero, zero)
    m = w @ (dynamics.inverse_dynamics(q, zero, dq) - gravity)
    k = w @ (dynamics.inverse_dynamics(q, dq, ddq) - gravity)
    return float(m), float(k), float(w @ gravity)


def _flows(dynamics: DynamicsModel, constraints: VirtualConstraints, w: np.ndarray, zeta0: np.ndarray,
           steps: int) -> np.ndarray:
    """zeta at s = 0, 1/steps, ..., 1 (rows) from each zeta(0) in ``zeta0`` (columns), RK4 in s.

    The flows share their coefficients at every stage, so they are integrated together.
    """
    def f(s: float, zeta: np.ndarray) -> np.ndarray:
        m, k, g = phase_coefficients(dynamics, constraints, w, s)
        return -(2.0 * k * zeta + g) / m

    zeta = np.asarray(zeta0, dtype=float)
    out = np.empty((steps + 1, zeta.size))
    out[0] = zeta
    ds = 1.0 / steps
    for i in range(steps):
        s = i * ds
        k1 = f(s, zeta)
        k2 = f(s + 0.5 * ds, zeta + 0.5 * ds * k1)
        k3 = f(s + 0.5 * ds, zeta + 0.5 * ds * k2)
        k4 = f(s + ds, zeta + ds * k3)
        zeta = zeta + ds / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
        out[i + 1] = zeta
    return out


def zero_dynamics_orbit(dynamics: DynamicsModel, constraints: VirtualConstraints, impact: ImpactMap, *,
                        passive: tuple[int, ...] = (0,), steps: int = PHASE_STEPS) -> ZeroDynamicsOrbit:
    """The hybrid zero dynamics' periodic orbit and restricted Poincaré map (see the module docstring).

    Args:
        dynamics: the model (M, C, G, actuation) in the constraints' coordinates.
        constraints: virtual constraints whose phase runs from 0 at a step's start to 1 at the impact.
        impact: the impact map with relabeling, ``(q-, v-) -> (q+, v+)``.
        passive: the unactuated joint (one).
        steps: RK4 steps in s.

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> gait = optimize_gait(biped, passive_ankle=True, virtual_constraint_degree=6)
        >>> def impact(q, v):
        ...     after = biped.impact(q, v)
        ...     return after.q, after.v
        >>> orbit = zero_dynamics_orbit(biped.dynamics_model("absolute"), gait.virtual_constraints, impact)
        >>> orbit.exists, bool(0.0 < orbit.multiplier < 1.0)  # a stable periodic orbit of the zero dynamics
        (True, True)
    """
    w = unactuated_direction(dynamics.actuation, tuple(passive))
    flows = _flows(dynamics, constraints, w, np.array([1.0, 0.0]), steps)
    a_flow, b_flow = flows[:, 0], flows[:, 1]
    a, b = a_flow[-1] - b_flow[-1], b_flow[-1]  # affine in zeta(0)
    q_end, v_end = constraints.manifold_state(1.0, 1.0)
    q_plus, v_plus = impact(q_end, v_end)
    delta = float(constraints.phase_weights @ v_plus) / constraints.span
    multiplier = delta**2 * a
    zeta_star = delta**2 * b / (1.0 - multiplier) if multiplier < 1.0 else math.nan
    exists = bool(np.isfinite(zeta_star) and zeta_star > 0.0)
    if not exists:
        nan = math.nan
        return ZeroDynamicsOrbit(float(multiplier), nan, nan, delta, (float(a), float(b)), nan, nan, nan, False)
    zeta = b_flow + (a_flow - b_flow) * zeta_star  # the orbit's zeta(s), by linearity
    exists = bool(zeta.min() > 0.0)
    s_dot = np.sqrt(np.maximum(zeta, 0.0) * 2.0)
    step_time = float(np.sum(0.5 * (1.0 / s_dot[1:] + 1.0 / s_dot[:-1])) / steps) if exists else math.nan
    s_dot_end = float(s_dot[-1])
    # Impact invariance at the fixed point: the post-impact state against the manifold's start (the impact
    # is linear in the velocity, so the unit-rate impact above scales to it).
    y, dy = constraints.output(q_plus, v_plus * s_dot_end)
    invariance = float(max(np.abs(y).max(), np.abs(dy).max(), abs(constraints.phase(q_plus))))
    return ZeroDynamicsOrbit(float(multiplier), float(math.sqrt(2.0 * zeta_star)), s_dot_end, delta,
                             (float(a), float(b)), step_time, float(s_dot.min()), invariance, exists)
