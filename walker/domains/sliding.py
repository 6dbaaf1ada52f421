"""Sliding single support: the stance foot slides along the ground under kinetic friction."""

from __future__ import annotations

from typing import Any, ClassVar

import casadi as ca
import numpy as np

from kneewalker.walker.biped import Biped, BipedData
from kneewalker.walker.domains.base import ContactDomain, Guard


class SlidingSupport(ContactDomain):
    """The stance disc slides: only its height is held, 5 degrees of freedom.

    State ``(q, v, s, s', w)`` (11,): relative coordinates, the slip s (m) since the slide began and its rate
    (m/s), and the energy w (J) friction has taken. The ground pushes with ``F_t = sigma F_n``
    (:meth:`kneewalker.walker.Biped.sliding_dynamics`).

    Args:
        sigma: the signed kinetic coefficient, ``-mu_k`` along the slip (a number, or a CasADi symbol for the
            compiled functions).
    """

    name: ClassVar[str] = "sliding"
    feet: ClassVar[tuple[str, ...]] = ("stance",)
    state_size: ClassVar[int] = 11
    degrees_of_freedom: ClassVar[int] = 5
    guards: ClassVar[tuple[Guard, ...]] = (
        Guard("stick", "stance", "rolling", "stick"),
        Guard("stick", "stance", "sliding", "slide"),
        Guard("touchdown", "swing", "rolling", "impact"),
        Guard("touchdown", "swing", "sliding", "impact"),
        Guard("liftoff", "stance", "failure", "none"),
    )

    def __init__(self, sigma: Any):
        self.sigma = sigma

    def rates(self, plant: Biped, data: BipedData, y: np.ndarray, T: np.ndarray) -> np.ndarray:
        a, slip_accel, contact = plant.sliding_dynamics(data, y[:4], y[4:8], float(y[9]), T, self.sigma)
        return np.concatenate((y[4:8], a, (y[9], slip_accel, -contact[0] * y[9])))

    def forces(self, plant: Biped, data: BipedData, x: np.ndarray, T: np.ndarray) -> np.ndarray:
        return plant.sliding_dynamics(data, x[:4], x[4:8], float(x[9]), T, self.sigma)[2]

    def symbolic_rates(self, symbolic: Any, x, T, inertias):
        a, sdd, fn = symbolic.sliding_dynamics(x[:4], x[4:8], x[9], T, self.sigma, inertias)
        return ca.vertcat(x[4:8], a, x[9], sdd, -self.sigma * fn * x[9])

    def symbolic_forces(self, symbolic: Any, x, T, inertias):
        _, _, fn = symbolic.sliding_dynamics(x[:4], x[4:8], x[9], T, self.sigma, inertias)
        return ca.vertcat(self.sigma * fn, fn)

    def __repr__(self) -> str:
        return f"SlidingSupport(sigma={self.sigma})"
