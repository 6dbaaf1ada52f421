"""The periodic-gait NLP: build it (inspectable), then solve it with IPOPT.

The NLP is assembled from the pieces of :mod:`kneewalker.planning.gait_stages` (one SX function per
segment, knot and boundary condition, each with its exact derivatives) mapped over the mesh
(:mod:`kneewalker.planning.separable`).

Decision variables (relative coordinates, see :mod:`kneewalker.walker.biped`): q, v,
a, T at every collocation node, plus the post-impact floating velocity
``v_plus`` (6) and the heel-strike impulse ``F`` (2).

Constraints:

* collocation defects and rolling inverse dynamics ``ID(q, v, a) = T``;
* periodic through impact and relabeling: ``q_0 = relabel(q_N)``,
  ``v_0 = relabel(v_plus)``, the KKT residual of the impact is zero, the
  impulse pushes (``F_n >= 0``);
* knees never hyperextend and stay within the human range; the thighs'
  angle stays within the human range (:class:`JointRanges`);
* swing foot above ground strictly between the ends (at least
  ``min_clearance * sin(pi t / T)``), at most ``max_lift`` high, on the
  ground at touchdown, leaving upward and arriving downward;
* step length reached: swing foot centre ``step_length`` ahead at touchdown;
* the stance foot is pushed, never pulled (normal force >= 0);
* optional torque limits (N m) as bounds on T;
* optional (with a passive ankle) virtual constraints for hybrid-zero-dynamics
  control: the actuated links' absolute angles are Bézier polynomials of the
  phase ``s`` of the hip-over-foot angle (:func:`hip_phase_weights`) at every
  knot, in position and rate, the phase rises monotonically, and the Bézier
  coefficients are decision variables (:mod:`kneewalker.walker.virtual_constraints`).
  Periodicity through the impact then makes the constraints impact invariant.

Costs (divided by the step time and a nominal scale so IPOPT sees O(1)):

* ``"torque"``: integral of ``|T|^2`` (OptimTraj's default);
* ``"lagrangian"``: the paper's integral of L^2 (L = kinetic - potential
  energy) plus ``torque_weight`` times the torque cost, which it needs: on
  its own it is degenerate (L = 0 is reached by moving fast).
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Literal

import casadi as ca
import numpy as np

from kneewalker.planning.collocation import METHODS, CollocationLayout, Method, node_times, uniform_mesh
from kneewalker.planning.gait import COSTS, FITS, Cost, Fit
from kneewalker.planning.gait_stages import (
    CONTROLLED_LINKS,
    NQ,
    BoundsContext,
    GaitStage,
    GaitStages,
    HumanCost,
    hip_phase_weights,
)
from kneewalker.planning.human import SPEED_CLASSES, froude_speed, human_targets, speed_class_of
from kneewalker.planning.native_stages import NATIVE
from kneewalker.planning.reach import pose_bounds
from kneewalker.planning.separable import SeparableNLP, Stage, StageFunctions, assemble
from kneewalker.planning.symbolic_walker import SymbolicWalker
from kneewalker.walker import Biped, coordinates, validate
from kneewalker.walker.coordinates import A_MATRIX, OFFSET
from kneewalker.walker.defaults import DEFAULT_STEP_LENGTH, DEFAULT_STEP_TIME
from kneewalker.walker.errors import InvalidArgumentError
from kneewalker.walker.fingerprint import LRUCache, body_fingerprint
from kneewalker.walker.virtual_constraints import MAX_DEGREE, VirtualConstraints

if TYPE_CHECKING:
    from kneewalker.planning.gait import Gait



@dataclass(frozen=True)
class JointRanges:
    """Human joint ranges imposed on the gait (rad, m).

    Attributes:
        knee_flexion: (min, max) flexion of both knees. The default minimum, 2 degrees rather
            than 0, keeps the 10th-order fit and small tracking errors clear of hyperextension.
        thigh_angle: (min, max) angle between the thighs: the relative hip angle
            (swing thigh minus stance thigh, about +y).
        max_lift: m, highest the swing foot's lowest point may rise.
        min_clearance: m, swing-foot clearance at mid-step (profile ``min_clearance * sin(pi t / T)``).

    Example:
        >>> import math
        >>> ranges = JointRanges()
        >>> [round(math.degrees(x)) for x in ranges.knee_flexion], [round(math.degrees(x)) for x in ranges.thigh_angle]
        ([2, 65], [-45, 45])
    """

    knee_flexion: tuple[float, float] = (math.radians(2.0), math.radians(65.0))
    thigh_angle: tuple[float, float] = (-math.radians(45.0), math.radians(45.0))
    max_lift: float = 0.12
    min_clearance: float = 0.02


@functools.cache
def _default_body() -> tuple[float, float]:
    """(leg length m, total mass kg) of the default walker."""
    body = Biped.default()
    return body.body.leg_length, body.total_mass


def human_weight_scale(biped: Biped) -> float:
    """How the human cost's weight is scaled on ``biped`` so that the trade-off does not depend on its size: torques
    scale with m g L under dynamic similarity, so the torque cost with (m L)^2; 1 on the default walker."""
    leg, mass = _default_body()
    return (biped.total_mass * biped.body.leg_length / (mass * leg)) ** 2


def similar_step(biped: Biped) -> tuple[float, float]:
    """(step length m, step time s) of the default gait scaled to ``biped``'s leg by dynamic similarity."""
    ratio = biped.body.leg_length / _default_body()[0]
    return DEFAULT_STEP_LENGTH * ratio, DEFAULT_STEP_TIME * math.sqrt(ratio)


#: rad, the replay error the refined mesh must reach (a segment's landing error,
#: :func:`kneewalker.planning.gait.replay_errors`).
REPLAY_TOLERANCE = 1e-5
#: Starts of a multi-start at most.
MAX_STARTS = 64


@dataclass(frozen=True)
class GaitOptions:
    """Everything that defines one gait problem and how it is solved (SI units): the one place for the options
    of :func:`kneewalker.planning.optimize_gait`.

    Attributes:
        step_time: s, duration of a step (paper: 0.88).
        step_length: m, foot-centre distance at touchdown (paper's slow walk: 0.55).
        cost: "torque" (integral of ``|T|^2``, the default) or "lagrangian" (the paper's integral of L^2 plus a
            torque regularization). With the human joint ranges the torque cost gives a human-looking gait;
            the regularized Lagrangian keeps the knees bent throughout (lower potential energy) at about twice
            the peak torques.
        method: "hermite-simpson" (default) or "trapezoid".
        segments: collocation segments of the first pass.
        torque_limits: optional (ankle, stance knee, hip, swing knee) bounds, N m.
        joint_ranges: human ranges (:class:`JointRanges`).
        torque_weight, smoothness_weight: the torque regularization of the Lagrangian cost and the torque-rate
            penalty.
        fit: the polynomial fit (:func:`kneewalker.planning.gait.fit_coefficients`).
        friction: a Coulomb coefficient the stance foot's force must stay inside, or None.
        mesh: the first pass's segment widths as fractions of the step time, summing to 1 (their number replaces
            ``segments``); uniform if None.
        passive_ankle: the ankle torque fixed at exactly 0 at every node (an underactuated walker).
        virtual_constraint_degree: with ``passive_ankle``, virtual constraints of this Bézier degree (6 is the
            usual choice) in the hip-over-foot phase, for :class:`kneewalker.control.HybridZeroDynamics`.
        max_zero_dynamics_multiplier: with virtual constraints, a bound in (0, 1] on the zero dynamics'
            restricted Poincaré multiplier (a stability-aware gait).
        human_weight: with ``cost="human"``, the weight of the deviation from the normative human curves (the
            mean squared deviation of both legs' thigh angles and knee flexions, phase-normalised, in units of
            0.1 rad) added to the torque cost. The default 0.03 brings the default gait's phase-normalised gait
            profile score under 8 deg for little more torque effort (the benchmarks measure both); much more
            asks for motions the 10th-order polynomials cannot follow. On another
            body the weight is scaled by (m L)^2 against the default walker's (:func:`human_weight_scale`), as the
            torque cost scales under dynamic similarity.
        human_class: the normative speed class of that cost (:data:`kneewalker.planning.human.SPEED_CLASSES`);
            None: the class of the gait's dimensionless speed.
        refine: refine the mesh until every segment replays within ``tolerance`` with the numeric walker.
        tolerance: rad, the replay error to reach.
        max_iter: IPOPT iterations per pass at most.
        canonical: with ``refine``, no ``mesh`` and no initial guess, solve the first pass's gait again on the
            canonical mesh (uniform, :data:`kneewalker.planning.optimize.CANONICAL_SEGMENTS`) and refine from
            there to ``tolerance`` or :data:`kneewalker.planning.optimize.CANONICAL_TOLERANCE`, whichever is
            smaller: the gait then hangs neither on ``segments`` nor on the start, nor on a looser tolerance.
        starts: with ``canonical``, plan from this many starts (the default guess on ``segments``, then perturbed
            guesses on other first meshes), compare them on the canonical mesh and keep the best (the solver
            report lists the distinct optima within 1% of its cost).
        guess_scale: the default initial guess's stride, stance-knee flexion and swing-knee bend, scaled (the
            multi-start's perturbations).

    Example:
        >>> options = GaitOptions(step_length=0.6, cost="human")
        >>> options.step_time, options.segments, options.method  # the paper's step time, the first mesh
        (0.88, 24, 'hermite-simpson')
    """

    step_time: float = DEFAULT_STEP_TIME
    step_length: float = DEFAULT_STEP_LENGTH
    cost: Cost = "torque"
    method: Method = "hermite-simpson"
    segments: int = 24
    torque_limits: tuple[float, float, float, float] | None = None
    joint_ranges: JointRanges = field(default_factory=JointRanges)
    torque_weight: float = 0.05
    smoothness_weight: float = 0.01
    fit: Fit = "least-squares"
    friction: float | None = None
    mesh: tuple[float, ...] | None = None
    passive_ankle: bool = False
    virtual_constraint_degree: int | None = None
    max_zero_dynamics_multiplier: float | None = None
    refine: bool = True
    tolerance: float = REPLAY_TOLERANCE
    max_iter: int = 500
    human_weight: float = 0.03
    human_class: str | None = None
    canonical: bool = True
    starts: int = 1
    guess_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)

    @classmethod
    def similar(cls, biped: Biped, **overrides) -> GaitOptions:
        """The default gait's options scaled to ``biped`` by dynamic similarity: the step length with the leg
        length, the step time with sqrt(leg / g), against the default walker's (0.55 m and 0.88 s at its
        0.928 m leg: the same Froude number); ``overrides`` as fields. The default walker gets the defaults
        exactly."""
        length, time_ = similar_step(biped)
        return replace(cls(step_length=length, step_time=time_), **overrides)

    def structure(self) -> tuple:
        """The fields that fix the NLP's expressions; the others are bounds or parameters (step time, mesh)."""
        human = (self.human_weight, self.human_class) if self.cost == "human" else None
        return (self.method, self.segments, self.cost, self.torque_weight, self.smoothness_weight, self.friction,
                self.virtual_constraint_degree, self.max_zero_dynamics_multiplier is not None, human)

    def mesh_fractions(self) -> np.ndarray:
        """Segment widths as fractions of the step time (uniform unless ``mesh`` is given)."""
        return uniform_mesh(self.segments) if self.mesh is None else np.asarray(self.mesh, dtype=float)

    def validated(self) -> GaitOptions:
        """Check every field; raise InvalidArgumentError before any solve."""
        validate.positive("step_time", self.step_time)
        if not validate.MIN_STEP_TIME <= self.step_time <= validate.MAX_STEP_TIME:
            raise InvalidArgumentError(f"step_time must be from {validate.MIN_STEP_TIME:g} to "
                                       f"{validate.MAX_STEP_TIME:g} s, got {self.step_time!r}")
        validate.positive("step_length", self.step_length)
        validate.choice("cost", self.cost, COSTS)
        validate.choice("method", self.method, METHODS)
        validate.int_in("segments", self.segments, 4, validate.MAX_SEGMENTS)
        if self.torque_limits is not None:
            limits = validate.vector("torque_limits", self.torque_limits, 4)
            if np.any(limits <= 0):
                raise InvalidArgumentError(f"torque_limits must be positive (N m), got {limits.tolist()}")
        r = self.joint_ranges
        for name, (lo, hi) in (("knee_flexion", r.knee_flexion), ("thigh_angle", r.thigh_angle)):
            if not lo < hi:
                raise InvalidArgumentError(f"joint_ranges.{name} must be (min, max) with min < max, got {(lo, hi)}")
        validate.positive("joint_ranges.max_lift", r.max_lift)
        if r.min_clearance < 0 or r.min_clearance >= r.max_lift:
            raise InvalidArgumentError(f"joint_ranges.min_clearance must be in [0, max_lift), got {r.min_clearance}")
        validate.positive("torque_weight", self.torque_weight)
        validate.choice("fit", self.fit, FITS)
        validate.positive("tolerance", self.tolerance)
        validate.weight("human_weight", self.human_weight, validate.MAX_HUMAN_WEIGHT)
        if self.human_class is not None:
            validate.choice("human_class", self.human_class, SPEED_CLASSES)
        validate.int_in("max_iter", self.max_iter, 1, 100_000)
        validate.int_in("starts", self.starts, 1, MAX_STARTS)
        scale = validate.vector("guess_scale", self.guess_scale, 3)
        if np.any(scale <= 0.0):
            raise InvalidArgumentError(f"guess_scale must be 3 positive factors, got {scale.tolist()}")
        if self.friction is not None:
            validate.positive("friction", self.friction)
        if self.mesh is not None:
            mesh = np.asarray(self.mesh, dtype=float)
            if mesh.shape != (self.segments,) or not np.all(mesh > 0) or abs(mesh.sum() - 1.0) > 1e-9:
                raise InvalidArgumentError(f"mesh must be {self.segments} positive fractions summing to 1")
        if self.virtual_constraint_degree is not None:
            validate.int_in("virtual_constraint_degree", self.virtual_constraint_degree, 2, MAX_DEGREE)
            if not self.passive_ankle:
                raise InvalidArgumentError("virtual constraints (hybrid zero dynamics) need a passive ankle: "
                                           "set passive_ankle=True")
        if self.max_zero_dynamics_multiplier is not None:
            bound = validate.positive("max_zero_dynamics_multiplier", self.max_zero_dynamics_multiplier)
            if bound > 1.0 or self.virtual_constraint_degree is None:
                raise InvalidArgumentError("max_zero_dynamics_multiplier must be in (0, 1] and needs virtual "
                                           f"constraints (virtual_constraint_degree), got {bound}")
        return self


#: The Bézier degree of the virtual constraints unless asked otherwise (the usual choice in HZD work).
DEFAULT_HZD_DEGREE = 6


@dataclass
class GaitNLP:
    """A built, unsolved gait NLP.

    Attributes:
        options: the problem definition.
        layout: where the collocation's variables sit in x (unpacking).
        problem: CasADi NLP dict {"x", "p", "f", "g"}; p is (step time, mesh).
        lbx, ubx, lbg, ubg: bounds.
        x0: initial guess.
        blocks: constraint rows by name: name -> row indices into ``g``.
        impact_index: slice of ``x`` holding (v_plus, F).
        derivatives: the exact gradient, constraint Jacobian and Lagrangian Hessian (nlpsol's options).
        native: per piece (segment, knot, clearance, boundary, then the virtual constraints' if any),
            whether its derivatives run compiled.

    Example:
        >>> from kneewalker.planning import GaitOptions, build_gait_nlp
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> nlp = build_gait_nlp(biped, GaitOptions.similar(biped))
        >>> nlp.lbx.shape == nlp.ubx.shape == nlp.x0.shape, nlp.options.segments  # bounds and start of every variable
        (True, 24)
    """

    options: GaitOptions
    layout: CollocationLayout
    problem: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    x0: np.ndarray
    blocks: dict[str, list[int]]
    impact_index: slice
    build_seconds: float = 0.0
    lam_x0: np.ndarray | None = None
    lam_g0: np.ndarray | None = None
    constraint_index: slice | None = None
    phase_weights: np.ndarray | None = None
    derivatives: dict = field(default_factory=dict)
    native: tuple[bool, ...] = ()

    def structure(self) -> tuple:
        """What fixes the NLP's expressions (everything else is a bound or a parameter: step time, mesh),
        and which pieces run compiled (:mod:`kneewalker.planning.native_stages`)."""
        return (*self.options.structure(), self.native)

    def virtual_constraints(self, x: np.ndarray, nodes: dict[str, np.ndarray]) -> VirtualConstraints | None:
        """The solution's virtual constraints (None when the NLP has none); ``nodes`` as unpacked."""
        if self.constraint_index is None or self.phase_weights is None:
            return None
        degree = self.options.virtual_constraint_degree
        alpha = np.asarray(x[self.constraint_index]).reshape(degree + 1, 3).T
        q_abs = nodes["q"] @ A_MATRIX.T + OFFSET
        theta = q_abs @ self.phase_weights
        return VirtualConstraints(self.phase_weights, CONTROLLED_LINKS, float(theta[0]), float(theta[-1]), alpha)

    @property
    def n_variables(self) -> int:
        """Length of the NLP's decision vector."""
        return int(self.problem["x"].shape[0])

    @property
    def n_constraints(self) -> int:
        """Rows of the NLP's constraint vector."""
        return int(self.problem["g"].shape[0])

    def describe(self) -> str:
        """A short human-readable summary of the problem's size and constraint blocks."""
        lines = [f"gait NLP: {self.n_variables} variables, {self.n_constraints} constraints, "
                 f"{self.options.method} with {self.options.segments} segments, cost {self.options.cost}"]
        for name, rows in self.blocks.items():
            lines.append(f"  {name:<28} {len(rows):5d} rows")
        return "\n".join(lines)


def initial_guess_arrays(biped: Biped, options: GaitOptions, times: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A plausible (not feasible) step: legs swing through +-alpha at constant rates, the
    stance knee slightly bent, the swing knee bending mid-step.

    (Among guesses tried on the default walker these flexions took the fewest IPOPT
    iterations, about 40 against 55-60; all reached the same optimum.)

    Returns relative q, v, a and T at ``times`` (s).
    """
    body = biped.body
    leg = body.thigh.length + body.foot_centre_below_knee
    stride, flexion, bend = options.guess_scale
    alpha = math.asin(min(0.95, stride * options.step_length / (2.0 * leg)))
    T_f = options.step_time
    s = times / T_f
    w = math.pi / T_f
    knee_lo, knee_hi = options.joint_ranges.knee_flexion
    stance_flex = min(max(0.3 * flexion, knee_lo), knee_hi)  # rad
    swing_bump = 0.35 * bend * (knee_lo + knee_hi)  # rad above the lower bound at mid-step
    bump, dbump, ddbump = np.sin(math.pi * s), w * np.cos(math.pi * s), -(w**2) * np.sin(math.pi * s)
    zero = np.zeros_like(s)
    q_rel = np.column_stack([-alpha + 2 * alpha * s, np.full_like(s, -stance_flex), 2 * alpha - 4 * alpha * s,
                             knee_lo + swing_bump * bump])
    v_rel = np.column_stack([np.full_like(s, 2 * alpha / T_f), zero, np.full_like(s, -4 * alpha / T_f),
                             swing_bump * dbump])
    a_rel = np.column_stack([zero, zero, zero, swing_bump * ddbump])
    T = np.array([M @ a + C @ v + G for M, C, G, a, v in
                  ((*biped.dynamics(q, v, "relative"), a, v) for q, v, a in zip(q_rel, v_rel, a_rel, strict=True))])
    return q_rel, v_rel, a_rel, T


def _impact_guess(biped: Biped, q_rel: np.ndarray, v_rel: np.ndarray) -> np.ndarray:
    import pinocchio as pin

    qf, vf = biped.floating_state(q_rel, v_rel)
    J = biped.foot_point_jacobian(qf, swing=True)
    data = biped.model.createData()
    v_plus = pin.impulseDynamics(biped.model, data, qf, vf, J, 0.0, 0.0).copy()
    return np.concatenate([v_plus, data.impulse_c])


def build_gait_nlp(biped: Biped, options: GaitOptions, initial_guess: Gait | None = None,
                   symbolic: SymbolicWalker | None = None, compiled: bool = True) -> GaitNLP:
    """Transcribe the gait problem (nothing is solved here).

    The NLP is assembled from the pieces of :mod:`kneewalker.planning.gait_stages`, mapped over the
    segments and knots (:mod:`kneewalker.planning.separable`); the assembly is kept per walker and problem
    structure, so a second build of the same structure only computes bounds and the initial guess.

    Args:
        biped: the walker.
        options: the problem (validated here).
        initial_guess: a :class:`kneewalker.planning.gait.Gait` to start from, or None for the default guess.
        symbolic: a prebuilt :class:`SymbolicWalker` of ``biped``, used if this body's pieces are not
            built yet (:func:`pieces_of`; built if None).
        compiled: evaluate the pieces' derivatives with their compiled twins where those are ready
            (:mod:`kneewalker.planning.native_stages`: each build counts a use of the pieces, and enough
            uses start their compile).

    Example:
        >>> from kneewalker.planning import GaitOptions
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> nlp = build_gait_nlp(biped, GaitOptions.similar(biped))  # built, not solved
        >>> nlp.problem["x"].shape, sorted(nlp.blocks)[:3]
        ((600, 1), ...)
    """
    t_start = time.perf_counter()
    options = with_human_class(options.validated(), biped)
    degree = options.virtual_constraint_degree
    weights = _phase_weights(biped, options)
    built = _assembled(biped, symbolic, options, weights, compiled)
    layout = built.layout
    mesh = options.mesh_fractions()
    Tf = options.step_time
    times = node_times(mesh, Tf, options.method)
    ranges = options.joint_ranges
    knee_lo, knee_hi = ranges.knee_flexion
    hip_lo, hip_hi = ranges.thigh_angle
    context = BoundsContext(options, times[layout.knot_nodes] / Tf)
    lbg, ubg = zip(*(kind.row_bounds(context, stage.count) for kind, stage in built.stages), strict=True)
    n_x = built.nlp.problem["x"].shape[0]

    lbx = np.full(n_x, -np.inf)
    ubx = np.full(n_x, np.inf)
    q_lo, q_hi = pose_bounds(ranges.knee_flexion, ranges.thigh_angle)
    for rows in layout.rows("q"):
        lbx[rows], ubx[rows] = q_lo, q_hi
    torque_rows = np.array(layout.rows("u"))
    if options.torque_limits is not None:
        lim = np.asarray(options.torque_limits, float)
        lbx[torque_rows], ubx[torque_rows] = -lim, lim
    if options.passive_ankle:  # the ankle torque fixed at exactly 0 (IPOPT takes fixed variables out)
        lbx[torque_rows[:, 0]] = ubx[torque_rows[:, 0]] = 0.0

    lam_x0 = lam_g0 = None
    n_g = sum(len(b) for b in lbg)
    warm = initial_guess.solver_state if initial_guess is not None else None
    same_mesh = initial_guess is not None and initial_guess.segments == options.segments \
        and np.allclose(initial_guess.mesh, mesh, rtol=0.0, atol=1e-12)
    if warm is not None and same_mesh and warm["x"].shape == (n_x,) and warm["lam_g"].shape == (n_g,):
        # Same transcription on the same mesh: restart from the previous primal-dual point (on a moved mesh
        # the old node values sit at the wrong times, and IPOPT takes longer from them than from a resample).
        x0, lam_x0, lam_g0 = warm["x"].copy(), warm["lam_x"].copy(), warm["lam_g"].copy()
    else:
        if initial_guess is None:
            q, v, a, u = initial_guess_arrays(biped, options, times)
        else:
            q, v, a, u = resample_gait(biped, initial_guess, times * (initial_guess.step_time / Tf))
        previous = None if initial_guess is None else initial_guess.virtual_constraints
        if degree is None:
            alpha0 = np.zeros(0)
        elif previous is not None and previous.degree == degree:
            alpha0 = previous.alpha.ravel(order="F")
        else:
            alpha0 = _alpha_guess(q, v, weights, degree)
        x0 = np.concatenate([layout.pack(q, v, a, u), _impact_guess(biped, q[-1], v[-1]), alpha0])
    return GaitNLP(options, layout, built.nlp.problem, lbx, ubx, np.concatenate(lbg), np.concatenate(ubg), x0,
                   built.nlp.blocks, built.impact_index, time.perf_counter() - t_start, lam_x0, lam_g0,
                   built.constraint_index, weights, built.nlp.derivatives, built.native)


@dataclass
class _Assembly:
    """An assembled gait NLP of one structure (no bounds, no guess): see :func:`_assembled`."""

    nlp: SeparableNLP
    #: Each stage with its kind (whose bounds its rows take), in assembly order.
    stages: list[tuple[GaitStage, Stage]]
    layout: CollocationLayout
    impact_index: slice
    constraint_index: slice | None
    native: tuple[bool, ...]


#: Bodies whose pieces and assembled NLPs are kept (least recently used first out), and assembled NLPs kept
#: per body: sweeps over bodies and refinement over segment counts would otherwise grow them without end.
MAX_BODIES = 8
MAX_ASSEMBLIES = 24
#: By body (:func:`~kneewalker.walker.fingerprint.body_fingerprint`): its pieces, and its assembled NLPs by
#: structure. Planners of the same body share them, so a new planner derives nothing.
_ASSEMBLIES: LRUCache[str, tuple[GaitStages, LRUCache[tuple, _Assembly]]] = LRUCache(MAX_BODIES)


def pieces_of(biped: Biped, symbolic: SymbolicWalker | None = None) -> GaitStages:
    """The gait pieces of ``biped``'s body, shared by every planner of it (``symbolic`` is used only if the
    body is new here; it must be ``biped``'s)."""
    return _body(biped, symbolic)[0]


def _body(biped: Biped, symbolic: SymbolicWalker | None) -> tuple[GaitStages, LRUCache[tuple, _Assembly]]:
    """The body's cache entry (its pieces and assembled NLPs), made the most recently used."""
    return _ASSEMBLIES.get_or_make(body_fingerprint(biped), lambda: (GaitStages(symbolic or SymbolicWalker(biped)),
                                                                     LRUCache(MAX_ASSEMBLIES)))


def with_human_class(options: GaitOptions, biped: Biped) -> GaitOptions:
    """``options`` with the human cost's speed class picked, if it is the cost and none is given: the class of the
    gait's dimensionless speed on ``biped`` (:func:`kneewalker.planning.human.speed_class_of`)."""
    if options.cost != "human" or options.human_class is not None:
        return options
    speed = froude_speed(options.step_length / options.step_time, biped)
    return replace(options, human_class=speed_class_of(speed))


def nlp_pieces(biped: Biped, options: GaitOptions) -> list[StageFunctions]:
    """The pieces the gait NLP of ``options`` is assembled from, in its stage order: segment, knot, clearance,
    boundary, then with virtual constraints theirs (and the zero-dynamics multiplier row if bounded)."""
    return [stage.functions for stage in _pieces(pieces_of(biped), with_human_class(options.validated(), biped),
                                                 _phase_weights(biped, options)).values()]


def _phase_weights(biped: Biped, options: GaitOptions) -> np.ndarray | None:
    return hip_phase_weights(biped) if options.virtual_constraint_degree is not None else None


def _pieces(pieces: GaitStages, o: GaitOptions, weights: np.ndarray | None) -> dict[str, GaitStage]:
    """The stages of ``o``'s NLP by name, in assembly order."""
    human = HumanCost(human_targets(o.human_class), o.human_weight * human_weight_scale(pieces.symbolic.biped)) \
        if o.cost == "human" else None
    kinds = [pieces.segment(o.method, o.cost, o.torque_weight, o.smoothness_weight, o.friction, human),
             pieces.knot(o.friction), pieces.clearance(), pieces.boundary()]
    degree = o.virtual_constraint_degree
    if degree is not None:
        kinds.append(pieces.virtual_constraints(degree, weights))
        if o.max_zero_dynamics_multiplier is not None:
            kinds.append(pieces.zero_dynamics_multiplier(degree, weights, o.segments + 1))
    return {kind.name: kind for kind in kinds}


def _assembled(biped: Biped, symbolic: SymbolicWalker | None, options: GaitOptions, weights: np.ndarray | None,
               compiled: bool) -> _Assembly:
    """The NLP's expressions and exact derivatives for ``options``' structure, built once per body
    (and again when more of its pieces have compiled twins ready)."""
    pieces, assemblies = _body(biped, symbolic)
    o = options
    N, degree = o.segments, o.virtual_constraint_degree
    kinds = _pieces(pieces, o, weights)
    twins = {name: NATIVE.twin(kind.functions) if compiled else None for name, kind in kinds.items()}
    native = tuple(twin is not None for twin in twins.values())
    key = (o.structure(), native)
    cached = assemblies.get(key)
    if cached is not None:
        return cached
    kinds = {name: replace(kind, functions=twins[name] or kind.functions) for name, kind in kinds.items()}
    layout = CollocationLayout(o.method, N, NQ, NQ)
    n_col = layout.n_variables
    n_alpha = 0 if degree is None else 3 * (degree + 1)
    x = ca.MX.sym("x", n_col + 8 + n_alpha)
    p = ca.MX.sym("p", 1 + N)  # parameters: one built problem serves every step time and mesh
    step_time, mesh = p[0], p[1:]
    knots = layout.knots()
    impact = n_col + np.arange(8)
    segment_parameters = ca.vertcat(mesh.T, ca.repmat(step_time, 1, N), ca.MX(ca.DM.ones(1, N) / N))
    if o.cost == "human":  # each segment's start, a fraction of the step: where the human curves are read
        segment_parameters = ca.vertcat(segment_parameters, ca.horzcat(0, ca.cumsum(mesh)[:-1].T))
    placed = [(kinds["segment"], Stage(kinds["segment"].functions, layout.segment_variables(), segment_parameters)),
              (kinds["knot"], Stage(kinds["knot"].functions, knots)),
              (kinds["clearance"], Stage(kinds["clearance"].functions, knots[:NQ, 1:-1])),
              (kinds["boundary"], Stage(kinds["boundary"].functions,
                                        np.concatenate([knots[:2 * NQ, 0], knots[:2 * NQ, -1], impact])[:, None]))]
    constraint_index = None
    if degree is not None:
        alpha = n_col + 8 + np.arange(n_alpha)
        count = N + 1
        per_knot = np.vstack([knots[:2 * NQ], np.repeat(alpha[:, None], count, axis=1),
                              np.repeat(knots[:NQ, :1], count, axis=1), np.repeat(knots[:NQ, -1:], count, axis=1)])
        vc = kinds["virtual_constraints"]
        placed.append((vc, Stage(vc.functions, per_knot, ca.repmat(step_time, 1, count))))
        if "zero_dynamics_multiplier" in kinds:
            whole = np.concatenate([knots[:NQ].T.ravel(), knots[NQ:2 * NQ, 0], knots[NQ:2 * NQ, -1], alpha])
            zd = kinds["zero_dynamics_multiplier"]
            placed.append((zd, Stage(zd.functions, whole[:, None])))
        constraint_index = slice(n_col + 8, n_col + 8 + n_alpha)
    nlp = assemble(x, p, [stage for _, stage in placed])
    return assemblies.put(key, _Assembly(nlp, placed, layout, slice(n_col, n_col + 8), constraint_index, native))


def _alpha_guess(q_rel: np.ndarray, v_rel: np.ndarray, weights: np.ndarray, degree: int) -> np.ndarray:
    """Bézier coefficients through the guess's controlled angles at s = k / M (column-major, as the NLP's)."""
    q_abs, _ = coordinates.to_absolute(q_rel, v_rel)
    theta = q_abs @ weights
    s = (theta - theta[0]) / (theta[-1] - theta[0])
    order = np.argsort(s)
    targets = np.linspace(0.0, 1.0, degree + 1)
    alpha = np.array([np.interp(targets, s[order], (q_abs @ CONTROLLED_LINKS.T)[order, j]) for j in range(3)])
    return alpha.ravel(order="F")


def resample_gait(biped: Biped, gait: Gait, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Relative q, v, a and T of a previous gait's grid at ``times`` (s of that gait)
    (:meth:`kneewalker.planning.gait.Gait.interpolate`);
    a from the walker's dynamics, so each node starts consistent."""
    q_abs, v_abs, T = gait.interpolate(times)
    q, v = coordinates.to_relative(q_abs, v_abs)
    a = np.array([biped.forward_dynamics(qi, vi, Ti, "relative") for qi, vi, Ti in zip(q, v, T, strict=True)])
    return q, v, a, T


@dataclass
class NLPSolution:
    """Raw outcome of an IPOPT solve of a :class:`GaitNLP`."""

    x: np.ndarray
    objective: float
    success: bool
    status: str
    iterations: int
    seconds: float
    nodes: dict[str, np.ndarray]
    lam_x: np.ndarray
    lam_g: np.ndarray
    setup_seconds: float = 0.0


#: How a solve starts (IPOPT's settings; see :data:`STARTS`).
Start = Literal["cold", "continuation", "refinement"]
#: IPOPT settings by how a solve starts. A restart from a previous solution starts with a small barrier
#: parameter (its complementarity is already small) and keeps the point off the bounds by little:
#: "continuation" (the problem's parameters moved, the active set may too, so a moderate barrier) and
#: "refinement" (the same problem on a new mesh keeps its active set: a smaller one).
STARTS: dict[str, dict] = {
    "cold": {},
    "continuation": {"ipopt.mu_init": 1e-4, "ipopt.warm_start_init_point": "yes",
                     "ipopt.warm_start_bound_push": 1e-6, "ipopt.warm_start_mult_bound_push": 1e-6},
    "refinement": {"ipopt.mu_init": 1e-6, "ipopt.warm_start_init_point": "yes",
                   "ipopt.warm_start_bound_push": 1e-6, "ipopt.warm_start_mult_bound_push": 1e-6},
}


def ipopt_options(derivatives: dict, *, start: Start = "cold", max_iter: int = 500, tol: float = 1e-8,
                  print_level: int = 0) -> dict:
    """The planners' IPOPT settings (MUMPS, exact derivatives ``derivatives`` of a separable NLP, how the solve
    starts: :data:`STARTS`)."""
    if start not in STARTS:
        raise InvalidArgumentError(f"start must be one of {', '.join(STARTS)}, got {start!r}")
    return {"ipopt.max_iter": max_iter, "ipopt.tol": tol, "ipopt.print_level": print_level, "print_time": False,
            "ipopt.sb": "yes", "ipopt.constr_viol_tol": 1e-9, "ipopt.linear_solver": "mumps",
            # MUMPS' own row/column scaling: the same iterations without it, 12-16% less time per solve here.
            "ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0, **derivatives, **STARTS[start]}


class IterationReport(ca.Callback):
    """IPOPT's progress, every ``every`` iterations: ``report(iteration, objective)`` (for long solves).

    Pass :meth:`options` with the solver's options; keep the object alive while the solver is.
    """

    def __init__(self, n_variables: int, n_rows: int, n_parameters: int, report: Callable[[int, float], None],
                 every: int = 250):
        ca.Callback.__init__(self)
        self.sizes = {"x": n_variables, "lam_x": n_variables, "g": n_rows, "lam_g": n_rows, "f": 1,
                      "lam_p": n_parameters}
        self.report, self.every, self.calls = report, every, 0
        self.construct("iteration_report", {})

    def options(self) -> dict:
        """The solver options that call this report."""
        return {"iteration_callback": self, "iteration_callback_step": self.every}

    def get_n_in(self) -> int:
        """CasADi's callback protocol: one input per solver output (x, f, g, lam_x, lam_g, lam_p)."""
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        """One output: 0, go on."""
        return 1

    def get_name_in(self, i: int) -> str:
        """The solver output's name."""
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        """The output's name."""
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        """Dense columns of the NLP's sizes."""
        return ca.Sparsity.dense(self.sizes[ca.nlpsol_out(i)], 1)

    def eval(self, arg):
        """Called by IPOPT every ``every`` iterations, from its start: report (from the first ``every`` on), and let
        it go on."""
        iteration = self.calls * self.every
        self.calls += 1
        if iteration > 0:
            self.report(iteration, float(arg[1]))
        return [0]


def make_solver(nlp: GaitNLP, *, start: Start = "cold", max_iter: int = 500, tol: float = 1e-8,
                print_level: int = 0) -> ca.Function:
    """The IPOPT solver (exact CasADi derivatives, MUMPS) of a built gait NLP.

    A solver serves every NLP of the same structure (:meth:`GaitNLP.structure`):
    step time, step length, ranges and torque limits are parameters and bounds.

    Args:
        start: "cold", or a restart from a previous solution (see :data:`STARTS`): "continuation"
            (a neighbouring problem's solution) or "refinement" (the same problem's, on another mesh).
    """
    opts = ipopt_options(nlp.derivatives, start=start, max_iter=max_iter, tol=tol, print_level=print_level)
    if nlp.options.virtual_constraint_degree is not None:
        # The constrained problem starts far from feasible (from a gait without the constraints):
        # IPOPT's adaptive barrier update took 84 iterations over its passes instead of 95 here.
        opts["ipopt.mu_strategy"] = "adaptive"
    return ca.nlpsol("gait", "ipopt", nlp.problem, opts)


def solve_gait_nlp(nlp: GaitNLP, solver: ca.Function | None = None, *, start: Start = "cold") -> NLPSolution:
    """Solve a built gait NLP.

    Args:
        nlp: from :func:`build_gait_nlp`.
        solver: from :func:`make_solver` for an NLP of the same structure (made here if None).
        start: when making the solver, how the solve starts (see :func:`make_solver`).

    Example:
        >>> from kneewalker.planning import GaitOptions
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> solution = solve_gait_nlp(build_gait_nlp(biped, GaitOptions.similar(biped)))
        >>> solution.success, solution.status, solution.x.shape
        (True, 'Solve_Succeeded', (600,))
    """
    t0 = time.perf_counter()
    solver = solver or make_solver(nlp, start=start)
    args = {"x0": nlp.x0, "lbx": nlp.lbx, "ubx": nlp.ubx, "lbg": nlp.lbg, "ubg": nlp.ubg,
            "p": np.concatenate(([nlp.options.step_time], nlp.options.mesh_fractions()))}
    if nlp.lam_g0 is not None:
        args.update({"lam_x0": nlp.lam_x0, "lam_g0": nlp.lam_g0})
    sol = solver(**args)
    seconds = time.perf_counter() - t0
    stats = solver.stats()
    x = np.array(sol["x"]).ravel()
    nodes = nlp.layout.unpack(x, nlp.options.mesh_fractions(), nlp.options.step_time)
    return NLPSolution(x, float(sol["f"]), bool(stats["success"]), str(stats["return_status"]),
                       int(stats["iter_count"]), seconds, nodes, np.array(sol["lam_x"]).ravel(),
                       np.array(sol["lam_g"]).ravel())


def nodes_to_absolute(nodes: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Relative node arrays -> absolute q (rad) and v (rad/s)."""
    return coordinates.to_absolute(nodes["q"], nodes["v"])
