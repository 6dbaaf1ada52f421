"""Families of gaits by continuation over step length or walking speed: predict, then correct.

Each member is corrected by IPOPT from a prediction made from the members before it, as in numerical
continuation (Allgower and Georg, "Numerical Continuation Methods"):

* the gait: the secant extrapolation of the last two members in the step's phase;
* the mesh: the last member's error constants (:func:`error_constants`) times their growth
  since the one before, so that a member whose transcription gets harder (towards the reach at touchdown,
  :mod:`kneewalker.planning.reach`) starts on a mesh fine enough for it instead of needing extra passes.
  Both once the last two members were each reached by a warm restart from the one before (one smooth branch);
  until then the last member is the guess and its mesh is carried over, as :meth:`GaitPlanner.optimize` does.

On the default walker, 0.55 -> 0.80 m in six members: the 0.80 m member (99.9% of the reach) took three
refinement passes on the carried mesh and one on the predicted one (232 IPOPT iterations against 104).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from kneewalker.planning.gait import Gait, GaitGrid
from kneewalker.planning.gait_nlp import REPLAY_TOLERANCE, GaitOptions, JointRanges
from kneewalker.planning.optimize import (
    CARRY_MARGIN,
    LOCAL_ORDER,
    GaitPlanner,
    error_constants,
    optimize_gait,
    refined_mesh,
)
from kneewalker.walker import Biped, validate
from kneewalker.walker.defaults import DEFAULT_STEP_LENGTH, DEFAULT_STEP_TIME
from kneewalker.walker.errors import InvalidArgumentError

#: Largest growth of a segment's error constant predicted per continuation step (32: half-width segments
#: there, for Hermite-Simpson): a constant small by chance in the member before must not blow the mesh up.
MAX_GROWTH = 32.0


def predicted_errors(previous_mesh: np.ndarray, previous_errors: np.ndarray, last_mesh: np.ndarray,
                     last_errors: np.ndarray, ratio: float, order: int = 5) -> np.ndarray:
    """The replay errors (rad) the next member should have on the last member's mesh.

    Each of the last member's error constants (:func:`error_constants`) is multiplied by its growth since the
    member before (that member's constant at the same phase), at most :data:`MAX_GROWTH` and never below 1
    (an error constant that falls may have fallen by chance), raised to ``ratio``: the next parameter step
    over the last one. Meshes are fractions of the step time.
    """
    c_last = error_constants(last_mesh, last_errors, order)
    c_prev = error_constants(previous_mesh, previous_errors, order)
    knots_prev = np.concatenate(([0.0], np.cumsum(previous_mesh)))
    middles = np.cumsum(last_mesh) - 0.5 * last_mesh
    at = np.clip(np.searchsorted(knots_prev, middles) - 1, 0, len(previous_mesh) - 1)
    growth = np.clip(c_last / c_prev[at], 1.0, MAX_GROWTH) ** max(ratio, 0.0)
    return np.asarray(last_errors) * growth


def predicted_mesh(previous: Gait, last: Gait, ratio: float, tolerance: float = REPLAY_TOLERANCE) -> np.ndarray:
    """The mesh (fractions of the step time) the next member should need: :func:`refined_mesh` for its
    :func:`predicted_errors`, to ``CARRY_MARGIN`` of ``tolerance`` (rad), as a carried mesh is refined."""
    order = LOCAL_ORDER[last.method]
    errors = predicted_errors(previous.mesh, np.asarray(previous.checks.segment_replay_errors), last.mesh,
                              np.asarray(last.checks.segment_replay_errors), ratio, order)
    return refined_mesh(last.mesh, errors, CARRY_MARGIN * tolerance, order)


def predicted_guess(previous: Gait, last: Gait, ratio: float, step_length: float, step_time: float) -> Gait:
    """The secant prediction of the next member (m, s): ``last`` plus ``ratio`` times its change since
    ``previous``, in the step's phase (angles and torques at the same fraction of the step, rates per step),
    on ``last``'s grid. Not a solution: a start for the next solve.
    """
    phase = last.grid_t / last.step_time
    q_prev, v_prev, T_prev = previous.interpolate(phase * previous.step_time)
    q = last.grid_q + ratio * (last.grid_q - q_prev)
    per_step = last.grid_v * last.step_time + ratio * (last.grid_v * last.step_time - v_prev * previous.step_time)
    T = last.grid_T + ratio * (last.grid_T - T_prev)
    guess = Gait.from_grid(GaitGrid(phase * step_time, q, per_step / step_time, T), step_time=step_time,
                           step_length=step_length, method=last.method, cost=last.cost, segments=last.segments,
                           urdf=last.urdf, fit=last.fit)
    guess.virtual_constraints = last.virtual_constraints  # its Bézier coefficients start the next solve
    return guess


def optimize_gaits(biped: Biped, step_lengths: Sequence[float] | None = None, *,
                   speeds: Sequence[float] | None = None, planner: GaitPlanner | None = None,
                   on_member: Callable[[int, float, float], None] | None = None, **options) -> list[Gait]:
    """A family of gaits by continuation over step lengths or walking speeds: each solve starts from a
    prediction made from the members before it (see the module's docstring).

    Args:
        biped: the walker.
        step_lengths: m, at the given ``step_time`` (the speed grows with the length), in the order to solve
            them: a continuation walks them one by one, so neighbouring values make each solve cheap.
        speeds: m/s instead, at the given ``step_length``: each member's step time is step length / speed.
        planner: reused across the family (made if None).
        on_member: called before each member's solve with its index, step length (m) and step time (s), once
            every member has been checked (for progress).
        options: as :func:`optimize_gait` (step time or length, cost, refinement, an ``initial_guess`` for the
            first member...).

    Returns:
        The gaits, in the order asked; ``solver.predicted`` says which started from the predictions.

    Raises:
        InvalidArgumentError: not exactly one of ``step_lengths`` and ``speeds``, an empty or bad list, a step
            time out of range or a step length beyond the reach (before any solve).
        GaitOptimizationError: a member did not converge (the status and the step length are named).

    Example:
        >>> from kneewalker.walker import Biped
        >>> gaits = optimize_gaits(Biped.default(), [0.50, 0.55])  # m: each solve starts from the one before
        >>> [round(g.step_length, 2) for g in gaits]
        [0.5, 0.55]
    """
    if (step_lengths is None) == (speeds is None):
        raise InvalidArgumentError("give exactly one of step_lengths (m) and speeds (m/s)")
    if "mesh" in options:
        raise InvalidArgumentError("a family predicts each member's mesh: give segments, not mesh")
    if step_lengths is not None:
        parameters = [validate.bounded("step length", x, validate.MAX_STEP_LENGTH) for x in step_lengths]
        step_time = validate.bounded("step_time", options.pop("step_time", DEFAULT_STEP_TIME), validate.MAX_STEP_TIME)
        members = [(x, step_time) for x in parameters]
    else:
        length = validate.bounded("step_length", options.pop("step_length", DEFAULT_STEP_LENGTH),
                                  validate.MAX_STEP_LENGTH)
        if "step_time" in options:
            raise InvalidArgumentError("speeds set each member's step time (step length / speed): give "
                                       "step_length, not step_time")
        parameters = [validate.positive("speed", v) for v in speeds]
        members = [(length, validate.bounded(f"step time (step length {length:g} m / speed {v!r} m/s)", length / v,
                                             validate.MAX_STEP_TIME)) for v in parameters]
    if not members:
        raise InvalidArgumentError(f"{'step_lengths' if speeds is None else 'speeds'} must hold at least one value")
    planner = planner or GaitPlanner(biped)
    ranges = GaitOptions(joint_ranges=options.get("joint_ranges") or JointRanges()).validated().joint_ranges
    for length, _ in members:  # every member checked before the first solve
        planner.require_reach(length, ranges)
    guess = options.pop("initial_guess", None)
    refine = options.get("refine", True)
    tolerance = options.get("tolerance", REPLAY_TOLERANCE)
    family: list[Gait] = []
    for index, (length, step_time) in enumerate(members):
        if on_member is not None:
            on_member(index, length, step_time)
        mesh, predicted = None, False
        # The secant needs the family on one smooth branch: the last two members each converged as a warm
        # restart from their guess (``solver.continued``). The first member's guess is the caller's or, with
        # virtual constraints, its own unconstrained gait, which counts too (it saved 68 iterations there).
        # After a jump (a failed restart, seen with the Lagrangian cost) the secant extrapolated across it:
        # 615 IPOPT iterations over four members instead of 522.
        if len(family) >= 2 and family[-1].solver.continued and family[-2].solver.continued:
            predicted = True
            step = parameters[index - 1] - parameters[index - 2]
            ratio = (parameters[index] - parameters[index - 1]) / step if step else 0.0
            guess = predicted_guess(family[-2], family[-1], ratio, length, step_time)
            if refine:
                mesh = predicted_mesh(family[-2], family[-1], ratio, tolerance)
        elif family:
            guess = family[-1]
        family.append(optimize_gait(biped, step_length=length, step_time=step_time, planner=planner,
                                    initial_guess=guess, mesh=mesh, **options))
        family[-1].solver.predicted = predicted
    return family
