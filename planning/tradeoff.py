"""What human-likeness costs: the gait planned along a ladder of human-cost weights.

It sits above :mod:`kneewalker.planning.optimize` (it runs the planner) and
:mod:`kneewalker.planning.human` (it scores each gait against the normative data), so that the normative data
never imports the optimizer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kneewalker.planning.human import gait_profile, torque_effort
from kneewalker.planning.optimize import GaitPlanner, optimize_gait
from kneewalker.walker import Biped
from kneewalker.walker.errors import InvalidArgumentError


@dataclass(frozen=True)
class TradeoffPoint:
    """One gait of :func:`human_tradeoff`: its weight, the gait, its gait profile scores (deg), its torque effort
    ((N m)^2, :func:`torque_effort`) and its peak stance-knee torque per kg of body mass (N m/kg)."""

    weight: float
    gait: object
    gps_phase: float
    gps_time: float
    torque_effort: float
    peak_knee_per_kg: float


def human_tradeoff(biped: Biped, weights, **options) -> list[TradeoffPoint]:
    """What human-likeness costs: the gait planned at each ``weights`` of the human cost (0: the torque cost
    alone), each warm-started from the one before, with ``options`` as :func:`kneewalker.planning.optimize_gait`'s.

    Raises:
        InvalidArgumentError: an empty or negative weight list (before any solve).
    """
    weights = [float(w) for w in weights]
    if not weights or any(not math.isfinite(w) or w < 0 for w in weights):
        raise InvalidArgumentError(f"weights must be finite numbers >= 0, got {weights}")
    planner = options.pop("planner", None) or GaitPlanner(biped)
    out, guess = [], options.pop("initial_guess", None)
    for weight in weights:
        cost = {"cost": "human", "human_weight": weight} if weight > 0 else {"cost": "torque"}
        gait = optimize_gait(biped, planner=planner, initial_guess=guess, **cost, **options)
        guess = gait
        phase, time_ = (gait_profile(gait, biped, m) for m in ("phase", "time"))
        out.append(TradeoffPoint(weight, gait, phase.gps, time_.gps, torque_effort(gait),
                                 float(np.abs(gait.grid_T[:, 1]).max() / biped.total_mass)))
    return out


__all__ = ["TradeoffPoint", "human_tradeoff"]
