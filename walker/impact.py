"""The impact map (paper eq. 4) and the relabeling of the legs (eq. 5).

The swing foot strikes the ground: an inelastic, no-slip impulse at its
contact point, while the old stance foot leaves the ground with no impulse.
The KKT system is solved on the floating planar model (nv = 6) with the
new contact point's x and z Jacobian rows, by Pinocchio's impulseDynamics:

    [ M  -J' ] [ v+ ]   [ M v- ]
    [ J   0  ] [ F  ] = [  0   ]

after which the swing leg becomes the stance leg.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from walker import coordinates

if TYPE_CHECKING:
    from walker.biped import Biped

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
    """

    q: np.ndarray
    v: np.ndarray
    impulse: np.ndarray
    energy_lost: float
    liftoff_velocity: np.ndarray
    x_shift: float


def wrap_branch(q_abs: np.ndarray) -> np.ndarray:
    """Put absolute angles on the reference branch: stance links in [-pi, pi), swing links in [0, 2 pi)."""
    out = np.asarray(q_abs, dtype=float).copy()
    out[:2] = (out[:2] + np.pi) % TWO_PI - np.pi
    out[2:] = out[2:] % TWO_PI
    return out


def relabel_absolute(q_abs: np.ndarray, v_abs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Paper eq. (5): reverse the link order and subtract pi (then choose the branch)."""
    return wrap_branch(q_abs[::-1] - np.pi), np.asarray(v_abs, dtype=float)[::-1].copy()


def impact_map(biped: Biped, q_rel: np.ndarray, v_rel: np.ndarray, coords: str) -> ImpactResult:
    """Impact and relabeling of a pre-impact rolling state given in relative coordinates.

    Args:
        biped: the walker.
        q_rel, v_rel: pre-impact relative coordinates (rad, rad/s).
        coords: coordinates of the returned state, "absolute" or "relative".
    """
    model, data = biped.model, biped.data
    qf, vf = biped.floating_state(q_rel, v_rel)
    J_new = biped.foot_point_jacobian(qf, swing=True)
    v_after = pin.impulseDynamics(model, data, qf, vf, J_new, 0.0, 0.0).copy()
    impulse = data.impulse_c.copy()
    M = np.triu(data.M) + np.triu(data.M, 1).T  # impulseDynamics fills the upper triangle only
    ke_before = 0.5 * float(vf @ M @ vf)
    ke_after = 0.5 * float(v_after @ M @ v_after)
    J_old = biped.foot_point_jacobian(qf, swing=False)
    liftoff = J_old @ v_after

    # Absolute link angular rates are cumulative sums of the pitch and joint rates.
    q_new, v_new = relabel_absolute(*coordinates.to_absolute(q_rel, v_after[2:6]))
    swing_centre_x = biped.points(q_rel, "relative")["swing_foot_centre"][0]
    x_shift = float(swing_centre_x - biped.foot_radius * q_new[0])
    if coords == "relative":
        q_new, v_new = coordinates.to_relative(q_new, v_new)
    return ImpactResult(q_new, v_new, impulse, ke_before - ke_after, liftoff, x_shift)
