"""The plant's dynamics integrated in numpy: classical RK4 on Pinocchio in any contact domain, torque held.

One integrator for everything that steps the walker with Pinocchio in the loop: the simulator's Python path and
the audit's replay of a compiled walk (:mod:`kneewalker.walker.audit`). States are the domains' relative states
(:mod:`kneewalker.walker.domains`): ``(q, v)`` (8,) while the stance foot rolls (alone, or with the swing foot in
double support), ``(q, v, s, s', w)`` (11,) while it slides (the slip s in m since the slide began, its rate in
m/s, and the energy w in J friction took). The simulator names its single-support mode by ``sigma``: None while
the foot rolls, else the signed kinetic coefficient of the slide (``F_t = sigma F_n``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from kneewalker.walker.biped import Biped
from kneewalker.walker.domains import ROLLING, ContactDomain, SlidingSupport
from kneewalker.walker.errors import InvalidArgumentError
from kneewalker.walker.rk4 import rk4_step
from kneewalker.walker.roots import illinois


class PlantIntegrator:
    """RK4 of one plant's dynamics with ``substeps`` steps per advance (its own Pinocchio workspace).

    Args:
        plant: the walker integrated.
        substeps: RK4 steps per call of :meth:`run` (the simulator's steps per control period).
    """

    def __init__(self, plant: Biped, substeps: int = 1):
        self.plant = plant
        self.substeps = substeps
        self.data = plant.create_data()

    # ------------------------------------------------------------------ any domain
    def step(self, domain: ContactDomain, x: np.ndarray, T: np.ndarray, h: float) -> np.ndarray:
        """One RK4 step of h s in ``domain`` from its relative state x, the torques T (N m) held."""
        plant = self.plant
        return domain.lower(plant, rk4_step(domain.rate_function(plant, self.data, T), domain.lift(plant, x), h))

    def step_with_forces(self, domain: ContactDomain, x: np.ndarray, T: np.ndarray, h: float
                         ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` and the contact forces (N) at its start, from the first stage's own solve."""
        return self._step_with_forces(domain, domain.rate_function(self.plant, self.data, T), x, T, h)

    def _step_with_forces(self, domain: ContactDomain, rate: Callable[[np.ndarray], np.ndarray], x: np.ndarray,
                          T: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        plant = self.plant
        y = domain.lift(plant, x)
        k1, forces = domain.rates_and_forces(plant, self.data, y, T)
        return domain.lower(plant, rk4_step(rate, y, h, k1)), forces

    def run(self, domain: ContactDomain, x: np.ndarray, T: np.ndarray, h: float) -> np.ndarray:
        """The state after h s in ``domain`` (``substeps`` RK4 steps), T held."""
        plant, n = self.plant, self.substeps
        rate = domain.rate_function(plant, self.data, T)
        for _ in range(n):
            x = domain.lower(plant, rk4_step(rate, domain.lift(plant, x), h / n))
        return x

    def run_with_forces(self, domain: ContactDomain, x: np.ndarray, T: np.ndarray, h: float
                        ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`run` and the contact forces (N) at its start."""
        plant, n = self.plant, self.substeps
        rate = domain.rate_function(plant, self.data, T)
        x, forces = self._step_with_forces(domain, rate, x, T, h / n)
        for _ in range(n - 1):
            x = domain.lower(plant, rk4_step(rate, domain.lift(plant, x), h / n))
        return x, forces

    def forces(self, domain: ContactDomain, x: np.ndarray, T: np.ndarray) -> np.ndarray:
        """The contact forces (F_t, F_n per foot on the ground, N) in ``domain`` at state x under T."""
        return domain.forces(self.plant, self.data, x, T)

    def locate(self, domain: ContactDomain, x: np.ndarray, T: np.ndarray, h: float,
               value: Callable[[np.ndarray], float], tol: float = 1e-13) -> tuple[float, np.ndarray]:
        """Where a guard's value crosses 0 inside a run of h s from x under T held, on the same RK4 map.

        Args:
            value: the guard's value at a relative state (e.g. the trailing foot's normal force, N), > 0 at x and
                <= 0 after h s (InvalidArgumentError otherwise: nothing is bracketed).
            tol: s, the bracket's width at the end.

        Returns:
            (s, the state after s s): s in (0, h], the first crossing's time to ``tol`` when the value crosses once.
        """
        start, end = value(x), value(self.run(domain, x, T, h))
        if not (start > 0.0 >= end):
            raise InvalidArgumentError(f"no crossing to locate in the {domain.name} domain over {h} s: the guard's "
                                       f"value goes from {start} to {end}")
        s = illinois(lambda s: value(self.run(domain, x, T, s)), 0.0, h, start, end, tol)
        return s, self.run(domain, x, T, s)

    # ------------------------------------------------------------------ the simulator's single support
    @staticmethod
    def domain(sigma: float | None) -> ContactDomain:
        """The single-support domain of a stance mode: rolling (None) or sliding with ``F_t = sigma F_n``."""
        return ROLLING if sigma is None else SlidingSupport(sigma)

    def roll(self, q: np.ndarray, v: np.ndarray, T: np.ndarray, h: float
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The rolling state after h s with T held (``substeps`` RK4 steps), and the contact force at its start."""
        # The simulator's hot path: the rolling domain's floating state handled in parts (q and v apart), the
        # steps and their order those of run_with_forces.
        plant, data, n = self.plant, self.data, self.substeps
        rate = ROLLING.rate_function(plant, data, T)
        y = ROLLING.lift_parts(plant, q, v)
        k1, contact = ROLLING.rates_and_forces(plant, data, y, T)
        y = rk4_step(rate, y, h / n, k1)
        for _ in range(n - 1):
            y = rk4_step(rate, ROLLING.lift_parts(plant, *ROLLING.parts(y)), h / n)
        q, v = ROLLING.parts(y)
        return q, v, contact

    def advance(self, x: np.ndarray, T: np.ndarray, h: float, sigma: float | None) -> np.ndarray:
        """The state (8 rolling, 11 sliding) after h seconds with T held, in the stance mode ``sigma``."""
        return self.run(self.domain(sigma), x, T, h)

    def contact(self, x: np.ndarray, T: np.ndarray, sigma: float | None) -> np.ndarray:
        """The ground reaction (F_t, F_n) in N at state x under T, rolling (sigma None) or sliding."""
        return self.forces(self.domain(sigma), x, T)
