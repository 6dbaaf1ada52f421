"""Coulomb friction at the stance foot: the cone, and which way a sliding foot's friction acts.

The stance foot rolls while the ground reaction it needs stays inside the cone ``|F_t| <= mu F_n``; outside
it, the foot slides and the ground pushes back with kinetic friction ``F_t = -mu_k F_n sign(slip rate)``
(tangential along +x, normal along +z, N). The slip rate is the horizontal velocity of the foot's material
contact point (m/s): zero while the foot rolls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from kneewalker.walker import validate
from kneewalker.walker.errors import InvalidArgumentError

#: s, how far into a slide its consistency is judged (when a slide begins): the sign of the slip rate after it
#: is the sign of the first non-zero derivative of the slip (its acceleration, or at the cone's edge, where that
#: starts at zero, its jerk), far above the rounding of an acceleration that is zero.
SLIDE_PROBE = 1e-6


@dataclass(frozen=True)
class FrictionCone:
    """The floor's friction coefficients (dimensionless).

    Attributes:
        static: mu: a rolling foot slides once the ratio ``|F_t| / F_n`` it needs exceeds this (>= 0).
        kinetic: mu_k: the ratio of the friction a sliding foot feels, ``0 <= mu_k <= mu``.

    Example:
        A walk's floor is given by its settings (``WalkSettings(friction=0.6, kinetic_friction=0.4)``); the
        simulator holds it as a cone:

        >>> cone = FrictionCone(0.6, 0.4)  # mu 0.6, mu_k 0.4
        >>> cone.static * 500.0  # N: the largest tangential reaction a 500 N normal force holds
        300.0
    """

    static: float
    kinetic: float

    @classmethod
    def of(cls, friction: float, kinetic: float | None = None) -> FrictionCone:
        """A cone from user values, checked (``kinetic`` defaults to ``friction``).

        Raises:
            InvalidArgumentError: a coefficient is negative, not finite, or the kinetic one exceeds the static.
        """
        mu = validate.non_negative("friction", friction)  # finite: leave it out for a foot that always rolls
        mu_k = mu if kinetic is None else validate.non_negative("kinetic_friction", kinetic)
        if mu_k > mu:
            raise InvalidArgumentError(f"kinetic_friction must not exceed friction ({mu:g}), got {kinetic!r}")
        return cls(mu, mu_k)

    def holds(self, tangential: float, normal: float) -> bool:
        """Whether a rolling foot's needed reaction (N) lies inside the static cone (and presses on the ground)."""
        return normal > 0.0 and abs(tangential) <= self.static * normal


def slide_direction(tangential: float) -> float:
    """Which way (+1 forward, -1 back) a rolling foot starts sliding when it needed the tangential force
    ``tangential`` (N) beyond the cone: against it (friction saturates on the side it was pushing)."""
    return -math.copysign(1.0, tangential)
