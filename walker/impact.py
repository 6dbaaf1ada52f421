"""The impact map (paper eq. 4) and the relabeling of the legs (eq. 5), as functions of Pinocchio's model/data.

The swing foot strikes the ground: an inelastic, no-slip impulse at its
contact point, while the old stance foot leaves the ground with no impulse.
The KKT system is solved on the floating planar model (nv = 6) with the
new contact point's x and z Jacobian rows, by Pinocchio's impulseDynamics:

    [ M  -J' ] [ v+ ]   [ M v- ]
    [ J   0  ] [ F  ] = [  0   ]

after which the swing leg becomes the stance leg (:func:`relabel_absolute`).
:meth:`kneewalker.walker.Biped.impact` composes the two for a rolling state.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class ImpactResult:
    """Outcome of one heel strike.

    Attributes:
        q, v: post-impact state after relabeling, in the coordinates asked for (rad, rad/s).
        impulse: (tangential, normal) impulse on the new stance foot, N s.
        energy_lost: kinetic energy dissipated, J (>= 0).
        liftoff_velocity: (x, z) velocity of the old stance foot's contact point
            just after impact, m/s (z >= 0 for a consistent impact).
        x_shift: m, how far the step-frame origin moves forward, so that
            positions after the impact continue those before it.
        sliding, slip_rate: whether the new stance foot slides out of the strike, and at what rate (m/s).
        trailing_impulse: after a strike into double support, the (tangential, normal) impulse on the old stance
            foot, which stays on the ground (N s); None after a strike that lifts it.

    Example:
        >>> import numpy as np
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> q = np.array([0.3, 0.25, 3.45, 3.5])  # absolute rad: legs apart, the swing foot about to land
        >>> after = biped.impact(q, np.array([-1.0, -1.0, 1.0, 0.5]))
        >>> after.q.shape, bool(after.energy_lost >= 0.0), after.sliding  # relabeled: the swing leg stands now
        ((4,), True, False)
    """

    q: np.ndarray
    v: np.ndarray
    impulse: np.ndarray
    energy_lost: float
    liftoff_velocity: np.ndarray
    x_shift: float
    sliding: bool = False
    slip_rate: float = 0.0
    trailing_impulse: tuple[float, float] | None = None


@dataclass(frozen=True)
class KKTImpact:
    """The solution of eq. (4) on the floating model.

    Attributes:
        v_after: (nv,) floating velocity just after the impact.
        impulse: (2,) (x, z) impulse at the new contact point, N s.
        energy_lost: J, kinetic energy before minus after (>= 0 for an inelastic impact).
        sliding: whether the striking point slides (the sticking impulse was outside the friction cone).
    """

    v_after: np.ndarray
    impulse: np.ndarray
    energy_lost: float
    sliding: bool = False


def symmetric_from_upper(upper: np.ndarray) -> np.ndarray:
    """The symmetric matrix whose upper triangle (diagonal included) ``upper`` holds: Pinocchio's CRBA,
    ``impulseDynamics`` and ``computeMinverse`` fill that triangle only.

    The same numbers as ``np.triu(U) + np.triu(U, 1).T``, zeros' signs included (each entry is itself plus a zero),
    at a fifth of its cost on the walker's 6 x 6 matrices.
    """
    n = upper.shape[0]
    return np.where(_upper_mask(n), upper, upper.T) + 0.0


@functools.cache
def _upper_mask(n: int) -> np.ndarray:
    return np.triu(np.ones((n, n), dtype=bool))


def solve_impact(model: pin.Model, data: pin.Data, q_float: np.ndarray, v_float: np.ndarray,
                 contact_jacobian: np.ndarray) -> KKTImpact:
    """Inelastic, no-slip impulse at a contact point whose velocity is ``contact_jacobian @ v`` (eq. 4).

    Args:
        model, data: the floating Pinocchio model and a workspace of it.
        q_float, v_float: pre-impact floating configuration and velocity.
        contact_jacobian: (2, nv) x and z rows of the striking point's velocity Jacobian.
    """
    v_after = pin.impulseDynamics(model, data, q_float, v_float, contact_jacobian, 0.0, 0.0).copy()
    impulse = data.impulse_c.copy()
    M = symmetric_from_upper(data.M)
    energy_lost = 0.5 * float(v_float @ M @ v_float) - 0.5 * float(v_after @ M @ v_after)
    return KKTImpact(v_after, impulse, energy_lost)


def solve_impact_in_cone(model: pin.Model, data: pin.Data, q_float: np.ndarray, v_float: np.ndarray,
                         contact_jacobian: np.ndarray, static: float, kinetic: float) -> KKTImpact:
    """The inelastic impact of eq. (4) on a floor with Coulomb friction (coefficients ``static`` and ``kinetic``).

    The sticking impulse (:func:`solve_impact`) stands when its ratio fits the cone, ``|P_t| <= static P_n``.
    Otherwise the point slides through the impact: the normal impulse stops its descent (``J_z v+ = 0``)
    while the tangential one is ``kinetic P_n`` on the side the sticking impulse pushed,
    ``M (v+ - v-) = (J_z + sigma J_x)' P_n``, solved with Pinocchio's ``M^-1``. The point leaves the impact
    with the horizontal velocity ``J_x v+`` (m/s).

    Args:
        contact_jacobian: (2, nv) x and z rows of the striking point's velocity Jacobian.
    """
    stick = solve_impact(model, data, q_float, v_float, contact_jacobian)
    tangential, normal = float(stick.impulse[0]), float(stick.impulse[1])
    if abs(tangential) <= static * normal:
        return stick
    sigma = math.copysign(kinetic, tangential)
    M_inv = pin.computeMinverse(model, data, q_float)
    M_inv = symmetric_from_upper(M_inv)
    J_x, J_z = contact_jacobian[0], contact_jacobian[1]
    direction = M_inv @ (J_z + sigma * J_x)
    p_normal = -float(J_z @ v_float) / float(J_z @ direction)
    v_after = v_float + p_normal * direction
    M = pin.crba(model, data, q_float)
    M = symmetric_from_upper(M)
    energy_lost = 0.5 * float(v_float @ M @ v_float) - 0.5 * float(v_after @ M @ v_after)
    return KKTImpact(v_after, np.array([sigma * p_normal, p_normal]), energy_lost, sliding=True)


def wrap_branch(q_abs: np.ndarray) -> np.ndarray:
    """Put absolute angles on the reference branch: stance links in [-pi, pi), swing links in [0, 2 pi).

    Example:
        >>> import numpy as np
        >>> wrap_branch(np.array([0.2 + 2 * np.pi, -0.1, 3.5, 2.9])).round(4).tolist()
        [0.2, -0.1, 3.5, 2.9]
    """
    out = np.asarray(q_abs, dtype=float).copy()
    out[:2] = (out[:2] + np.pi) % TWO_PI - np.pi
    out[2:] = out[2:] % TWO_PI
    return out


def relabel_absolute(q_abs: np.ndarray, v_abs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Paper eq. (5): reverse the link order and subtract pi (then choose the branch).

    Example:
        >>> import numpy as np
        >>> q, v = relabel_absolute(np.array([0.2, 0.1, 3.5, 3.4]), np.array([1.0, 0.5, -0.5, -1.0]))
        >>> q.round(4).tolist(), v.tolist()  # the legs' links in reverse order, each pi off, on the reference branch
        ([0.2584, 0.3584, 3.2416, 3.3416], [-1.0, -0.5, 0.5, 1.0])
    """
    return wrap_branch(q_abs[::-1] - np.pi), np.asarray(v_abs, dtype=float)[::-1].copy()


def relabel_torques(T: np.ndarray) -> np.ndarray:
    """The motors' held torques (N m; ankle, stance knee, hip, swing knee) in the legs' labels after an impact.

    The old stance knee's motor drives the new swing knee and the reverse, the hip motor's torque changes sign
    (it acts between the thighs, whose roles swap), and the new stance ankle, the old swing foot's, had no
    command (an ankle torque is the ground's on the stance shank): ``(0, T[3], -T[2], T[1])``.
    """
    return np.array([0.0, T[3], -T[2], T[1]])
