"""The periodic gait over two contact domains, double support then single support: build the NLP, then solve it.

One step of the walker (relative coordinates, SI units) is two domains of :mod:`kneewalker.walker.domains`:

1. **double support**, for ``double_support`` of the step: the swing foot's strike ended in it (the KKT holds
   both feet, :meth:`kneewalker.walker.Biped.impact` with ``into="double"``) and the legs were relabeled; both
   discs roll, five torques act (the fifth the trailing foot's ankle: its push-off), both feet are pushed, never
   pulled, and stay inside the friction cone if there is one (the strike itself, with the swing foot arriving at
   ``touchdown_speed``, pulls the trailing foot by a little: it is held within a quarter of the separation threshold,
   :data:`kneewalker.walker.domains.double_support.SEPARATION_SPEED`);
2. **single support**, for the rest: the trailing foot lifted off (the state carries over unchanged) and swings
   through to the next strike, with every condition of the one-domain gait (:mod:`kneewalker.planning.gait_nlp`:
   clearance, joint ranges, step length, touchdown).

Each domain is a Hermite-Simpson (or trapezoid) collocation on its own uniform mesh, from the pieces of
:mod:`kneewalker.planning.gait_stages` (the single-support pieces are the one-domain gait's own). A double-support
node holds q, v, a, the 5 torques and the trailing foot's force; its rows are the constrained dynamics and the
trailing disc's rolling at the acceleration level, and at the position and velocity levels at every knot after the
first (alone, the acceleration level lets the discretization drift the foot off the ground). The trailing foot lifts
off where its normal force reaches 0. The cost is the torque cost of both domains (all five torques) over the step,
with the human cost's time-normalised deviation from the class's curves if asked.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np
import pinocchio as pin

from kneewalker.planning.collocation import CollocationLayout, node_times, uniform_mesh
from kneewalker.planning.gait import Gait, SolverReport
from kneewalker.planning.gait_nlp import (
    GaitOptions,
    IterationReport,
    human_weight_scale,
    ipopt_options,
    pieces_of,
    resample_gait,
    with_human_class,
)
from kneewalker.planning.gait_stages import DOUBLE_SUPPORT_NU, NQ, BoundsContext, GaitStage, HumanCost
from kneewalker.planning.human import human_targets
from kneewalker.planning.optimize import GaitOptimizationError, optimize_gait
from kneewalker.planning.reach import pose_bounds
from kneewalker.planning.separable import Stage, assemble
from kneewalker.planning.two_domain_gait import DomainNodes, TwoDomainGait
from kneewalker.walker import Biped, validate
from kneewalker.walker.domains import DOUBLE_SUPPORT, ROLLING
from kneewalker.walker.errors import InvalidArgumentError
from kneewalker.walker.fingerprint import body_fingerprint

#: IPOPT iterations between two progress reports of a two-domain solve (a free-duration solve takes thousands).
PROGRESS_EVERY = 250


@dataclass(frozen=True)
class TwoDomainOptions:
    """A two-domain step: the one-domain gait's options, and how long and how finely double support is planned.

    Attributes:
        gait: the step's options (step time and length, ranges, torque limits, friction, the single support's
            segments and method). The cost is the torque cost (of all five torques in double support) or the human
            cost, whose deviation from the class's curves is time-normalised here (a step is half the cycle: the
            stance leg's 0 to 50%, the other leg's 50 to 100%, its double support up to its foot-off); passive
            ankles and virtual constraints are single-domain options (InvalidArgumentError here).
        double_support: the fraction of the step in double support, from 0.02 to 0.6: set, or with
            ``free_duration`` where the solve starts.
        free_duration: the domains' durations free (their sum the step time): the double support's share is a
            variable of the NLP, from 0.02 to 0.6 of the step, planned with the rest.
        double_support_segments: collocation segments of the double support.
        max_iter: IPOPT iterations at most.
        touchdown_speed: m/s, the least downward speed of the swing foot at the strike. A foot that arrives at
            rest grazes the ground, and a tracking walk a little off the plan misses it; one that arrives moving
            pulls the trailing foot in the rigid strike, which is held within a quarter of the separation threshold
            (:data:`kneewalker.walker.domains.double_support.SEPARATION_SPEED`): the trailing foot stays.
        stance_load: the least share of the body's weight on the stance (leading) foot at every node of both
            domains. At 0 the torque-optimal step unloads it for a moment, where the stance foot would lift off and
            a tracking walk a little off the plan falls on its trailing foot.
        moment_weight: with the human cost, the weight of the hip and knee extensor moments' deviation from the
            class's curves (time-normalised, in units of
            :data:`~kneewalker.planning.gait_stages.MOMENT_SCALE` N m/kg; scaled with the body as the human
            weight is); 0: the angles alone.
    """

    gait: GaitOptions = field(default_factory=GaitOptions)
    double_support: float = 0.2
    double_support_segments: int = 8
    max_iter: int = 1000
    touchdown_speed: float = 0.03
    stance_load: float = 0.1
    moment_weight: float = 0.0
    free_duration: bool = False

    def validated(self) -> TwoDomainOptions:
        """Check every field; raise InvalidArgumentError before any solve."""
        self.gait.validated()
        fraction = validate.finite("double_support", self.double_support)
        if not validate.MIN_DOUBLE_SUPPORT <= fraction <= validate.MAX_DOUBLE_SUPPORT:
            raise InvalidArgumentError(f"double_support must be a fraction of the step from "
                                       f"{validate.MIN_DOUBLE_SUPPORT} to {validate.MAX_DOUBLE_SUPPORT}, "
                                       f"got {self.double_support!r}")
        validate.int_in("double_support_segments", self.double_support_segments, 2, validate.MAX_SEGMENTS)
        validate.int_in("max_iter", self.max_iter, 1, 100_000)
        validate.non_negative("touchdown_speed", self.touchdown_speed)
        if not 0.0 <= validate.finite("stance_load", self.stance_load) < 1.0:
            raise InvalidArgumentError(f"stance_load must be a share of the weight from 0 to below 1, got "
                                       f"{self.stance_load!r}")
        if self.gait.cost not in ("torque", "human"):
            raise InvalidArgumentError(f"a two-domain gait is planned with the torque cost or the human cost "
                                       f"(time-normalised); got cost {self.gait.cost!r}")
        validate.weight("moment_weight", self.moment_weight, validate.MAX_HUMAN_WEIGHT)
        if not isinstance(self.free_duration, bool):
            raise InvalidArgumentError(f"free_duration must be True or False, got {self.free_duration!r}")
        if self.moment_weight > 0.0 and self.gait.cost != "human":
            raise InvalidArgumentError(f"moment_weight weighs a part of the human cost: it needs cost 'human', got "
                                       f"cost {self.gait.cost!r}")
        if self.gait.passive_ankle or self.gait.virtual_constraint_degree is not None:
            raise InvalidArgumentError("a two-domain gait has an ankle torque at each foot: passive_ankle and "
                                       "virtual constraints are single-support options")
        return self

    @property
    def double_support_time(self) -> float:
        """s in double support per step."""
        return self.double_support * self.gait.step_time


@dataclass
class TwoDomainNLP:
    """A built, unsolved two-domain gait NLP.

    Attributes:
        options: the problem.
        double_support, single_support: where each domain's collocation sits in ``x`` (the double support's "u"
            is its 5 torques and the trailing foot's force, N m and N).
        problem: CasADi NLP dict {"x", "p", "f", "g"}; p is (step time, double-support fraction).
        lbx, ubx, lbg, ubg, x0: bounds and the initial guess.
        blocks: constraint rows by name.
        impact_index: slice of ``x`` holding the post-impact floating velocity (6) and the impulses (4).
        derivatives: nlpsol's exact-derivative options.
    """

    options: TwoDomainOptions
    double_support: CollocationLayout
    single_support: CollocationLayout
    problem: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    x0: np.ndarray
    blocks: dict[str, list[int]]
    impact_index: slice
    derivatives: dict
    build_seconds: float = 0.0
    share_index: int | None = None

    def share(self, x: np.ndarray) -> float:
        """The double support's share of the step at the NLP's point ``x``: the last variable with free
        durations, else the options' set share."""
        return float(x[self.share_index]) if self.share_index is not None else self.options.double_support

    @property
    def parameters(self) -> np.ndarray:
        """The NLP's parameter vector: step time (s) and double-support share of the step."""
        return np.array([self.options.gait.step_time, self.options.double_support])

    def node_times(self) -> tuple[np.ndarray, np.ndarray]:
        """(s) the double support's nodes from the step's start, and the single support's."""
        o, method = self.options, self.options.gait.method
        t_ds = o.double_support_time
        return (node_times(uniform_mesh(self.double_support.segments), t_ds, method),
                t_ds + node_times(uniform_mesh(self.single_support.segments), o.gait.step_time - t_ds, method))

    def describe(self) -> str:
        """A short summary of the problem's size and constraint blocks."""
        n_x, n_g = int(self.problem["x"].shape[0]), int(self.problem["g"].shape[0])
        lines = [f"two-domain gait NLP: {n_x} variables, {n_g} constraints, {self.double_support.segments} "
                 f"double-support and {self.single_support.segments} single-support segments"]
        lines += [f"  {name:<28} {len(rows):5d} rows" for name, rows in self.blocks.items()]
        return "\n".join(lines)


def build_two_domain_nlp(biped: Biped, options: TwoDomainOptions, initial_guess: Gait) -> TwoDomainNLP:
    """Transcribe the two-domain problem (nothing is solved here).

    Args:
        biped: the walker.
        options: the problem (validated here).
        initial_guess: a one-domain gait of the same walker, read at the two domains' node times (the double
            support's trailing force and fifth torque start at 0).
    """
    t_start = time.perf_counter()
    o = options.validated()
    g = o.gait
    pieces = pieces_of(biped)
    Nd, Ns = o.double_support_segments, g.segments
    ds = CollocationLayout(g.method, Nd, NQ, DOUBLE_SUPPORT_NU)
    ss = CollocationLayout(g.method, Ns, NQ, NQ, start=ds.n_variables)
    n_col = ds.n_variables + ss.n_variables
    impact = n_col + np.arange(10)
    # With free durations the double support's share of the step is the last variable.
    share_index = n_col + 10 if o.free_duration else None
    n_x = n_col + 10 + (share_index is not None)
    x = ca.MX.sym("x", n_x)
    p = ca.MX.sym("p", 2)
    step_time, fraction = p[0], p[1]
    human = None
    if g.cost == "human":  # a two-domain step is half the cycle in time: the deviation is time-normalised
        speed_class = with_human_class(g, biped).human_class
        scale = human_weight_scale(biped)
        human = HumanCost(human_targets(speed_class), g.human_weight * scale, "time", o.moment_weight * scale,
                          biped.total_mass)
    ds_segment = pieces.double_support_segment(g.method, g.smoothness_weight, g.friction, human)
    ss_segment = pieces.segment(g.method, "torque", g.torque_weight, g.smoothness_weight, g.friction, human)
    ds_variables, ss_variables = ds.segment_variables(), ss.segment_variables()
    k_d, k_s = ca.DM(np.arange(Nd)).T, ca.DM(np.arange(Ns)).T
    if share_index is None:
        # Segment widths as fractions of the step: each domain's uniform mesh scaled by its share of the step. The
        # torque-rate penalty weighs each segment by its width (1/N on the one-domain gait's uniform mesh).
        ds_width = ca.repmat(fraction / Nd, 1, Nd)
        ss_width = ca.repmat((1.0 - fraction) / Ns, 1, Ns)
        ds_parameters = ca.vertcat(ds_width, ca.repmat(step_time, 1, Nd), ds_width)
        ss_parameters = ca.vertcat(ss_width, ca.repmat(step_time, 1, Ns), ss_width)
        if human is not None:
            ds_parameters = ca.vertcat(ds_parameters, fraction * k_d / Nd)
            ss_parameters = ca.vertcat(ss_parameters, fraction + (1.0 - fraction) * k_s / Ns)
    else:  # the same widths and starts, affine in the share (GaitStages.with_free_width)
        ds_segment, ss_segment = pieces.with_free_width(ds_segment), pieces.with_free_width(ss_segment)
        ds_variables = np.vstack([ds_variables, np.full((1, Nd), share_index)])
        ss_variables = np.vstack([ss_variables, np.full((1, Ns), share_index)])
        ds_parameters = ca.vertcat(ca.DM.zeros(1, Nd), ca.DM.ones(1, Nd) / Nd, ca.repmat(step_time, 1, Nd))
        ss_parameters = ca.vertcat(ca.DM.ones(1, Ns) / Ns, -ca.DM.ones(1, Ns) / Ns, ca.repmat(step_time, 1, Ns))
        if human is not None:
            ds_parameters = ca.vertcat(ds_parameters, ca.DM.zeros(1, Nd), k_d / Nd)
            ss_parameters = ca.vertcat(ss_parameters, k_s / Ns, 1.0 - k_s / Ns)
    ds_knots, ss_knots = ds.knots(), ss.knots()
    kinds: list[tuple[GaitStage, Stage, BoundsContext]] = []
    least = o.stance_load * biped.total_mass * biped.gravity
    ds_context = BoundsContext(g, np.linspace(0.0, 1.0, Nd + 1), min_stance_force=least)
    # The clearance profile spans single support; the strike ends it.
    ss_context = BoundsContext(g, np.linspace(0.0, 1.0, Ns + 1), o.touchdown_speed, least)
    for kind, variables, parameters, context in (
            (ds_segment, ds_variables, ds_parameters, ds_context),
            (pieces.double_support_knot(g.friction), ds_knots, None, ds_context),
            (pieces.trailing_contact(), ds_knots[:2 * NQ, 1:], None, ds_context),
            (ss_segment, ss_variables, ss_parameters, ss_context),
            (pieces.knot(g.friction), ss_knots, None, ss_context),
            (pieces.clearance(), ss_knots[:NQ, 1:-1], None, ss_context),
            (pieces.two_domain_boundary(g.friction),
             np.concatenate([ds_knots[:2 * NQ, 0], ds_knots[:2 * NQ, -1], ss_knots[:2 * NQ, 0],
                             ss_knots[:2 * NQ, -1], impact])[:, None], None, ss_context)):
        kinds.append((kind, Stage(kind.functions, variables, parameters), context))
    nlp = assemble(x, p, [stage for _, stage, _ in kinds])
    lbg, ubg = zip(*(kind.row_bounds(context, stage.count) for kind, stage, context in kinds), strict=True)

    lbx, ubx = np.full(n_x, -np.inf), np.full(n_x, np.inf)
    if share_index is not None:
        lbx[share_index], ubx[share_index] = validate.MIN_DOUBLE_SUPPORT, validate.MAX_DOUBLE_SUPPORT
    q_lo, q_hi = pose_bounds(g.joint_ranges.knee_flexion, g.joint_ranges.thigh_angle)
    for layout in (ds, ss):
        for rows in layout.rows("q"):
            lbx[rows], ubx[rows] = q_lo, q_hi
    if g.torque_limits is not None:
        limits = np.asarray(g.torque_limits, float)
        for rows in ss.rows("u"):
            lbx[rows], ubx[rows] = -limits, limits
        five = np.append(limits, limits[0])  # the trailing foot's ankle has the ankle's limit
        for rows in ds.rows("u"):
            lbx[rows[:5]], ubx[rows[:5]] = -five, five

    # The trailing foot lifts off where its normal force reaches 0 (a loaded foot cannot leave the ground).
    # ... and pushes off no more there: the fifth torque is a ground-to-shank torque, which an unloaded foot cannot
    # take (it jumps to 0 at lift-off otherwise, and the swing starts with a kick).
    # ... and holds no tangential force there: no floor holds one without a normal force. A friction cone's rows
    # say so already (and the step planned inside one stays as it was); without a cone the friction ratio the step
    # needs was infinite at lift-off.
    last = ds.rows("u")[Nd]
    lbx[last[6]] = ubx[last[6]] = 0.0
    if g.friction is None:
        lbx[last[5]] = ubx[last[5]] = 0.0
    lbx[last[4]] = ubx[last[4]] = 0.0

    built = TwoDomainNLP(o, ds, ss, nlp.problem, lbx, ubx, np.concatenate(lbg), np.concatenate(ubg),
                         np.zeros(n_col + 10), nlp.blocks, slice(n_col, n_col + 10), nlp.derivatives,
                         share_index=share_index)
    built.x0 = _initial_guess(biped, built, initial_guess)
    if share_index is not None:  # the share starts where the options put it
        built.x0 = np.append(built.x0, o.double_support)
    built.build_seconds = time.perf_counter() - t_start
    return built


def _initial_guess(biped: Biped, nlp: TwoDomainNLP, gait: Gait) -> np.ndarray:
    """The one-domain gait at the two domains' node times (its clock stretched to this step time); the fifth
    torque and the trailing force 0; the strike's KKT with both feet solved at the gait's end."""
    t_ds, t_ss = nlp.node_times()
    stretch = gait.step_time / nlp.options.gait.step_time
    q_d, v_d, a_d, u_d = resample_gait(biped, gait, t_ds * stretch)
    q_s, v_s, a_s, u_s = resample_gait(biped, gait, t_ss * stretch)
    u_d = np.hstack([u_d, np.zeros((len(t_ds), 3))])
    qf, vf = biped.floating_state(q_s[-1], v_s[-1])
    J = np.vstack((biped.foot_point_jacobian(qf, swing=True), biped.foot_point_jacobian(qf, swing=False)))
    data = biped.model.createData()
    v_plus = pin.impulseDynamics(biped.model, data, qf, vf, J, 0.0, 0.0).copy()
    return np.concatenate([nlp.double_support.pack(q_d, v_d, a_d, u_d), nlp.single_support.pack(q_s, v_s, a_s, u_s),
                           v_plus, data.impulse_c])


@dataclass
class TwoDomainSolution:
    """Raw outcome of an IPOPT solve of a :class:`TwoDomainNLP`: each domain's nodes (``t`` in s from the step's
    start; ``u`` the double support's 5 torques and trailing force), the strike's v_plus (6) and impulses (4)."""

    x: np.ndarray
    objective: float
    success: bool
    status: str
    iterations: int
    seconds: float
    double_support: dict[str, np.ndarray]
    single_support: dict[str, np.ndarray]
    v_plus: np.ndarray
    impulse: np.ndarray


def solve_two_domain_nlp(nlp: TwoDomainNLP, *, print_level: int = 0,
                         progress: Callable[[int, float], None] | None = None) -> TwoDomainSolution:
    """Solve a built two-domain NLP with IPOPT (:func:`kneewalker.planning.gait_nlp.ipopt_options`).

    ``progress(iteration, objective)`` is called every :data:`PROGRESS_EVERY` iterations, if given.
    """
    t0 = time.perf_counter()
    options = ipopt_options(nlp.derivatives, max_iter=nlp.options.max_iter, print_level=print_level)
    report = None
    if progress is not None:
        report = IterationReport(nlp.x0.size, nlp.lbg.size, nlp.parameters.size, progress, PROGRESS_EVERY)
        options.update(report.options())
    solver = ca.nlpsol("two_domain_gait", "ipopt", nlp.problem, options)
    sol = solver(x0=nlp.x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg, p=nlp.parameters)
    stats = solver.stats()
    x = np.array(sol["x"]).ravel()
    o = nlp.options
    t_ds = nlp.share(x) * o.gait.step_time
    ds = nlp.double_support.unpack(x, uniform_mesh(nlp.double_support.segments), t_ds)
    ss = nlp.single_support.unpack(x, uniform_mesh(nlp.single_support.segments), o.gait.step_time - t_ds)
    ss["t"] = ss["t"] + t_ds
    impact = x[nlp.impact_index]
    return TwoDomainSolution(x, float(sol["f"]), bool(stats["success"]), str(stats["return_status"]),
                             int(stats["iter_count"]), time.perf_counter() - t0, ds, ss, impact[:6].copy(),
                             impact[6:].copy())



def solution_gait(biped: Biped, nlp: TwoDomainNLP, solution: TwoDomainSolution) -> TwoDomainGait:
    """The record of a solved two-domain NLP: each domain's nodes with their feet's forces (from the NLP's own
    symbolic walker), the strike and the solver's report."""
    symbolic = pieces_of(biped).symbolic
    ds, ss = solution.double_support, solution.single_support

    def column(values) -> np.ndarray:
        return np.asarray(values).ravel()

    stance = np.array([column(symbolic.double_support_node(q, v, a, u[:5], u[5:]))[6:8]
                       for q, v, a, u in zip(ds["q"], ds["v"], ds["a"], ds["u"], strict=True)])
    single = np.array([column(symbolic.contact_force(q, v, a)) for q, v, a in zip(ss["q"], ss["v"], ss["a"],
                                                                                    strict=True)])
    o = nlp.options
    report = SolverReport(status=solution.status, iterations=solution.iterations, seconds=solution.seconds,
                          build_seconds=nlp.build_seconds, objective=solution.objective,
                          variables=int(nlp.problem["x"].shape[0]), constraints=int(nlp.problem["g"].shape[0]),
                          extras={"double_support_segments": nlp.double_support.segments,
                                  "single_support_segments": nlp.single_support.segments})
    return TwoDomainGait(
        o.gait.step_time, o.gait.step_length,
        DomainNodes(DOUBLE_SUPPORT.name, ds["t"], ds["q"], ds["v"], ds["a"], ds["u"][:, :5],
                    np.hstack((stance, ds["u"][:, 5:]))),
        DomainNodes(ROLLING.name, ss["t"], ss["q"], ss["v"], ss["a"], ss["u"], single),
        solution.v_plus, solution.impulse, o.gait.method, report, str(biped.urdf_path), body_fingerprint(biped))


def optimize_two_domain_gait(biped: Biped, options: TwoDomainOptions | None = None, *,
                             initial_guess: Gait | None = None,
                             progress: Callable[[str], None] | None = None) -> TwoDomainGait:
    """Plan a periodic step over double support and single support (:mod:`kneewalker.planning.two_domain_nlp`).

    Args:
        biped: the walker.
        options: the problem (:class:`TwoDomainOptions`; its defaults if None).
        initial_guess: a one-domain gait to start from; None plans one first, with ``options.gait``.
        progress: told IPOPT's iteration and objective every :data:`PROGRESS_EVERY` iterations (a line each).

    Raises:
        GaitOptimizationError: IPOPT did not converge (the message says how it ended).
    """
    options = (options or TwoDomainOptions()).validated()
    if initial_guess is None:
        initial_guess = optimize_gait(biped, options.gait)
    start = None
    if options.free_duration:
        # From the set share's optimum, then the share let go: a feasible start of the free problem, so that the
        # free step costs no more than the set one (from the one-domain gait IPOPT finds costlier local optima).
        fixed = replace(options, free_duration=False)
        start = _solved(solve_two_domain_nlp(build_two_domain_nlp(biped, fixed, initial_guess),
                                             progress=_reporter(progress, "the set share")), "set share")
    nlp = build_two_domain_nlp(biped, options, initial_guess)
    if start is not None:
        nlp.x0 = np.append(start.x, options.double_support)
    stage = "free durations" if options.free_duration else ""
    solution = _solved(solve_two_domain_nlp(nlp, progress=_reporter(progress, stage or "the step")), stage)
    return solution_gait(biped, nlp, solution)


def _reporter(progress: Callable[[str], None] | None, stage: str) -> Callable[[int, float], None] | None:
    if progress is None:
        return None
    return lambda iteration, objective: progress(f"      {stage}: IPOPT iteration {iteration}, objective "
                                                 f"{objective:.6g}")


def _solved(solution: TwoDomainSolution, stage: str) -> TwoDomainSolution:
    if not solution.success:
        what = f" ({stage})" if stage else ""
        raise GaitOptimizationError(f"the two-domain gait{what} did not converge: IPOPT ended with {solution.status} "
                                    f"after {solution.iterations} iterations", solution.status, solution.iterations)
    return solution
