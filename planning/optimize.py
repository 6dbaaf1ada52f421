"""Gait planning front ends: :class:`GaitPlanner` (reuses built solvers) and :func:`optimize_gait`."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import replace

import casadi as ca
import numpy as np

from kneewalker.planning.gait import Gait
from kneewalker.planning.gait_nlp import (
    GaitNLP,
    GaitOptions,
    JointRanges,
    NLPSolution,
    build_gait_nlp,
    make_solver,
    nodes_to_absolute,
    pieces_of,
    solve_gait_nlp,
)
from kneewalker.planning.reach import pinned, touchdown_reach
from kneewalker.planning.symbolic_walker import SymbolicWalker
from kneewalker.walker import Biped, validate
from kneewalker.walker.defaults import DEFAULT_STEP_LENGTH, DEFAULT_STEP_TIME
from kneewalker.walker.errors import InvalidArgumentError, SolverError

#: rad, the replay error the refined mesh must reach (a segment's landing error, :func:`replay_errors`).
REPLAY_TOLERANCE = 1e-5
#: Refinement passes at most.
MAX_REFINEMENTS = 4
#: The refined mesh aims at this fraction of the tolerance (the error model is only a model). 0.35 planned
#: eight configurations 4-9% faster, but with the node fit of earlier releases moved transient figures of the
#: study a lot (CTM's unlimited peak ankle torque 28.6 -> 50.1 N m, a spike just before touchdown) for a gait no
#: more accurate: kept at 0.5.
SAFETY = 0.5


#: A mesh carried over to a neighbouring gait is refined for this fraction of the tolerance.
CARRY_MARGIN = 0.5
#: IPOPT iterations a restart gets before it is retried with the cold settings (restarts take 15-30).
WARM_MAX_ITER = 50


#: Local order of each method's landing error in the segment width: C h^order.
LOCAL_ORDER = {"hermite-simpson": 5, "trapezoid": 3}


def error_constants(mesh: np.ndarray, errors: np.ndarray, order: int = 5) -> np.ndarray:
    """Each segment's C in its error model C h^order (rad per step fraction^order, :func:`refined_mesh`): the
    largest of its own and its two neighbours' errors over width^order (``mesh``: fractions of the step)."""
    padded = np.pad(np.maximum(errors, 1e-16) / mesh**order, 1, mode="edge")
    return np.maximum(np.maximum(padded[:-2], padded[1:-1]), padded[2:])


def refined_mesh(mesh: np.ndarray, errors: np.ndarray, tolerance: float, order: int = 5) -> np.ndarray:
    """A mesh whose segments should each replay within ``tolerance``, from the errors of ``mesh``.

    The model: a segment of width h errs by C h^order (5 for Hermite-Simpson), C piecewise constant
    over the old segments. The new widths make C w^order = SAFETY x tolerance everywhere,
    equidistributed, with as many segments as that needs (never fewer than before).

    A segment's C is the largest of its own and its two neighbours': the landing error is the largest
    |component| of a signed vector, which can nearly cancel in one segment while the solution's
    derivatives, which set C, vary smoothly. Without this the default gait's coarse mesh widened
    segments whose error was small by chance, and the refined mesh missed by 3x there.
    """
    constant = error_constants(mesh, errors, order)
    width = (SAFETY * tolerance / constant) ** (1.0 / order)  # fraction of the step a new segment may span
    density = 1.0 / width
    knots = np.concatenate(([0.0], np.cumsum(mesh)))
    cumulative = np.concatenate(([0.0], np.cumsum(density * mesh)))
    count = max(len(mesh), int(math.ceil(cumulative[-1])))
    targets = np.linspace(0.0, cumulative[-1], count + 1)
    new_knots = np.interp(targets, cumulative, knots)
    new_knots[0], new_knots[-1] = 0.0, 1.0
    out = np.diff(new_knots)
    return out / out.sum()


def bisected(mesh: np.ndarray, split: np.ndarray) -> np.ndarray:
    """``mesh`` with every segment where ``split`` is true cut in two equal halves (its error drops about 32x
    for Hermite-Simpson: unlike moving knots, it cannot make another segment worse)."""
    out = np.concatenate([[w / 2, w / 2] if cut else [w] for w, cut in zip(mesh, split, strict=True)])
    return out / out.sum()


class GaitOptimizationError(SolverError):
    """IPOPT did not find the gait. Carries the solver's ``status`` and ``iterations``."""

    def __init__(self, message: str, status: str, iterations: int):
        super().__init__(message)
        self.status = status
        self.iterations = iterations


class GaitPlanner:
    """Plans gaits for one walker, keeping its symbolic model and IPOPT solvers between calls.

    The symbolic pieces of the NLP are derived once per body and shared by every planner of it
    (:func:`kneewalker.planning.gait_nlp.pieces_of`); a planner keeps its IPOPT solvers per problem
    structure (method, segments, cost), so sweeps and warm-started re-solves only pay IPOPT's iterations.
    """

    def __init__(self, biped: Biped, compiled: bool = True):
        """Args:
            biped: the walker.
            compiled: use the NLP pieces compiled to C once they are (compiled in the background once
                used enough, and cached on disk: :mod:`kneewalker.planning.native_stages`); False keeps
                every evaluation in CasADi's virtual machine.
        """
        self.biped = biped
        self.compiled = compiled
        self._solvers: dict[tuple, ca.Function] = {}

    @property
    def symbolic(self) -> SymbolicWalker:
        """The walker's symbolic twin, shared with every planner of the same body (:func:`pieces_of`)."""
        return pieces_of(self.biped).symbolic

    def build(self, options: GaitOptions, initial_guess: Gait | None = None) -> GaitNLP:
        """Build (but do not solve) the NLP of ``options``."""
        return build_gait_nlp(self.biped, options, initial_guess, None, self.compiled)

    def solve(self, nlp: GaitNLP, *, start: str = "cold", max_iter: int = 500) -> NLPSolution:
        """Solve a built NLP with a cached solver of its structure (``start``: see :func:`make_solver`)."""
        key = (*nlp.structure(), start, max_iter)  # the structure includes which pieces run compiled
        t0 = time.perf_counter()
        if key not in self._solvers:
            self._solvers[key] = make_solver(nlp, start=start, max_iter=max_iter)
        setup = time.perf_counter() - t0
        solution = solve_gait_nlp(nlp, self._solvers[key])
        solution.setup_seconds = setup
        return solution

    def optimize(self, options: GaitOptions, initial_guess: Gait | None = None, max_iter: int = 500,
                 refine: bool = True, tolerance: float = REPLAY_TOLERANCE) -> Gait:
        """Build, solve, fit and check, then refine the mesh until the replay error is below ``tolerance``.

        See :func:`optimize_gait`. Each refinement pass moves (and, if needed, adds) segments where the
        replay error says the transcription is least accurate, and restarts from the last gait. With an
        ``initial_guess`` (and no ``options.mesh``), the first pass starts on the guess's refined mesh.
        """
        options = options.validated()
        tolerance = validate.positive("tolerance", tolerance)
        reach = self.require_reach(options.step_length, options.joint_ranges)
        t_start = time.perf_counter()
        total = passes = 0
        if options.virtual_constraint_degree is not None and initial_guess is None:
            # The constrained problem has little freedom and IPOPT does not find it from the generic
            # guess: start from the unconstrained passive-ankle gait, and refine the mesh on that
            # cheaper problem first.
            initial_guess = self._solve_once(replace(options, virtual_constraint_degree=None,
                                                     max_zero_dynamics_multiplier=None), None, max_iter, "cold")
            total += initial_guess.solver["iterations"]
            if refine and initial_guess.checks.replay_error > tolerance:
                mesh = self._refined(initial_guess, tolerance)
                if len(mesh) <= validate.MAX_SEGMENTS:
                    options = replace(options, segments=len(mesh), mesh=tuple(mesh))
                    passes += 1
        elif refine and initial_guess is not None and initial_guess.method == options.method and options.mesh is None:
            # A refined mesh carries over: a neighbouring gait needs about the same one. It is refined further,
            # to CARRY_MARGIN of the tolerance by the neighbour's own errors, so that one pass usually meets the
            # tolerance (+5% step length on the default walker: 1 pass of 24 iterations instead of 2 of 46).
            mesh = initial_guess.mesh
            if initial_guess.checks is not None and initial_guess.checks.segment_replay_errors:
                mesh = self._refined(initial_guess, CARRY_MARGIN * tolerance)
            options = replace(options, segments=len(mesh), mesh=tuple(mesh))
        # Near the reach the touchdown pose is pinned by the ranges and the active set there moves with the step
        # length and the mesh: warm restarts stall (0.75 -> 0.80 m: 50 iterations lost, then the cold retry), so
        # every pass starts cold from the guess.
        near_reach = pinned(options.step_length, reach)
        first = "cold" if initial_guess is None or near_reach else "continuation"
        gait = self._solve_once(options, initial_guess, max_iter, first)
        total += gait.solver["iterations"]
        # The first pass converged from the guess as a warm restart: the gait continues its guess's branch (with
        # virtual constraints and no guess, the guess is the unconstrained gait solved first).
        continued = first == "continuation" and not gait.solver["warm_failed"]
        # A failed continuation restart marks a gait whose solution moves a lot with the mesh too: its passes
        # start cold.
        restart = "cold" if near_reach or gait.solver["warm_failed"] else "refinement"
        moved = False
        while refine and gait.checks.replay_error > tolerance and passes < MAX_REFINEMENTS:
            mesh = self._refined(gait, tolerance)
            if len(mesh) == gait.segments:
                if moved:  # moving the knots did not get there once: split the segments that miss
                    mesh = bisected(gait.mesh, np.asarray(gait.checks.segment_replay_errors) > SAFETY * tolerance)
                moved = True
            if len(mesh) > validate.MAX_SEGMENTS:
                break
            options = replace(options, segments=len(mesh), mesh=tuple(mesh))
            # The same problem on a new mesh: a restart with a smaller barrier parameter than a continuation's.
            # Once it has failed for this gait, the later passes start with the cold settings.
            gait = self._solve_once(options, gait, max_iter, restart)
            total += gait.solver["iterations"]
            if gait.solver["warm_failed"]:
                restart = "cold"
            passes += 1
        gait.solver.update({"refinements": passes, "replay_tolerance": tolerance if refine else None,
                            "mesh": gait.mesh.tolist(), "iterations_total": total,
                            "total_seconds": time.perf_counter() - t_start,
                            "passive_ankle": options.passive_ankle, "touchdown_reach": reach,
                            "continued": continued})
        return gait

    def require_reach(self, step_length: float, ranges: JointRanges) -> float:
        """The walker's reach at touchdown within ``ranges`` (m, :func:`touchdown_reach`), once checked that
        ``step_length`` (m) is within it.

        Raises:
            InvalidArgumentError: ``step_length`` is beyond the reach: no gait can land there.
        """
        reach = touchdown_reach(self.biped, ranges.knee_flexion, ranges.thigh_angle, self.symbolic).step_length
        if step_length > reach:
            knee, thigh = np.degrees(ranges.knee_flexion), np.degrees(ranges.thigh_angle)
            raise InvalidArgumentError(
                f"step length {step_length:g} m is beyond the reach of {self.biped.urdf_path.name} at touchdown, "
                f"{reach:.4f} m with knee flexion {knee[0]:g} to {knee[1]:g} deg and thigh angle {thigh[0]:g} to "
                f"{thigh[1]:g} deg: no gait can land there")
        return reach

    def _refined(self, gait: Gait, tolerance: float) -> np.ndarray:
        """The mesh the replay errors of ``gait`` ask for (see :func:`refined_mesh`)."""
        errors = np.asarray(gait.checks.segment_replay_errors)
        return refined_mesh(gait.mesh, errors, tolerance, LOCAL_ORDER[gait.method])

    def _solve_once(self, options: GaitOptions, initial_guess: Gait | None, max_iter: int, start: str) -> Gait:
        """One solve on one mesh; ``start``: IPOPT's settings (:data:`STARTS`; a restart needs a guess)."""
        nlp = self.build(options, initial_guess)
        warm = start != "cold"
        if not warm:
            nlp = replace(nlp, lam_x0=None, lam_g0=None)
        solution = self.solve(nlp, start=start, max_iter=min(max_iter, WARM_MAX_ITER) if warm else max_iter)
        warm_failed = warm and not solution.success
        if warm_failed:
            # A restart with a small barrier parameter stalls when the active set moves (seen at a 0.75 -> 0.80 m
            # continuation step): solve again from the same point with the cold settings and no multipliers.
            stalled = solution.iterations
            solution = self.solve(replace(nlp, lam_x0=None, lam_g0=None), start="cold", max_iter=max_iter)
            solution.iterations += stalled
        if not solution.success:
            raise GaitOptimizationError(
                f"gait optimization failed: IPOPT status {solution.status} after {solution.iterations} iterations "
                f"(step time {options.step_time} s, step length {options.step_length} m, cost {options.cost})",
                solution.status, solution.iterations)
        q_abs, v_abs = nodes_to_absolute(solution.nodes)
        gait = Gait.from_grid(
            step_time=options.step_time, step_length=options.step_length, t=solution.nodes["t"], q=q_abs, v=v_abs,
            T=solution.nodes["u"], method=options.method, cost=options.cost, segments=options.segments,
            urdf=str(self.biped.urdf_path), fit=options.fit,
            solver={"status": solution.status, "iterations": solution.iterations, "seconds": solution.seconds,
                    "build_seconds": nlp.build_seconds, "setup_seconds": solution.setup_seconds,
                    "objective": solution.objective, "start": start, "warm_failed": warm_failed,
                    "variables": nlp.n_variables, "constraints": nlp.n_constraints,
                    "compiled_pieces": sum(nlp.native), "pieces": len(nlp.native)})
        gait.solver_state = {"x": solution.x, "lam_x": solution.lam_x, "lam_g": solution.lam_g}
        gait.virtual_constraints = nlp.virtual_constraints(solution.x, solution.nodes)
        gait.check(self.biped)
        return gait


def optimize_gait(biped: Biped, *, step_time: float = DEFAULT_STEP_TIME,
                  step_length: float = DEFAULT_STEP_LENGTH, cost: str = "torque",
                  method: str = "hermite-simpson", segments: int = 24,
                  torque_limits: tuple[float, float, float, float] | None = None,
                  joint_ranges: JointRanges | None = None, initial_guess: Gait | None = None,
                  planner: GaitPlanner | None = None, max_iter: int = 500, fit: str = "least-squares",
                  refine: bool = True, tolerance: float = REPLAY_TOLERANCE, passive_ankle: bool = False,
                  virtual_constraint_degree: int | None = None,
                  max_zero_dynamics_multiplier: float | None = None, mesh: Sequence[float] | None = None) -> Gait:
    """Plan one periodic step of the walker by direct collocation and IPOPT.

    Args:
        biped: the walker.
        step_time: s, duration of a step (paper: 0.88).
        step_length: m, foot-centre distance at touchdown (paper's slow walk: 0.55).
        cost: "torque" (integral of |T|^2, the default) or "lagrangian" (the
            paper's integral of L^2 plus a torque regularization). The default
            is "torque": with the human joint ranges it gives a human-looking
            gait with peak torques near the paper's (about 105 N m at the
            stance knee), while the regularized Lagrangian cost keeps the knees
            bent throughout (lower potential energy) at peak torques near 180 N m.
        method: "hermite-simpson" (default) or "trapezoid".
        segments: number of collocation segments.
        mesh: the first pass's segment widths as fractions of the step time, summing to 1 (their number
            replaces ``segments``); uniform if None. Refinement moves and adds segments from there.
        torque_limits: optional (ankle, stance knee, hip, swing knee) bounds, N m.
        joint_ranges: human ranges (:class:`JointRanges`); None for the defaults.
        initial_guess: warm start from a previous gait.
        planner: a :class:`GaitPlanner` of ``biped`` to reuse its solvers (made if None).
        max_iter: IPOPT iteration limit.
        fit: polynomial fit, "least-squares" (the paper's, default) or "endpoints"
            (through the periodic impact states exactly; see :meth:`Gait.from_grid`).
        refine: refine the mesh (segments moved and added where the transcription errs most) until
            every segment replays within ``tolerance`` with the numeric walker.
        tolerance: rad, the replay error to reach (default 1e-5).
        passive_ankle: the ankle torque fixed at exactly 0 at every node (an underactuated walker).
        virtual_constraint_degree: with ``passive_ankle``, also make the gait satisfy virtual constraints
            of this Bézier degree (6 is the usual choice) in the hip-over-foot phase, for
            :class:`kneewalker.control.HybridZeroDynamics`; the gait's ``virtual_constraints`` holds them.
        max_zero_dynamics_multiplier: with virtual constraints, a stability-aware gait: the restricted
            Poincaré multiplier of its zero dynamics at most this (in (0, 1]; the NLP's trapezoid estimate,
            :func:`kneewalker.control.zero_dynamics_orbit` measures it after).

    Returns:
        The :class:`Gait`, polynomial-fitted and checked with the numeric walker; ``solver["touchdown_reach"]``
        holds the walker's reach (m). Close to it (above about 97%) the touchdown pose is pinned by the joint
        ranges, and torques and solve time grow fast.

    Raises:
        InvalidArgumentError: before any solve, for a bad argument, or a step length beyond the walker's
            reach at touchdown (:func:`kneewalker.planning.reach.touchdown_reach`).
        GaitOptimizationError: IPOPT did not converge (status and iterations attached).
    """
    widths = None if mesh is None else tuple(validate.vector("mesh", mesh, int(np.size(mesh))).tolist())
    options = GaitOptions(step_time=step_time, step_length=step_length, cost=cost, method=method,
                          segments=segments if widths is None else len(widths), torque_limits=torque_limits,
                          joint_ranges=joint_ranges or JointRanges(), fit=fit, passive_ankle=passive_ankle,
                          virtual_constraint_degree=virtual_constraint_degree,
                          max_zero_dynamics_multiplier=max_zero_dynamics_multiplier,
                          mesh=widths).validated()
    return (planner or GaitPlanner(biped)).optimize(options, initial_guess, max_iter, refine, tolerance)
