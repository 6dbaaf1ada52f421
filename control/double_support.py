"""Tracking with both feet on the ground: the constrained form of a single-support law.

In double support the walker keeps 2 of its 4 degrees of freedom and has 5 torques (the fifth the trailing
foot's ankle, the push-off). A law written for single support (computed torque, sliding mode) asks for a
generalized force ``tau`` on the 4 coordinates, which the closed chain cannot take as it is. Its constrained
form, in two steps on the model's :class:`DoubleSupportModel` terms (``M a + h = B T + J' f``, ``J a + J' v = 0``,
f the trailing foot's reaction):

1. **The acceleration.** The law's acceleration ``a_r = M^-1 (tau - h)`` is projected on the constraint in the
   kinetic-energy metric (Gauss's principle): ``a* = a_r - M^-1 J' (J M^-1 J')^-1 (J a_r + J' v)``, the motion
   the closed chain would take under ``tau``.
2. **The torques.** Inverse dynamics with the trailing foot's reaction set to the plan's, ``f_plan``:
   ``B T = M a* + h - J' f_plan``, 4 equations for 5 torques, of whose solutions the one closest to the plan's
   torques is taken: ``T = T_plan + B^+ (M a* + h - J' f_plan - B T_plan)``. The weight is shared between the
   feet as planned, so that the trailing foot unloads toward its planned lift-off, and the push-off is the
   plan's but for what the feedback asks. Where those torques would leave the stance foot less than
   :data:`STANCE_LOAD_FLOOR` of the feet's normal load (the feedback pulling the landing foot up, as a sliding
   mode's switching term can right after the strike), the trailing reaction nearest ``f_plan`` that leaves it
   that share is taken instead (one linear condition on f, in closed form): the weight passes forward sooner.

On the plan's state and acceleration the law's torques are the plan's; the feedback moves only the part the
constraint lets it move.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from kneewalker.walker.errors import InvalidArgumentError

#: The least share of the feet's normal load the stance foot keeps under the constrained form (the planner keeps
#: 10% of the weight on it, ``kneewalker.planning.two_domain_nlp.TwoDomainOptions.stance_load``).
STANCE_LOAD_FLOOR = 0.1


@runtime_checkable
class DoubleSupportTerms(Protocol):
    """The double-support dynamics at one state, in the controller's coordinates (SI units).

    ``M a + bias = B T + J' f`` and ``J a + drift = 0``, f the trailing foot's reaction (F_t, F_n) in N; the stance
    foot's reaction is ``stance_force_matrix @ (a, T, f) + stance_force_offset``.
    """

    mass: np.ndarray
    bias: np.ndarray
    actuation: np.ndarray
    jacobian: np.ndarray
    drift: np.ndarray
    stance_force_matrix: np.ndarray
    stance_force_offset: np.ndarray


@runtime_checkable
class DoubleSupportModel(Protocol):
    """A dynamics model that knows the robot with both feet on the ground (the walker's
    :class:`kneewalker.walker.BipedDynamics`)."""

    def double_support_terms(self, q: np.ndarray, v: np.ndarray) -> DoubleSupportTerms:
        """The terms at (q, v) (:class:`DoubleSupportTerms`)."""


@runtime_checkable
class TwoDomainReference(Protocol):
    """A reference that begins each step in double support (the two-domain gait of ``kneewalker.planning``).

    Attributes:
        liftoff_time: s from the step's start, when the plan lifts the trailing foot.
    """

    liftoff_time: float

    def double_support_torque(self, t: float) -> np.ndarray:
        """The plan's five torques (N m) at t s into double support."""

    def double_support_force(self, t: float) -> np.ndarray:
        """The plan's trailing-foot reaction (F_t, F_n) in N at t s into double support."""


def constrained_acceleration(terms: DoubleSupportTerms, a_r: np.ndarray) -> np.ndarray:
    """Step 1: ``a_r`` (rad/s^2) projected on the constraint in the kinetic-energy metric (Gauss's principle)."""
    M, J = terms.mass, terms.jacobian
    Minv_Jt = np.linalg.solve(M, J.T)
    return a_r - Minv_Jt @ np.linalg.solve(J @ Minv_Jt, J @ a_r + terms.drift)


def projected_torques(terms: DoubleSupportTerms, a: np.ndarray, T_plan: np.ndarray, f_plan: np.ndarray
                      ) -> np.ndarray:
    """Step 2: the torques (N m) closest to ``T_plan`` that give the acceleration ``a`` (rad/s^2) with the trailing
    foot's reaction ``f_plan`` (N), or with the reaction nearest it that leaves the stance foot
    :data:`STANCE_LOAD_FLOOR` of the feet's normal load."""
    B_pinv = np.linalg.pinv(terms.actuation)
    T_free = T_plan + B_pinv @ (terms.mass @ a + terms.bias - terms.actuation @ T_plan)  # T = T_free + dT_df f
    dT_df = -B_pinv @ terms.jacobian.T
    S = terms.stance_force_matrix  # columns: a (4), T (5), f (2)
    na, nT = a.size, T_plan.size
    F_0 = S[:, :na] @ a + S[:, na:na + nT] @ T_free + terms.stance_force_offset  # stance reaction at f = 0
    dF_df = S[:, na:na + nT] @ dT_df + S[:, na + nT:]
    stance_normal = F_0[1] + dF_df[1] @ f_plan
    floor = STANCE_LOAD_FLOOR * (stance_normal + f_plan[1])
    f = f_plan
    if stance_normal < floor:  # the nearest reaction on the floor: one linear constraint, in closed form
        g = dF_df[1] - STANCE_LOAD_FLOOR * (dF_df[1] + np.array([0.0, 1.0]))
        f = f_plan + (floor - stance_normal) * g / (g @ g)
    return T_free + dT_df @ f


def constrained_torques(terms: DoubleSupportTerms, tau: np.ndarray, T_plan: np.ndarray, f_plan: np.ndarray
                        ) -> np.ndarray:
    """The constrained form of a law's generalized force ``tau`` (4,): five torques (N m), steps 1 and 2.

    Example:
        >>> import numpy as np
        >>> from kneewalker.walker import Biped
        >>> dynamics = Biped.default().dynamics_model()
        >>> q, v = np.array([0.2, 0.0, -0.4, 0.0]), np.zeros(4)  # both feet on the ground, at rest
        >>> terms = dynamics.double_support_terms(q, v)
        >>> M, C, G = dynamics.terms(q, v)
        >>> T = constrained_torques(terms, G, np.zeros(5), np.array([0.0, 300.0]))  # a law holding the pose
        >>> T.shape  # ankle, stance knee, hip, swing knee, trailing ankle (N m)
        (5,)
    """
    a_r = np.linalg.solve(terms.mass, tau - terms.bias)
    return projected_torques(terms, constrained_acceleration(terms, a_r), T_plan, f_plan)


def require_two_domain(controller: object) -> tuple[DoubleSupportModel, TwoDomainReference]:
    """The controller's model and reference if both know double support (InvalidArgumentError naming what is
    missing otherwise)."""
    name = type(controller).__name__
    dynamics, reference = getattr(controller, "dynamics", None), getattr(controller, "reference", None)
    if not isinstance(reference, TwoDomainReference):
        raise InvalidArgumentError(f"{name} tracks a reference without double support: give it a two-domain gait "
                                   "(kneewalker gait --double-support)")
    if not isinstance(dynamics, DoubleSupportModel):
        raise InvalidArgumentError(f"{name}'s model has no double_support_terms: build it on "
                                   "Biped.dynamics_model()")
    return dynamics, reference


class ConstrainedTracking:
    """Double support for a single-support law: :meth:`double_support_torque` by the constrained form above.

    Mixed into a controller whose ``torque(t, q, v)`` is its single-support law on a model with
    ``actuation`` B (4 x 4) and ``double_support_terms``, and whose reference is a :class:`TwoDomainReference`.
    A law with memory (the sliding mode's error integral) runs on through double support, as one step.

    Example:
        CTM and SMC carry it, so they track a step with double support:

        >>> from kneewalker.control import ComputedTorque, SlidingMode
        >>> issubclass(ComputedTorque, ConstrainedTracking), issubclass(SlidingMode, ConstrainedTracking)
        (True, True)
    """

    def double_support_torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Five torques (N m: ankle, stance knee, hip, swing knee, trailing ankle) at t s into the step, in double
        support, from the absolute state (rad, rad/s)."""
        dynamics, reference = require_two_domain(self)
        tau = dynamics.actuation @ self.torque(t, q, v)
        return constrained_torques(dynamics.double_support_terms(q, v), tau, reference.double_support_torque(t),
                                   reference.double_support_force(t))
