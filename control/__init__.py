"""Model-based controllers for any robot with a dynamics interface (M, C, G, torque map).

``kneewalker.control`` knows nothing of the walker: it needs a
:class:`DynamicsModel` and a :class:`Reference` (the walker's
``Biped.dynamics_model()`` and a ``kneewalker.planning.Gait`` are one of
each; :class:`PinocchioDynamics` serves any fixed-base Pinocchio model and is
the only part that loads Pinocchio, on first use, with :class:`FixedBaseSimulator`, a closed loop for
such a model). :class:`SampledTrajectory` makes a reference of sampled data, :func:`switching_gains`
the sliding mode's gains by the paper's rule and :func:`boundary_layer` its layer for a robot and a control
rate; :func:`load_robot` builds example-robot-data's robots by name and :func:`scaled_inertias` a heavier or
lighter plant. On a two-domain gait computed torque, sliding mode and the QP track double support too
(:mod:`kneewalker.control.double_support`: the constrained form, :func:`constrained_torques`).
"""

from typing import TYPE_CHECKING, Any

from kneewalker.control.base import Controller, DynamicsModel, Reference, Trajectory, desired_state, pd_gains
from kneewalker.control.computed_torque import ComputedTorque
from kneewalker.control.double_support import ConstrainedTracking, constrained_torques
from kneewalker.control.gains import BoundaryLayer, boundary_layer, switching_gains
from kneewalker.control.hybrid_zero_dynamics import HybridZeroDynamics
from kneewalker.control.sampled import SampledTrajectory, swing_reference
from kneewalker.control.sliding_mode import SlidingMode, regulated_eta, saturation
from kneewalker.control.super_twisting import SuperTwistingHZD, levant_gains
from kneewalker.control.torque_qp import TorqueQP
from kneewalker.control.zero_dynamics import ZeroDynamicsOrbit, zero_dynamics_orbit

if TYPE_CHECKING:
    from kneewalker.control.fixed_base import FixedBaseResult, FixedBaseSimulator
    from kneewalker.control.pinocchio_dynamics import PinocchioDynamics
    from kneewalker.control.robots import load_robot, robot_urdf, scaled_inertias

__all__ = [
    "BoundaryLayer",
    "ComputedTorque",
    "ConstrainedTracking",
    "Controller",
    "DynamicsModel",
    "FixedBaseResult",
    "FixedBaseSimulator",
    "HybridZeroDynamics",
    "PinocchioDynamics",
    "Reference",
    "SampledTrajectory",
    "swing_reference",
    "SlidingMode",
    "SuperTwistingHZD",
    "TorqueQP",
    "Trajectory",
    "ZeroDynamicsOrbit",
    "boundary_layer",
    "constrained_torques",
    "desired_state",
    "levant_gains",
    "load_robot",
    "pd_gains",
    "regulated_eta",
    "robot_urdf",
    "saturation",
    "scaled_inertias",
    "switching_gains",
    "zero_dynamics_orbit",
]


def __getattr__(name: str) -> Any:
    if name == "PinocchioDynamics":
        from kneewalker.control.pinocchio_dynamics import PinocchioDynamics

        return PinocchioDynamics
    if name in ("FixedBaseSimulator", "FixedBaseResult"):
        from kneewalker.control import fixed_base

        return getattr(fixed_base, name)
    if name in ("load_robot", "robot_urdf", "scaled_inertias"):
        from kneewalker.control import robots

        return getattr(robots, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
