"""Model-based controllers for any robot with a dynamics interface (M, C, G, torque map).

``control`` knows nothing of the walker: it needs a :class:`DynamicsModel`
and a :class:`Reference` (the walker's ``Biped.dynamics_model()`` and a
``planning.Gait`` are one of each; :class:`PinocchioDynamics` serves any
fixed-base Pinocchio model).
"""

from control.base import Controller, DynamicsModel, Reference, desired_state, pd_gains
from control.computed_torque import ComputedTorque
from control.pinocchio_dynamics import PinocchioDynamics
from control.sliding_mode import SlidingMode, regulated_eta, saturation
from control.torque_qp import TorqueQP

__all__ = [
    "ComputedTorque",
    "Controller",
    "DynamicsModel",
    "PinocchioDynamics",
    "Reference",
    "SlidingMode",
    "TorqueQP",
    "desired_state",
    "pd_gains",
    "regulated_eta",
    "saturation",
]
