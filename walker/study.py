"""The paper's study as a Python API (with ``walker.cli``, the composition root).

This module, like the command line, may import every part of kneewalker:
the walker model, the planner, the controllers and the plots. Nothing else
in ``walker`` imports it.
"""

from __future__ import annotations

import numpy as np

from control import ComputedTorque, SlidingMode, TorqueQP
from walker.biped import Biped
from walker.errors import InvalidArgumentError

CONTROLLERS = ("ctm", "smc", "qp")
CONTROLLER_NAMES = {"ctm": "computed torque", "smc": "sliding mode", "qp": "torque QP"}


def make_controller(kind: str, biped: Biped, gait, *, omega_n: float | None = None,
                    torque_limits: np.ndarray | None = None):
    """A controller of the walker's nominal model tracking ``gait`` with the paper's gains.

    Args:
        kind: "ctm" (omega_n 40 rad/s), "smc" (omega_n 15, eps 0.5, eta_c 1, K 21/16/5/5) or "qp"
            (computed torque with a box QP on the torques, omega_n 40).
        biped: the controller's model (not necessarily the plant).
        gait: the reference (a :class:`planning.Gait`).
        omega_n: override of the natural frequency, rad/s.
        torque_limits: (4,) N m, used by "qp" (the others are saturated by the simulator).
    """
    dynamics = biped.dynamics_model("absolute")
    if kind == "ctm":
        return ComputedTorque(dynamics, gait, omega_n=40.0 if omega_n is None else omega_n)
    if kind == "smc":
        return SlidingMode(dynamics, gait, omega_n=15.0 if omega_n is None else omega_n)
    if kind == "qp":
        return TorqueQP(dynamics, gait, omega_n=40.0 if omega_n is None else omega_n, torque_limits=torque_limits)
    raise InvalidArgumentError(f"controller must be one of {', '.join(CONTROLLERS)}; got {kind!r}")
