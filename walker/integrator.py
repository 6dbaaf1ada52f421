"""The plant's stance dynamics integrated in numpy: classical RK4 on Pinocchio, rolling or sliding, torque held.

One integrator for everything that steps the walker with Pinocchio in the loop: the simulator's Python path and
the audit's replay of a compiled walk (:mod:`kneewalker.walker.audit`). States are relative coordinates:
``(q, v)`` (8,) while the stance foot rolls, ``(q, v, s, s', w)`` (11,) while it slides (the slip s in m since the
slide began, its rate in m/s, and the energy w in J friction took). The stance mode ``sigma`` is None while the
foot rolls, else the signed kinetic coefficient of the slide (``F_t = sigma F_n``).
"""

from __future__ import annotations

import numpy as np

from kneewalker.walker.biped import Biped


class PlantIntegrator:
    """RK4 of one plant's stance dynamics with ``substeps`` steps per advance (its own Pinocchio workspace).

    Args:
        plant: the walker integrated.
        substeps: RK4 steps per call of :meth:`advance` (the simulator's steps per control period).
    """

    def __init__(self, plant: Biped, substeps: int = 1):
        self.plant = plant
        self.substeps = substeps
        self.data = plant.create_data()

    def rolling_step(self, q: np.ndarray, v: np.ndarray, T: np.ndarray, h: float
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One classical RK4 step of the rolling stance: relative state in, (q, v, contact force at the start) out.

        Integrated on the floating state (q_f, v_f) = (E q + c, E v): the rolling
        constraint is linear with a constant Jacobian, so RK4's linear combinations
        of constrained accelerations keep it exactly, and each stage is one
        Pinocchio call without conversions.
        """
        plant, data = self.plant, self.data
        qf, vf = plant.to_floating(q, v)
        x = np.concatenate((qf, vf))
        a1, contact = plant.stance_dynamics(data, qf, vf, T)
        k1 = np.concatenate((vf, a1))
        x2 = x + (0.5 * h) * k1
        accel = plant.stance_acceleration
        k2 = np.concatenate((x2[6:], accel(data, x2[:6], x2[6:], T)))
        x3 = x + (0.5 * h) * k2
        k3 = np.concatenate((x3[6:], accel(data, x3[:6], x3[6:], T)))
        x4 = x + h * k3
        k4 = np.concatenate((x4[6:], accel(data, x4[:6], x4[6:], T)))
        x = x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        return x[2:6], x[8:12], contact

    def roll(self, q: np.ndarray, v: np.ndarray, T: np.ndarray, h: float
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The rolling state after h s with T held (``substeps`` RK4 steps), and the contact force at its start."""
        n = self.substeps
        q, v, contact = self.rolling_step(q, v, T, h / n)
        for _ in range(n - 1):
            q, v, _ = self.rolling_step(q, v, T, h / n)
        return q, v, contact

    def sliding_step(self, x: np.ndarray, T: np.ndarray, h: float, sigma: float) -> np.ndarray:
        """One RK4 step of the sliding stance: x = (q_rel, v_rel, s, s', w) in, out (w: J lost to friction)."""
        slide, data = self.plant.sliding_dynamics, self.data

        def rate(y: np.ndarray) -> np.ndarray:
            a, slip_accel, contact = slide(data, y[:4], y[4:8], float(y[9]), T, sigma)
            return np.concatenate((y[4:8], a, (y[9], slip_accel, -contact[0] * y[9])))

        k1 = rate(x)
        k2 = rate(x + (0.5 * h) * k1)
        k3 = rate(x + (0.5 * h) * k2)
        k4 = rate(x + h * k3)
        return x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)

    def advance(self, x: np.ndarray, T: np.ndarray, h: float, sigma: float | None) -> np.ndarray:
        """The state (8 rolling, 11 sliding) after h seconds with T held, in the stance mode ``sigma``."""
        if sigma is None:
            q, v, _ = self.roll(x[:4], x[4:8], T, h)
            return np.concatenate((q, v))
        for _ in range(self.substeps):
            x = self.sliding_step(x, T, h / self.substeps, sigma)
        return x

    def contact(self, x: np.ndarray, T: np.ndarray, sigma: float | None) -> np.ndarray:
        """The ground reaction (F_t, F_n) in N at state x under T, rolling (sigma None) or sliding."""
        if sigma is None:
            qf, vf = self.plant.to_floating(x[:4], x[4:8])
            return self.plant.stance_dynamics(self.data, qf, vf, T).contact_force[:2]
        return self.plant.sliding_dynamics(self.data, x[:4], x[4:8], float(x[9]), T, sigma)[2]
