"""Rolling single support: the stance foot rolls without slipping, the swing leg swings (the paper's one domain)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from kneewalker.walker.biped import Biped, BipedData
from kneewalker.walker.domains.base import FloatingStateDomain, Guard


class RollingSupport(FloatingStateDomain):
    """The stance disc rolls on the ground: 4 degrees of freedom, state ``(q, v)`` (8,), relative coordinates.

    Numerically the floating model's state ``(q_f, v_f) = (E q + c, E v)`` (12,) is integrated: the rolling
    constraint is linear in it with a constant Jacobian, so RK4's linear combinations of constrained accelerations
    keep it exactly, and each stage is one Pinocchio call (:meth:`kneewalker.walker.Biped.stance_dynamics`).
    """

    name: ClassVar[str] = "rolling"
    feet: ClassVar[tuple[str, ...]] = ("stance",)
    degrees_of_freedom: ClassVar[int] = 4
    guards: ClassVar[tuple[Guard, ...]] = (
        Guard("touchdown", "swing", "rolling", "impact"),
        Guard("touchdown", "swing", "sliding", "impact"),
        Guard("touchdown", "swing", "double support", "impact"),
        Guard("cone exit", "stance", "sliding", "slide"),
        Guard("liftoff", "stance", "failure", "none"),
    )

    def rates(self, plant: Biped, data: BipedData, y: np.ndarray, T: np.ndarray) -> np.ndarray:
        return self.rate_function(plant, data, T)(y)

    def rate_function(self, plant: Biped, data: BipedData, T: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        accel = plant.stance_acceleration  # bound once: the simulator's Python path calls this at every stage

        def rate(y: np.ndarray) -> np.ndarray:
            return np.concatenate((y[6:], accel(data, y[:6], y[6:], T)))
        return rate

    def rates_and_forces(self, plant: Biped, data: BipedData, y: np.ndarray, T: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
        a, contact = plant.stance_dynamics(data, y[:6], y[6:], T)
        return np.concatenate((y[6:], a)), contact

    def forces(self, plant: Biped, data: BipedData, x: np.ndarray, T: np.ndarray) -> np.ndarray:
        qf, vf = plant.to_floating(x[:4], x[4:8])
        return plant.stance_dynamics(data, qf, vf, T).contact_force[:2]

    def symbolic_rates(self, symbolic: Any, x, T, inertias):
        return ca.vertcat(x[4:8], symbolic.forward_dynamics(x[:4], x[4:8], T, inertias))

    def symbolic_forces(self, symbolic: Any, x, T, inertias):
        a = symbolic.forward_dynamics(x[:4], x[4:8], T, inertias)
        return symbolic.inverse_dynamics(x[:4], x[4:8], a, inertias)[1]
