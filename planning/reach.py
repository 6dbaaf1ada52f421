"""The walker's reach at touchdown: the longest step its joint ranges allow.

A periodic gait ends with both feet on the ground ``step_length`` apart, in a pose inside the joint ranges
(:class:`kneewalker.planning.gait_nlp.JointRanges`). The longest such step is a small NLP over that one pose:
maximise the foot-centre distance with the swing foot's lowest point on the ground and every relative angle
within its range. No dynamics enter, so it is an upper bound: a gait longer than the reach is infeasible,
and one close to it is pinned at touchdown (trailing knee at its flexion limit, thighs at their largest
angle), which makes its torques grow without bound and its solve slow (the default walker reaches 0.801 m, a
figure a test checks by enumerating poses with Pinocchio).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from kneewalker.planning.symbolic_walker import SymbolicWalker
from kneewalker.walker import Biped
from kneewalker.walker.errors import SolverError
from kneewalker.walker.fingerprint import LRUCache, body_fingerprint


@dataclass(frozen=True)
class Reach:
    """The longest step and the touchdown pose that makes it.

    Attributes:
        step_length: m, foot centre to foot centre, both feet on the ground.
        pose: rad, the relative angles (stance shank from vertical, stance knee, hip, swing knee) at touchdown.

    Example:
        >>> from kneewalker.planning import JointRanges, touchdown_reach
        >>> from kneewalker.walker import Biped
        >>> reach = touchdown_reach(Biped.default(), JointRanges().knee_flexion, JointRanges().thigh_angle)
        >>> isinstance(reach, Reach), bool(reach.step_length > 0.0)
        (True, True)
    """

    step_length: float
    pose: np.ndarray


#: Above this fraction of the reach a gait's touchdown pose is pinned by the ranges (the default walker: 0.78 m
#: and longer): warm restarts stall there and torques grow fast.
NEAR_REACH = 0.97

def pinned(step_length: float, reach: float) -> bool:
    """Whether a step (m) is close enough to the reach (m) that its touchdown pose is pinned (:data:`NEAR_REACH`)."""
    return step_length >= NEAR_REACH * reach


#: Reaches kept (walker fingerprint and ranges -> Reach).
MAX_CACHED = 32
_REACH: LRUCache[tuple, Reach] = LRUCache(MAX_CACHED)
#: Starting poses for the reach NLP, as fractions of each relative angle's range (lower to upper). The
#: longest step has the trailing knee at its flexion limit and the thighs wide apart; the other starts
#: guard against a local maximum on bodies with other proportions.
_STARTS = ((0.7, 0.1, 0.9, 0.1), (0.5, 0.5, 0.5, 0.5), (0.8, 0.3, 0.7, 0.3))


def pose_bounds(knee_flexion: tuple[float, float], thigh_angle: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Bounds (rad) on the relative angles (stance shank from vertical, stance knee, hip, swing knee) that
    the joint ranges impose: knee flexion is negative at the stance knee, positive at the swing knee."""
    knee_lo, knee_hi = knee_flexion
    hip_lo, hip_hi = thigh_angle
    return (np.array([-math.pi / 2, -knee_hi, hip_lo, knee_lo]),
            np.array([math.pi / 2, -knee_lo, hip_hi, knee_hi]))


def touchdown_reach(biped: Biped, knee_flexion: tuple[float, float], thigh_angle: tuple[float, float],
                    symbolic: SymbolicWalker | None = None) -> Reach:
    """The longest step with both feet on the ground and every joint inside the ranges (rad).

    Kept per body (:func:`~kneewalker.walker.fingerprint.body_fingerprint`) and ranges. ``symbolic``
    (``biped``'s) saves deriving it.

    Raises:
        SolverError: IPOPT found no touchdown pose inside the ranges from any start.

    Example:
        >>> from kneewalker.planning import JointRanges
        >>> from kneewalker.walker import Biped
        >>> ranges = JointRanges()
        >>> reach = touchdown_reach(Biped.default(), ranges.knee_flexion, ranges.thigh_angle)
        >>> bool(0.5 < reach.step_length < 1.5), reach.pose.shape  # m; the touchdown pose, rad
        (True, (4,))
    """
    key = (body_fingerprint(biped), tuple(map(float, knee_flexion)), tuple(map(float, thigh_angle)))
    cached = _REACH.get(key)
    if cached is not None:
        return cached
    sw = symbolic or SymbolicWalker(biped)
    q = ca.SX.sym("q", 4)
    foot = sw.swing_foot(q)
    step = foot[0] - sw.stance_foot_x(q)
    solver = ca.nlpsol("reach", "ipopt", {"x": q, "f": -step, "g": foot[1]},
                       {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.tol": 1e-10})
    lo, hi = pose_bounds(knee_flexion, thigh_angle)
    best = Reach(-math.inf, np.full(4, np.nan))
    for fractions in _STARTS:
        sol = solver(x0=lo + np.asarray(fractions) * (hi - lo), lbx=lo, ubx=hi, lbg=0.0, ubg=0.0)
        if solver.stats()["success"] and -float(sol["f"]) > best.step_length:
            best = Reach(-float(sol["f"]), np.array(sol["x"]).ravel())
            best.pose.setflags(write=False)  # shared through the cache
    if not best.step_length > 0.0:
        raise SolverError(f"{biped.urdf_path}: no pose puts both feet on the ground within knee flexion "
                          f"{np.degrees(knee_flexion).round(1).tolist()} deg and thigh angle "
                          f"{np.degrees(thigh_angle).round(1).tolist()} deg")
    _REACH.put(key, best)
    return best
