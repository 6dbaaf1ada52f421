"""Model-based controllers for any robot with a dynamics interface (M, C, G, torque map).

``kneewalker.control`` knows nothing of the walker: it needs a
:class:`DynamicsModel` and a :class:`Reference` (the walker's
``Biped.dynamics_model()`` and a ``kneewalker.planning.Gait`` are one of
each; :class:`PinocchioDynamics` serves any fixed-base Pinocchio model and is
the only part that loads Pinocchio, on first use).
"""

from typing import TYPE_CHECKING, Any

from kneewalker.control.base import Controller, DynamicsModel, Reference, Trajectory, desired_state, pd_gains
from kneewalker.control.computed_torque import ComputedTorque
from kneewalker.control.hybrid_zero_dynamics import HybridZeroDynamics
from kneewalker.control.sliding_mode import SlidingMode, regulated_eta, saturation
from kneewalker.control.torque_qp import TorqueQP
from kneewalker.control.zero_dynamics import ZeroDynamicsOrbit, zero_dynamics_orbit

if TYPE_CHECKING:
    from kneewalker.control.pinocchio_dynamics import PinocchioDynamics

__all__ = [
    "ComputedTorque",
    "Controller",
    "DynamicsModel",
    "HybridZeroDynamics",
    "PinocchioDynamics",
    "Reference",
    "SlidingMode",
    "TorqueQP",
    "Trajectory",
    "ZeroDynamicsOrbit",
    "desired_state",
    "pd_gains",
    "regulated_eta",
    "saturation",
    "zero_dynamics_orbit",
]


def __getattr__(name: str) -> Any:
    if name == "PinocchioDynamics":
        from kneewalker.control.pinocchio_dynamics import PinocchioDynamics

        return PinocchioDynamics
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
