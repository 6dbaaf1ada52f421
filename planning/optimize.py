"""Gait planning front ends: :class:`GaitPlanner` (reuses built solvers) and :func:`optimize_gait`."""

from __future__ import annotations

import time

import casadi as ca

from kneewalker.planning.gait import Gait
from kneewalker.planning.gait_nlp import (
    GaitNLP,
    GaitOptions,
    JointRanges,
    NLPSolution,
    build_gait_nlp,
    make_solver,
    nodes_to_absolute,
    solve_gait_nlp,
)
from kneewalker.planning.symbolic_walker import SymbolicWalker
from kneewalker.walker import Biped
from kneewalker.walker.defaults import DEFAULT_STEP_LENGTH, DEFAULT_STEP_TIME
from kneewalker.walker.errors import SolverError


class GaitOptimizationError(SolverError):
    """IPOPT did not find the gait. Carries the solver's ``status`` and ``iterations``."""

    def __init__(self, message: str, status: str, iterations: int):
        super().__init__(message)
        self.status = status
        self.iterations = iterations


class GaitPlanner:
    """Plans gaits for one walker, keeping its symbolic model and IPOPT solvers between calls.

    Building the solver (CasADi derivatives) costs about as much as a cold
    solve; a planner pays it once per problem structure (method, segments,
    cost), so sweeps and warm-started re-solves only pay IPOPT's iterations.
    """

    def __init__(self, biped: Biped):
        self.biped = biped
        self.symbolic = SymbolicWalker(biped)
        self._solvers: dict[tuple, ca.Function] = {}

    def build(self, options: GaitOptions, initial_guess: Gait | None = None) -> GaitNLP:
        """Build (but do not solve) the NLP of ``options``."""
        return build_gait_nlp(self.biped, options, initial_guess, self.symbolic)

    def solve(self, nlp: GaitNLP, *, warm: bool = False, max_iter: int = 500) -> NLPSolution:
        """Solve a built NLP with a cached solver of its structure."""
        key = (*nlp.structure(), warm, max_iter)
        t0 = time.perf_counter()
        if key not in self._solvers:
            self._solvers[key] = make_solver(nlp, warm=warm, max_iter=max_iter)
        setup = time.perf_counter() - t0
        solution = solve_gait_nlp(nlp, self._solvers[key])
        solution.setup_seconds = setup
        return solution

    def optimize(self, options: GaitOptions, initial_guess: Gait | None = None, max_iter: int = 500) -> Gait:
        """Build, solve, fit and check; see :func:`optimize_gait`."""
        options = options.validated()
        nlp = self.build(options, initial_guess)
        solution = self.solve(nlp, warm=initial_guess is not None, max_iter=max_iter)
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
                    "objective": solution.objective,
                    "variables": nlp.n_variables, "constraints": nlp.n_constraints})
        gait.solver_state = {"x": solution.x, "lam_x": solution.lam_x, "lam_g": solution.lam_g}
        gait.check(self.biped)
        return gait


def optimize_gait(biped: Biped, *, step_time: float = DEFAULT_STEP_TIME,
                  step_length: float = DEFAULT_STEP_LENGTH, cost: str = "torque",
                  method: str = "hermite-simpson", segments: int = 24,
                  torque_limits: tuple[float, float, float, float] | None = None,
                  joint_ranges: JointRanges | None = None, initial_guess: Gait | None = None,
                  planner: GaitPlanner | None = None, max_iter: int = 500, fit: str = "least-squares") -> Gait:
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
        torque_limits: optional (ankle, stance knee, hip, swing knee) bounds, N m.
        joint_ranges: human ranges (:class:`JointRanges`); None for the defaults.
        initial_guess: warm start from a previous gait.
        planner: a :class:`GaitPlanner` of ``biped`` to reuse its solvers (made if None).
        max_iter: IPOPT iteration limit.
        fit: polynomial fit, "least-squares" (the paper's, default) or "endpoints"
            (through the periodic impact states exactly; see :meth:`Gait.from_grid`).

    Returns:
        The :class:`Gait`, polynomial-fitted and checked with the numeric walker.

    Raises:
        InvalidArgumentError: before any solve, for a bad argument.
        GaitOptimizationError: IPOPT did not converge (status and iterations attached).
    """
    options = GaitOptions(step_time=step_time, step_length=step_length, cost=cost, method=method,
                          segments=segments, torque_limits=torque_limits,
                          joint_ranges=joint_ranges or JointRanges(), fit=fit).validated()
    return (planner or GaitPlanner(biped)).optimize(options, initial_guess, max_iter)
