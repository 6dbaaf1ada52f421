"""Gait planning front ends: :class:`GaitPlanner` (reuses built solvers) and :func:`optimize_gait`."""

from __future__ import annotations

import math
import time
from concurrent.futures import Executor
from dataclasses import fields, replace
from typing import Any

import casadi as ca
import numpy as np

from kneewalker.planning.collocation import uniform_mesh
from kneewalker.planning.gait import Gait, GaitGrid, SolverReport
from kneewalker.planning.gait_nlp import (
    GaitNLP,
    GaitOptions,
    JointRanges,
    NLPSolution,
    Start,
    build_gait_nlp,
    make_solver,
    nodes_to_absolute,
    pieces_of,
    solve_gait_nlp,
)
from kneewalker.planning.reach import pinned, touchdown_reach
from kneewalker.planning.symbolic_walker import SymbolicWalker
from kneewalker.walker import Biped, validate
from kneewalker.walker.errors import InvalidArgumentError, SolverError
from kneewalker.walker.fingerprint import body_fingerprint
from kneewalker.walker.result import JOINTS

#: Refinement passes at most.
MAX_REFINEMENTS = 4
#: The refined mesh aims at this fraction of the tolerance (the error model is only a model; a smaller one
#: planned a little faster but moved transient figures of the study, see the changelog).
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


#: Bounds of :func:`gait_warnings`: how far (rad) the polynomials' knee flexion may dip below the joint range (the
#: fit, not the grid, is what is tracked), the fit's impact mismatch (rad, rad/s) and the share of the reach.
KNEE_DIP, MAX_FIT_MISMATCH, NEAR_REACH_SHARE = math.radians(0.5), 1.0, 0.95
#: The canonical mesh: uniform, this many segments. On one mesh every start tried reaches the same optimum (to
#: 1e-11 rad); what moved the default gait by up to 1.5e-2 rad was the first mesh and the tolerance, whose
#: refinements end on different meshes, each with its own discrete optimum.
CANONICAL_SEGMENTS = 48
#: rad: the replay tolerance the canonical refinement aims at when a looser one is asked, so that every
#: tolerance from it up gives one gait.
CANONICAL_TOLERANCE = 2e-6
#: rad: two gaits of the canonical mesh farther apart than this (largest |q| over the step) are distinct optima.
DISTINCT_OPTIMA = 1e-6
#: Optima within this share of the best cost are reported (``SolverReport.optima``).
NEAR_OPTIMAL = 0.01
#: The first meshes (segments) of the starts after the first, which uses ``GaitOptions.segments``.
START_MESHES = (16, 40, 20, 32, 24)
#: The multi-start's perturbations of the default guess: factors drawn uniformly within 1 +- this.
START_SPREAD = 0.15
#: N m per kg of body mass: a gait's joint torque above this is far beyond a body's range (a person's joint
#: moments in walking stay below about 2 N m/kg; the default gait peaks at 1.2).
MAX_TORQUE_PER_KG = 5.0


def gait_warnings(gait: Gait, joint_ranges: JointRanges | None = None, friction: float | None = None,
                  total_mass: float | None = None) -> list[str]:
    """The after-solve checks of ``gait`` that fail their bounds, in words (empty when none does).

    Checked: the polynomials' knee flexion against the joint range (less :data:`KNEE_DIP`), the friction ratio
    needed against 1 (or ``friction``), the fit's impact mismatch against :data:`MAX_FIT_MISMATCH`, the
    step length against :data:`NEAR_REACH_SHARE` of the walker's reach, and (with ``total_mass``, kg) the peak
    joint torque against :data:`MAX_TORQUE_PER_KG`.
    """
    c, ranges, out = gait.checks, joint_ranges or JointRanges(), []
    if c is None:
        return out
    peak = np.abs(gait.grid_T).max(axis=0)
    if total_mass is not None and peak.max() > MAX_TORQUE_PER_KG * total_mass:
        joint = JOINTS[int(np.argmax(peak))]
        out.append(f"the {joint} torque peaks at {peak.max():.0f} N m ({peak.max() / total_mass:.1f} N m/kg), far "
                   f"above a body's range ({MAX_TORQUE_PER_KG:g} N m/kg)")
    knee_lo = ranges.knee_flexion[0]
    if c.min_knee_flexion < knee_lo - KNEE_DIP:
        out.append(f"knee flexion {math.degrees(c.min_knee_flexion):.2f} deg is below the joint range's "
                   f"{math.degrees(knee_lo):.1f} deg" + (" (hyperextension)" if c.min_knee_flexion < 0 else ""))
    mu = 1.0 if friction is None else friction
    if c.max_friction_ratio > mu:
        out.append(f"the stance foot needs a friction ratio of {c.max_friction_ratio:.2f}, above {mu:g}")
    if c.fit_impact_mismatch > MAX_FIT_MISMATCH:
        out.append(f"the fit's impact mismatch {c.fit_impact_mismatch:.2f} is above {MAX_FIT_MISMATCH:g}: tracked "
                   "steps start far from the reference (--fit endpoints removes it)")
    reach = gait.solver.touchdown_reach
    if reach and gait.step_length > NEAR_REACH_SHARE * reach:
        out.append(f"the step is {100 * gait.step_length / reach:.0f}% of the reach at touchdown ({reach:.3f} m): "
                   "its pose is pinned by the joint ranges")
    return out


class GaitOptimizationError(SolverError):
    """IPOPT did not find the gait. Carries the solver's ``status`` and ``iterations``.

    Example:
        >>> from kneewalker.planning import GaitOptions, optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> try:
        ...     optimize_gait(biped, GaitOptions.similar(biped), max_iter=2)  # far too few iterations
        ... except GaitOptimizationError as exc:
        ...     print(exc.status, exc.iterations)
        Maximum_Iterations_Exceeded 2
    """

    def __init__(self, message: str, status: str, iterations: int):
        super().__init__(message)
        self.status = status
        self.iterations = iterations


class GaitPlanner:
    """Plans gaits for one walker, keeping its symbolic model and IPOPT solvers between calls.

    The symbolic pieces of the NLP are derived once per body and shared by every planner of it
    (:func:`kneewalker.planning.gait_nlp.pieces_of`); a planner keeps its IPOPT solvers per problem
    structure (method, segments, cost), so sweeps and warm-started re-solves only pay IPOPT's iterations.

    Example:
        Build the NLP apart from solving it, or do both in one call:

        >>> from kneewalker.planning import GaitOptions, GaitPlanner
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> planner = GaitPlanner(biped)
        >>> nlp = planner.build(GaitOptions.similar(biped))  # CasADi NLP: x is (600, 1) on the first mesh
        >>> planner.solve(nlp).status
        'Solve_Succeeded'
        >>> gait = planner.optimize(GaitOptions.similar(biped))  # with the mesh refinements; reuses the solvers
        >>> gait.solver.status, round(gait.step_time, 2)
        ('Solve_Succeeded', 0.88)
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

    def solve(self, nlp: GaitNLP, *, start: Start = "cold", max_iter: int = 500) -> NLPSolution:
        """Solve a built NLP with a cached solver of its structure (``start``: see :func:`make_solver`)."""
        key = (*nlp.structure(), start, max_iter)  # the structure includes which pieces run compiled
        t0 = time.perf_counter()
        if key not in self._solvers:
            self._solvers[key] = make_solver(nlp, start=start, max_iter=max_iter)
        setup = time.perf_counter() - t0
        solution = solve_gait_nlp(nlp, self._solvers[key])
        solution.setup_seconds = setup
        return solution

    def optimize(self, options: GaitOptions, initial_guess: Gait | None = None, pool: Executor | None = None
                 ) -> Gait:
        """Build, solve, fit and check, then refine the mesh until the replay error is below ``options.tolerance``.

        See :func:`optimize_gait`. Each refinement pass moves (and, if needed, adds) segments where the
        replay error says the transcription is least accurate, and restarts from the last gait. With an
        ``initial_guess`` (and no ``options.mesh``), the first pass starts on the guess's refined mesh.
        """
        options = options.validated()
        tolerance, refine, max_iter = options.tolerance, options.refine, options.max_iter
        reach = self.require_reach(options.step_length, options.joint_ranges)
        t_start = time.perf_counter()
        passes = 0
        solved: list[Gait] = []  # every pass's gait, for the report's segments and IPOPT iterations
        if options.virtual_constraint_degree is not None and initial_guess is None:
            # The constrained problem has little freedom and IPOPT does not find it from the generic
            # guess: start from the unconstrained passive-ankle gait, and refine the mesh on that
            # cheaper problem first.
            initial_guess = self._solve_once(replace(options, virtual_constraint_degree=None,
                                                     max_zero_dynamics_multiplier=None), None, max_iter, "cold")
            solved.append(initial_guess)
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
        multi = None
        if refine and options.canonical and initial_guess is None and options.mesh is None \
                and options.virtual_constraint_degree is None:
            gait, multi, tried = self._multi_start(options, max_iter, pool)
            solved += tried
            options = replace(options, segments=gait.segments, mesh=tuple(gait.mesh.tolist()))
            tolerance = min(tolerance, CANONICAL_TOLERANCE)
            continued = False
        else:
            first = "cold" if initial_guess is None or near_reach else "continuation"
            gait = self._solve_once(options, initial_guess, max_iter, first)
            solved.append(gait)
            # The first pass converged from the guess as a warm restart: the gait continues its guess's branch
            # (with virtual constraints and no guess, the guess is the unconstrained gait solved first).
            continued = first == "continuation" and not gait.solver.warm_failed
        # A failed continuation restart marks a gait whose solution moves a lot with the mesh too: its passes
        # start cold.
        restart = "cold" if near_reach or gait.solver.warm_failed else "refinement"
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
            solved.append(gait)
            if gait.solver.warm_failed:
                restart = "cold"
            passes += 1
        iterations = [g.solver.iterations for g in solved]
        gait.solver = replace(gait.solver, refinements=passes, replay_tolerance=tolerance if refine else None,
                              mesh=gait.mesh.tolist(), pass_segments=[g.segments for g in solved],
                              pass_iterations=iterations, iterations_total=sum(iterations),
                              total_seconds=time.perf_counter() - t_start,
                              passive_ankle=options.passive_ankle, touchdown_reach=reach, continued=continued,
                              starts=None if multi is None else options.starts, optima=multi)
        return gait

    def _multi_start(self, options: GaitOptions, max_iter: int, pool: Executor | None = None
                     ) -> tuple[Gait, list[dict[str, float]], list[Gait]]:
        """The best of ``options.starts`` starts on the canonical mesh, the distinct optima near it, every pass.

        Start 0 is the default guess on ``options.segments``; the others perturb the guess (:data:`START_SPREAD`,
        seeded by the start's index) on the first meshes of :data:`START_MESHES`. Each start is solved cold on
        its first mesh, then on the canonical one from there. With a ``pool``, starts 1 and on run on it
        (:func:`start_gait` in each worker) while start 0 runs here.
        """
        reached: list[Gait] = []
        tried: list[Gait] = []
        failure: GaitOptimizationError | None = None
        remote = [pool.submit(start_gait, str(self.biped.urdf_path), options, k) for k in range(1, options.starts)] \
            if pool is not None else []
        for k in range(1 if pool is not None else options.starts):
            try:
                first, gait = self._start(options, k, max_iter)
            except GaitOptimizationError as exc:  # a perturbed start that does not converge is one start fewer
                failure = exc
                continue
            tried += [first, gait]
            reached.append(gait)
        for future in remote:
            found = future.result()
            if found is None:
                continue
            first, gait = (Gait.from_dict(d) for d in found)
            tried += [first, gait]
            reached.append(gait)
        if not reached:
            raise failure
        reached.sort(key=lambda g: g.solver.objective)
        best = reached[0]
        near = [g for g in reached if g.solver.objective <= (1.0 + NEAR_OPTIMAL) * best.solver.objective]
        optima = [{"objective": float(near[group[0]].solver.objective),
                   "distance": gait_distance(near[group[0]], best), "starts": len(group)}
                  for group in distinct_optima(near)]
        return best, optima, tried

    def _start(self, options: GaitOptions, k: int, max_iter: int) -> tuple[Gait, Gait]:
        """Start ``k`` of the multi-start: (its gait on its first mesh, that gait solved on the canonical mesh)."""
        segments, scale = options.segments, options.guess_scale
        if k > 0:
            segments = START_MESHES[(k - 1) % len(START_MESHES)]
            scale = tuple((np.asarray(scale) * np.random.default_rng(k).uniform(
                1.0 - START_SPREAD, 1.0 + START_SPREAD, 3)).tolist())
        first = self._solve_once(replace(options, segments=segments, guess_scale=scale), None, max_iter, "cold")
        canonical = replace(options, segments=CANONICAL_SEGMENTS, mesh=tuple(uniform_mesh(CANONICAL_SEGMENTS)))
        return first, self._solve_once(canonical, first, max_iter, "refinement")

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

    def _solve_once(self, options: GaitOptions, initial_guess: Gait | None, max_iter: int, start: Start) -> Gait:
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
            GaitGrid(solution.nodes["t"], q_abs, v_abs, solution.nodes["u"]), step_time=options.step_time,
            step_length=options.step_length, method=options.method, cost=options.cost, segments=options.segments,
            urdf=str(self.biped.urdf_path), fit=options.fit,
            solver=SolverReport(status=solution.status, iterations=solution.iterations, seconds=solution.seconds,
                                build_seconds=nlp.build_seconds, setup_seconds=solution.setup_seconds,
                                objective=solution.objective, start=start, warm_failed=warm_failed,
                                variables=nlp.n_variables, constraints=nlp.n_constraints,
                                compiled_pieces=sum(nlp.native), pieces=len(nlp.native)))
        gait.solver_state = {"x": solution.x, "lam_x": solution.lam_x, "lam_g": solution.lam_g}
        gait.body = body_fingerprint(self.biped)
        gait.virtual_constraints = nlp.virtual_constraints(solution.x, solution.nodes)
        gait.check(self.biped)
        return gait


def gait_distance(a: Gait, b: Gait, samples: int = 401) -> float:
    """rad: the largest difference of two gaits' absolute angles over the step (their collocation interpolants at
    ``samples`` times; the shorter step's times)."""
    times = np.linspace(0.0, min(a.step_time, b.step_time), samples)
    return float(np.abs(a.interpolate(times)[0] - b.interpolate(times)[0]).max())


def distinct_optima(gaits: list[Gait], within: float = DISTINCT_OPTIMA) -> list[list[int]]:
    """The gaits grouped by optimum: indices whose gaits lie within ``within`` rad (:func:`gait_distance`) of
    their group's first, the groups in the order of their first gait."""
    groups: list[list[int]] = []
    for i, g in enumerate(gaits):
        home = next((group for group in groups if gait_distance(gaits[group[0]], g) <= within), None)
        if home is None:
            groups.append([i])
        else:
            home.append(i)
    return groups


#: The planners of the workers that run a multi-start's starts, by URDF (one per process, kept between starts).
_WORKER_PLANNERS: dict[str, GaitPlanner] = {}


def start_gait(urdf: str, options: GaitOptions, k: int) -> tuple[dict, dict] | None:
    """Start ``k`` of a multi-start in a worker process (a picklable task): its first and canonical gaits as
    dictionaries, or None if IPOPT did not converge from it."""
    planner = _WORKER_PLANNERS.get(urdf)
    if planner is None:
        planner = _WORKER_PLANNERS.setdefault(urdf, GaitPlanner(Biped.from_urdf(urdf)))
    try:
        first, gait = planner._start(options, k, options.max_iter)
    except GaitOptimizationError:
        return None
    return first.to_dict(), gait.to_dict()


def optimize_gait(biped: Biped, options: GaitOptions | None = None, *, initial_guess: Gait | None = None,
                  planner: GaitPlanner | None = None, pool: Executor | None = None, **overrides: Any) -> Gait:
    """Plan one periodic step of the walker by direct collocation and IPOPT.

    Args:
        biped: the walker.
        options: the problem and how to solve it (:class:`GaitOptions`, the one place its fields are documented);
            the defaults if None.
        initial_guess: warm start from a previous gait (with refinement, its mesh carries over).
        planner: a :class:`GaitPlanner` of ``biped`` to reuse its solvers (made if None).
        pool: an executor (``concurrent.futures``) that runs the multi-start's starts after the first
            (``options.starts``); None: all in this process.
        **overrides: fields of :class:`GaitOptions` to change (``step_length=0.6``, ``tolerance=2e-6``...);
            ``mesh`` sets ``segments`` to its length, and ``joint_ranges=None`` means the defaults.

    Returns:
        The :class:`Gait`, polynomial-fitted and checked with the numeric walker; ``solver.touchdown_reach``
        holds the walker's reach (m). Close to it (above about 97%) the touchdown pose is pinned by the joint
        ranges, and torques and solve time grow fast.

    Raises:
        InvalidArgumentError: before any solve, for an unknown option, a bad value, or a step length beyond the
            walker's reach at touchdown (:func:`kneewalker.planning.reach.touchdown_reach`).
        GaitOptimizationError: IPOPT did not converge (status and iterations attached).

    Example:
        >>> from kneewalker.walker import Biped
        >>> gait = optimize_gait(Biped.default(), step_length=0.5)
        >>> gait.step_time, gait.step_length  # s, m
        (0.88, 0.5)
        >>> bool(gait.checks.replay_error < 1e-5)  # rad: the numeric walker replays the plan
        True
    """
    return (planner or GaitPlanner(biped)).optimize(gait_options(options, **overrides), initial_guess, pool)


def gait_options(options: GaitOptions | None = None, **overrides: Any) -> GaitOptions:
    """``options`` (default :class:`GaitOptions`) with ``overrides`` applied, validated (InvalidArgumentError)."""
    names = {f.name for f in fields(GaitOptions)}
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise InvalidArgumentError(f"unknown gait option {unknown[0]!r}; the options are {', '.join(sorted(names))}")
    if overrides.get("joint_ranges", JointRanges()) is None:
        overrides["joint_ranges"] = JointRanges()
    if overrides.get("mesh") is not None:
        mesh = overrides["mesh"]
        overrides["mesh"] = tuple(validate.vector("mesh", mesh, int(np.size(mesh))).tolist())
        overrides["segments"] = len(overrides["mesh"])
    return replace(options or GaitOptions(), **overrides).validated()
