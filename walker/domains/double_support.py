"""Double support: both feet roll on the ground, the chain closed through it; the trailing foot pushes off."""

from __future__ import annotations

from typing import Any, ClassVar

import casadi as ca
import numpy as np

from kneewalker.walker.biped import Biped, BipedData
from kneewalker.walker.domains.base import FloatingStateDomain, Guard

#: m/s, the separation threshold of a strike into double support. In the rigid model a strike with the swing foot
#: still moving down pulls the trailing foot (the KKT holding both feet gives it a negative normal impulse): only a
#: landing at rest keeps both feet pushed, and a landing at rest grazes the ground, which a tracking walk a little
#: off its plan misses. A trailing foot that a single-support strike would lift at less than this speed stays on
#: the ground (the pull is the momentum of that separation), as a contact solver's bounce threshold keeps a slow
#: contact closed (a foot leaving at 0.1 m/s would rise about half a millimetre); faster, the strike is a
#: single-support one. The planner keeps its strikes within a quarter of it.
SEPARATION_SPEED = 0.1
#: s: a time within this of a two-domain plan's lift-off is past it: the step's single support, its reference's
#: single-support part (``kneewalker.planning.TwoDomainGait``) and its controller's single-support law. The lift-off
#: instant is the strike's time plus the plan's lift-off time, so a step's clock there is the plan's to a rounding,
#: either side: without the margin that rounding chose between the domains' accelerations, which jump there.
LIFTOFF_MARGIN = 1e-12


class DoubleSupport(FloatingStateDomain):
    """Both discs roll: the stance (leading) foot as in single support, the swing (trailing) foot on the ground.

    It follows a strike into double support (:meth:`kneewalker.walker.Biped.impact` with ``into="double"``),
    after which the legs are relabeled as after any strike: the stance leg is the new, leading one, and the
    chain's swing leg is the trailing one, still on the ground, until it lifts off. The state is ``(q, v)``
    (8,) with the velocity consistent with both feet; 2 degrees of freedom are left and 5 torques act (the
    fifth the trailing foot's ankle, :meth:`kneewalker.walker.Biped.double_support_dynamics`). Numerically the
    floating state is integrated, as :class:`~kneewalker.walker.domains.rolling.RollingSupport`'s; the swing
    disc's constraint is nonlinear, so RK4 keeps it to its own error (about 1e-12 m per 1 ms step on the
    default walker), not exactly.

    It ends when the trailing foot's normal force reaches 0 (a walk's controller stops pushing off at the plan's
    lift-off time, :class:`kneewalker.walker.Simulator`); the state carries over unchanged into rolling single
    support.
    """

    name: ClassVar[str] = "double support"
    feet: ClassVar[tuple[str, ...]] = ("stance", "swing")
    torque_size: ClassVar[int] = 5
    degrees_of_freedom: ClassVar[int] = 2
    guards: ClassVar[tuple[Guard, ...]] = (
        Guard("liftoff", "swing", "rolling", "none"),
        Guard("liftoff", "stance", "failure", "none"),
    )

    def rates(self, plant: Biped, data: BipedData, y: np.ndarray, T: np.ndarray) -> np.ndarray:
        return np.concatenate((y[6:], plant.double_support_dynamics(data, y[:6], y[6:], T).acceleration))

    def rates_and_forces(self, plant: Biped, data: BipedData, y: np.ndarray, T: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
        a, forces = plant.double_support_dynamics(data, y[:6], y[6:], T)
        return np.concatenate((y[6:], a)), forces

    def forces(self, plant: Biped, data: BipedData, x: np.ndarray, T: np.ndarray) -> np.ndarray:
        qf, vf = plant.to_floating(x[:4], x[4:8])
        return plant.double_support_dynamics(data, qf, vf, T).contact_force

    def symbolic_rates(self, symbolic: Any, x, T, inertias):
        a, _ = symbolic.double_support_dynamics(x[:4], x[4:8], T, inertias)
        return ca.vertcat(x[4:8], a)

    def symbolic_forces(self, symbolic: Any, x, T, inertias):
        return symbolic.double_support_dynamics(x[:4], x[4:8], T, inertias)[1]

    @staticmethod
    def constraint_residual(plant: Biped, data: BipedData, x: np.ndarray) -> tuple[float, np.ndarray]:
        """How far a state is from double support: the swing foot's height (m) and its contact point's velocity
        (x, z) in m/s (both 0 on the domain)."""
        qf, vf = plant.to_floating(x[:4], x[4:8])
        J, _ = plant.swing_rolling_constraint(data, qf, vf)
        return plant.step_kinematics(data, x[:4]).swing_height, J @ vf
