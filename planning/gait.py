"""The periodic gait: collocation grid, 10th-order polynomial fit, after-solve checks, JSON files.

Joint trajectories are kept in **absolute** coordinates (the paper's q). Each
is fitted by a 10th-order polynomial in the scaled time ``s = 2 t / T - 1``
(Chebyshev basis, which is well conditioned on [-1, 1]); evaluation uses the
equivalent power-basis coefficients on the same scaled domain, all joints and
derivatives in one matrix product.

The default fit is the continuous least-squares (L2) projection of the
collocation's own interpolant over the whole step, a property of the
trajectory: two gaits that agree agree in their coefficients, whatever meshes
they were solved on (:func:`fit_coefficients`).
"""

from __future__ import annotations

import bisect
import json
import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, NamedTuple, get_args

import numpy as np
from numpy.polynomial import chebyshev as cheb

from kneewalker.planning.collocation import METHODS, Method, hermite_simpson_midpoint, segment_defects
from kneewalker.walker import Biped, coordinates, validate
from kneewalker.walker.errors import DataFileError, InvalidArgumentError
from kneewalker.walker.files import check_format, read_json, write_text_atomic
from kneewalker.walker.validate import MAX_SEGMENTS, MAX_STEP_LENGTH, MAX_STEP_TIME
from kneewalker.walker.virtual_constraints import VirtualConstraints

if TYPE_CHECKING:
    from kneewalker.planning.gait_nlp import Start

#: Bounds on a gait file's numbers: rad (angles and the angle polynomials' coefficients), rad/s, N m.
MAX_ANGLE, MAX_RATE, MAX_TORQUE = 1.0e3, 1.0e4, 1.0e6

FORMAT = "kneewalker-gait"
VERSION = 1
POLY_ORDER = 10
#: Polynomial fits (:func:`fit_coefficients`): "least-squares" (continuous L2, the default), "endpoints"
#: (continuous L2 held to the periodic states at both ends) and "nodes" (least squares at the grid nodes, the
#: fit of earlier releases, whose weighting follows the mesh).
Fit = Literal["least-squares", "endpoints", "nodes"]
#: The polynomial fits, as a tuple (see :data:`Fit`).
FITS: tuple[str, ...] = get_args(Fit)
#: Gait costs (see :func:`kneewalker.planning.optimize_gait`).
Cost = Literal["torque", "lagrangian", "human"]
COSTS: tuple[str, ...] = get_args(Cost)
#: Gauss-Legendre points per collocation segment of the continuous fits. On a segment the squared residual of
#: a cubic interpolant against a 10th-order polynomial has degree 20, which 11 points integrate exactly.
FIT_QUADRATURE_POINTS = 11


def hermite_interpolate(t: np.ndarray, q: np.ndarray, v: np.ndarray, times: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cubic Hermite interpolation of q (any units) with rates v through the nodes ``t`` (s) at ``times``.

    ``times`` are clamped to [t[0], t[-1]]. Returns q and dq/dt at ``times`` and the index of the node interval
    each falls in; (len(times), n) arrays for (len(t), n) ``q`` and ``v``.
    """
    times = np.asarray(times, float).reshape(-1)
    if times.size == 1:  # a walk's reference, every control period: the same arithmetic on scalars
        return _hermite_at(t, q, v, float(times[0]))
    times = np.clip(times, t[0], t[-1])
    i = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 2)
    h = (t[i + 1] - t[i])[:, None]
    s = ((times - t[i]) / h[:, 0])[:, None]
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    q_out = h00 * q[i] + h10 * h * v[i] + h01 * q[i + 1] + h11 * h * v[i + 1]
    dh00, dh10, dh01, dh11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
    v_out = (dh00 * q[i] + dh01 * q[i + 1]) / h + dh10 * v[i] + dh11 * v[i + 1]
    return q_out, v_out, i


def _hermite_at(t: np.ndarray, q: np.ndarray, v: np.ndarray, time: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`hermite_interpolate` at one time, operation for operation on numpy scalars (numpy's square is a
    product, and its cube of an array and of a scalar the same pow: 2,000,000 random cubes equal), without the
    arrays' overhead."""
    time = min(max(time, float(t[0])), float(t[-1])) if not math.isnan(time) else time
    i = min(max(bisect.bisect_right(t, time) - 1, 0), len(t) - 2)
    h = t[i + 1] - t[i]
    s = (time - t[i]) / h
    s2, s3 = s * s, s**3
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
    q_out = h00 * q[i] + h10 * h * v[i] + h01 * q[i + 1] + h11 * h * v[i + 1]
    dh00, dh10, dh01, dh11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
    v_out = (dh00 * q[i] + dh01 * q[i + 1]) / h + dh10 * v[i] + dh11 * v[i + 1]
    return q_out[None, :], v_out[None, :], np.array([i])


def collocation_quadrature(knots: np.ndarray, points: int = FIT_QUADRATURE_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Composite Gauss-Legendre rule over the segments between ``knots`` (s): nodes (s) and weights (s)."""
    x, w = np.polynomial.legendre.leggauss(points)
    a, b = knots[:-1, None], knots[1:, None]
    return (0.5 * (a + b) + 0.5 * (b - a) * x).reshape(-1), (0.5 * (b - a) * w).reshape(-1)


def fit_coefficients(fit: Fit, t: np.ndarray, q: np.ndarray, v: np.ndarray, step_time: float,
                     method: Method = "hermite-simpson") -> np.ndarray:
    """(4, 11) Chebyshev coefficients of the 10th-order polynomials in s = 2 t / T - 1 fitted to a gait grid.

    Args:
        fit: one of :data:`FITS`.

            * "least-squares" minimises the integral over the step of ``|p(t) - q(t)|^2``, where q(t) is the
              collocation's own interpolant: the cubic Hermite through the segment knots with q and dq/dt = v
              there. At a Hermite-Simpson solution its slope at each midpoint is the midpoint's v (Simpson's
              rule is the defect), and at a trapezoid solution it is the method's quadratic; the integral is
              exact by :data:`FIT_QUADRATURE_POINTS` Gauss points per segment. This is the paper's method
              (least squares on the optimizer's time grid, a uniform one in OptimTraj) in the limit of a fine
              grid, and so it does not move with where refinement puts the nodes.
            * "endpoints" is the same integral with q and dq/dt held exactly to the grid's first and last states
              (a KKT solve), so the reference passes through the periodic impact states.
            * "nodes" is least squares at the grid nodes (knots and midpoints): weighted wherever the mesh
              packs nodes, so two meshes of one gait fit differently. Kept to reproduce earlier releases.
        t: (n,) s, node times from 0 to ``step_time``; q, v: (n, 4) absolute angles (rad) and rates (rad/s).
        method: the collocation method of the grid ("hermite-simpson": the knots are every other node).
    """
    validate.choice("fit", fit, FITS)
    t, q, v = np.asarray(t, float), np.asarray(q, float), np.asarray(v, float)
    if fit == "nodes":
        return np.array([cheb.chebfit(2.0 * t / step_time - 1.0, q[:, j], POLY_ORDER) for j in range(4)])
    stride = 2 if method == "hermite-simpson" else 1
    knots = t[::stride]
    times, weights = collocation_quadrature(knots)
    values, _, _ = hermite_interpolate(knots, q[::stride], v[::stride], times)
    V = cheb.chebvander(2.0 * times / step_time - 1.0, POLY_ORDER)
    gram, rhs = V.T @ (weights[:, None] * V), V.T @ (weights[:, None] * values)
    if fit == "least-squares":
        return np.linalg.solve(gram, rhs).T
    # T_k(1) = 1, T_k(-1) = (-1)^k, T_k'(1) = k^2, T_k'(-1) = (-1)^(k+1) k^2; d/dt = 2/T d/ds.
    k = np.arange(POLY_ORDER + 1)
    sign = (-1.0) ** k
    C = np.vstack([sign, np.ones_like(sign), -sign * k**2 * (2.0 / step_time), k**2 * (2.0 / step_time)])
    n, m = gram.shape[0], C.shape[0]
    kkt = np.block([[gram, C.T], [C, np.zeros((m, m))]])
    held = np.vstack([q[0], q[-1], v[0], v[-1]])
    return np.linalg.solve(kkt, np.vstack([rhs, held]))[:n].T


@dataclass(frozen=True)
class GaitChecks:
    """After-solve checks computed with the numeric walker (not the NLP's own claims).

    Attributes:
        max_defect: largest Hermite-Simpson/trapezoid defect of the grid with
            accelerations from Pinocchio's forward dynamics (rad or rad/s).
        periodicity_error: max |impact(end state) - start state| on the grid (rad, rad/s).
        fit_error: max |polynomial - grid| over the grid nodes (rad).
        fit_impact_mismatch: max |impact(poly end) - poly start| (rad, rad/s):
            the mismatch each tracked step starts with.
        min_clearance: m, lowest swing-foot height of the polynomial gait in the middle 80% of the step.
        min_knee_flexion: rad, smallest knee flexion of the polynomial gait (< 0 = hyperextension).
        min_normal_force: N, smallest stance normal force on the grid.
        max_friction_ratio: largest ``|F_t| / F_n`` on the grid.
        replay_error: rad, the largest replay error of a segment (see :func:`replay_errors`).
        replay_error_median: rad, the median over the segments.
        replay_worst_segment: index of the segment with the largest replay error (0 = first).
        segment_replay_errors: rad, the replay error of every segment, in time order.

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> checks = optimize_gait(Biped.default()).checks
        >>> bool(checks.replay_error < 1e-4), bool(checks.min_clearance >= 0.0), bool(checks.periodicity_error < 1e-9)
        (True, True, True)
    """

    max_defect: float
    periodicity_error: float
    fit_error: float
    fit_impact_mismatch: float
    min_clearance: float
    min_knee_flexion: float
    min_normal_force: float
    max_friction_ratio: float
    replay_error: float = math.nan
    replay_error_median: float = math.nan
    replay_worst_segment: int = -1
    segment_replay_errors: tuple[float, ...] = ()


@dataclass
class SolverReport:
    """How a gait was solved (:attr:`Gait.solver`); None where a stage did not happen (a gait fitted to a grid
    of its own has only ``fit``).

    Attributes:
        status: IPOPT's return status of the last pass.
        iterations: IPOPT iterations of the last pass (a failed warm restart's included).
        seconds: s, IPOPT's time in the last pass.
        build_seconds, setup_seconds: s, building the last pass's NLP and its solver.
        objective: the last pass's cost.
        start: how the last pass started: "cold", "continuation" or "refinement" (IPOPT's settings).
        warm_failed: the last pass's warm restart failed and it was solved again cold.
        variables, constraints: the NLP's size.
        compiled_pieces, pieces: how many of the NLP's pieces ran compiled, of how many.
        fit: the polynomial fit (one of :data:`FITS`).
        refinements: mesh refinement passes after the first solve.
        replay_tolerance: rad, the replay error refinement aimed at (None without refinement).
        mesh: the final segment widths, fractions of the step.
        pass_segments, pass_iterations: the segments and IPOPT iterations of each pass, in order (the mesh
            history).
        iterations_total, total_seconds: over every pass (s, the checks included).
        passive_ankle: the ankle torque was fixed at 0.
        touchdown_reach: m, the walker's reach at touchdown within the joint ranges.
        continued: the first pass converged as a warm restart from its guess (a continuation's branch).
        predicted: a family member started from the predictions of the two before it.
        starts: the multi-start's starts (None: the gait was not planned on the canonical mesh).
        optima: the distinct optima the starts reached on the canonical mesh within 1% of the best cost, best
            first: each ``{"objective", "distance" (rad, largest |q| from the best over the step), "starts"}``.
        extras: anything else a solver or an older file recorded.

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> gait = optimize_gait(Biped.default())
        >>> report = gait.solver
        >>> report.status, report.fit, report.pass_segments[-1] == gait.segments  # the last mesh is the gait's
        ('Solve_Succeeded', 'least-squares', True)
    """

    status: str | None = None
    iterations: int | None = None
    seconds: float | None = None
    build_seconds: float | None = None
    setup_seconds: float | None = None
    objective: float | None = None
    start: Start | None = None
    warm_failed: bool | None = None
    variables: int | None = None
    constraints: int | None = None
    compiled_pieces: int | None = None
    pieces: int | None = None
    fit: Fit = "least-squares"
    refinements: int | None = None
    replay_tolerance: float | None = None
    mesh: list[float] | None = None
    pass_segments: list[int] | None = None
    pass_iterations: list[int] | None = None
    iterations_total: int | None = None
    total_seconds: float | None = None
    passive_ankle: bool | None = None
    touchdown_reach: float | None = None
    continued: bool | None = None
    predicted: bool | None = None
    starts: int | None = None
    optima: list[dict[str, float]] | None = None
    extras: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """As gait files store it: the fields that are set, then the extras."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "extras"}
        return {**{k: v for k, v in out.items() if v is not None}, **self.extras}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SolverReport:
        """From :meth:`to_dict` output (or an older file's solver dictionary: unknown keys become extras)."""
        names = {f.name for f in fields(cls)} - {"extras"}
        known = {k: v for k, v in data.items() if k in names and v is not None}
        return cls(**known, extras={k: v for k, v in data.items() if k not in names})


#: RK4 steps per segment of the replay. Its own error stays orders below the tolerance: on the default
#: gait 1.3e-9 rad against 96 steps, where the replay error is 8e-6.
REPLAY_SUBSTEPS = 16


def replay_errors(biped: Biped, t: np.ndarray, q: np.ndarray, v: np.ndarray, T: np.ndarray, method: Method,
                  substeps: int = REPLAY_SUBSTEPS) -> np.ndarray:
    """How far each collocation segment, replayed with the numeric walker, lands from the next knot (rad).

    Each segment starts from its knot's state (absolute q, v on the grid ``t``) and is integrated open
    loop with Pinocchio's rolling dynamics under the collocation's own torque interpolation (quadratic
    through the knots and midpoint for Hermite-Simpson, linear for trapezoid), by RK4 with ``substeps``
    steps. The error is the largest |q| difference (relative coordinates) at the next knot. Unlike the
    collocation defects, which vanish at the solution by construction, it measures the transcription's
    accuracy.
    """
    stride = 2 if method == "hermite-simpson" else 1
    qr, vr = coordinates.to_relative(q, v)
    start = stride * np.arange((len(t) - 1) // stride)
    end = start + stride
    h = (t[end] - t[start])[:, None]
    T0, T1 = T[start], T[end]
    Tm = T[start + 1] if stride == 2 else 0.5 * (T0 + T1)
    data = biped.create_data()
    embedding_t = biped.embedding.T
    offset = biped.to_floating(np.zeros(4))[0]

    def f(x: np.ndarray, s: float) -> np.ndarray:
        # Every segment at once: x is (segments, 8), s the fraction of each segment elapsed.
        torque = T0 * (1 - s) * (1 - 2 * s) + Tm * 4 * s * (1 - s) + T1 * s * (2 * s - 1)
        qf, vf = x[:, :4] @ embedding_t + offset, x[:, 4:] @ embedding_t
        a = [biped.stance_acceleration(data, qf[k], vf[k], torque[k])[2:6] for k in range(len(x))]
        return np.hstack((x[:, 4:], a))

    x = np.hstack((qr[start], vr[start]))
    dt = h / substeps
    for j in range(substeps):
        s0 = j / substeps
        k1 = f(x, s0)
        k2 = f(x + 0.5 * dt * k1, s0 + 0.5 / substeps)
        k3 = f(x + 0.5 * dt * k2, s0 + 0.5 / substeps)
        k4 = f(x + dt * k3, s0 + 1.0 / substeps)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.abs(x[:, :4] - qr[end]).max(axis=1)


class GaitGrid(NamedTuple):
    """A gait's collocation nodes, in absolute coordinates (:mod:`kneewalker.walker.coordinates`).

    Attributes:
        t: (n,) s from the step's start.
        q, v: (n, 4) absolute angles (rad) and rates (rad/s).
        T: (n, 4) physical joint torques (N m).

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> grid = optimize_gait(Biped.default()).grid  # the nodes of every Hermite-Simpson segment
        >>> grid.q.shape == grid.v.shape == grid.T.shape, float(grid.t[0]), bool((grid.t[1:] > grid.t[:-1]).all())
        (True, 0.0, True)
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    T: np.ndarray


@dataclass
class Gait:
    """One periodic step of the walker.

    Attributes:
        step_time: s.
        step_length: m, foot-centre to foot-centre at touchdown.
        grid_t: (n,) s, collocation node times.
        grid_q, grid_v: (n, 4) absolute angles (rad) and rates (rad/s) at the nodes.
        grid_T: (n, 4) physical joint torques (N m) at the nodes.
        coefficients: (4, 11) Chebyshev coefficients of q(s), s = 2 t / T - 1.
        method, cost, segments: how it was planned.
        solver: how it was solved (:class:`SolverReport`).
        checks: :class:`GaitChecks` (None until :meth:`check` is run).
        urdf: the walker URDF the gait was planned for.
        body: the fingerprint of that walker's body.

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> gait = optimize_gait(Biped.default())
        >>> q, v, T = gait.interpolate([0.0, 0.5 * gait.step_time])  # absolute rad, rad/s; joint torques, N m
        >>> q.shape, T.shape
        ((2, 4), (2, 4))
        >>> bool(gait.checks.periodicity_error < 1e-9)  # the impact map takes the last state to the first
        True
    """

    step_time: float
    step_length: float
    grid_t: np.ndarray
    grid_q: np.ndarray
    grid_v: np.ndarray
    grid_T: np.ndarray
    coefficients: np.ndarray
    method: Method
    cost: Cost
    segments: int
    solver: SolverReport = field(default_factory=SolverReport)
    checks: GaitChecks | None = None
    urdf: str = ""
    #: The virtual constraints the gait satisfies at its knots (a hybrid-zero-dynamics gait), else None.
    virtual_constraints: VirtualConstraints | None = None
    #: In-memory primal-dual point of the solve (not saved): lets a warm start resume exactly.
    solver_state: dict[str, np.ndarray] | None = field(default=None, repr=False, compare=False)
    #: The body it was planned for (:func:`kneewalker.walker.fingerprint.body_fingerprint`; "" if unknown).
    body: str = ""

    def __post_init__(self) -> None:
        T = self.step_time
        power = np.array([cheb.cheb2poly(c) for c in self.coefficients])  # (4, 11) in s
        dpower = np.array([np.polynomial.polynomial.polyder(p) for p in power]) * (2.0 / T)
        ddpower = np.array([np.polynomial.polynomial.polyder(p, 2) for p in power]) * (2.0 / T) ** 2
        stacked = np.zeros((12, POLY_ORDER + 1))
        stacked[0:4] = power
        stacked[4:8, :POLY_ORDER] = dpower
        stacked[8:12, : POLY_ORDER - 1] = ddpower
        self._stacked = stacked
        self._powers = np.arange(POLY_ORDER + 1)
        self._cache_t = math.nan
        self._cache = np.zeros(12)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_grid(cls, grid: GaitGrid, *, step_time: float, step_length: float, method: Method, cost: Cost,
                  segments: int, solver: SolverReport | None = None, urdf: str = "",
                  fit: Fit = "least-squares") -> Gait:
        """Fit the 10th-order polynomials to an absolute-coordinate grid.

        Args:
            grid: the nodes (:class:`GaitGrid`: times in s from the step's start, absolute angles, rates, torques).
            fit: "least-squares" (the paper's, as a continuous L2 fit of the collocation's interpolant: the
                polynomials miss the impact map a little, so each tracked step starts with a mismatch),
                "endpoints" (the same, held exactly to the periodic states at both ends) or "nodes" (least
                squares at the grid nodes, which depends on the mesh); see :func:`fit_coefficients`.
        """
        t, q, v, T = grid
        coefficients = fit_coefficients(fit, t, q, v, step_time, method)
        solver = replace(solver or SolverReport(), fit=fit)
        return cls(step_time, step_length, np.asarray(t, float), np.asarray(q, float), np.asarray(v, float),
                   np.asarray(T, float), coefficients, method, cost, segments, solver, None, urdf)

    def refit(self, fit: Fit, biped: Biped | None = None) -> Gait:
        """The same grid with its polynomials fitted another way (one of :data:`FITS`), checked with ``biped``
        if given (the checks hold the fit's error and impact mismatch); ``self`` is left as it is."""
        gait = Gait.from_grid(self.grid, step_time=self.step_time, step_length=self.step_length, method=self.method,
                              cost=self.cost, segments=self.segments, solver=self.solver, urdf=self.urdf, fit=fit)
        gait.virtual_constraints, gait.body = self.virtual_constraints, self.body
        if biped is not None:
            gait.check(biped)
        return gait

    @property
    def grid(self) -> GaitGrid:
        """The collocation nodes as one record (the arrays themselves, not copies)."""
        return GaitGrid(self.grid_t, self.grid_q, self.grid_v, self.grid_T)

    @property
    def mesh(self) -> np.ndarray:
        """Segment widths of the collocation grid as fractions of the step time."""
        stride = 2 if self.method == "hermite-simpson" else 1
        return np.diff(self.grid_t[::stride]) / self.step_time

    @property
    def power_coefficients(self) -> np.ndarray:
        """(12, 11) coefficients of q, v, a (rad, rad/s, rad/s^2) in powers 0..10 of s = 2 t / T - 1 (a copy)."""
        return self._stacked.copy()

    @property
    def fit(self) -> str:
        """How the polynomials were fitted (one of :data:`FITS`)."""
        return self.solver.fit

    # ------------------------------------------------------------------ evaluation
    def desired(self, t: float) -> np.ndarray:
        """(12,) = q (rad), v (rad/s), a (rad/s^2) at time t (s) since step start; t clamped to [0, T].

        The array is read-only and shared until the next call with another t (controllers call
        this every control period; one matrix product serves all joints and derivatives).
        """
        if t != self._cache_t:
            tc = min(max(t, 0.0), self.step_time)
            s = 2.0 * tc / self.step_time - 1.0
            self._cache = self._stacked @ (s ** self._powers)
            self._cache.flags.writeable = False
            self._cache_t = t
        return self._cache

    def desired_at(self, times: np.ndarray) -> np.ndarray:
        """(n, 12): :meth:`desired` at each of ``times`` (s, clamped to [0, T]) in one matrix product (equal to it
        up to the order of the sums, about 1e-16 relative).

        Example:
            >>> import numpy as np
            >>> from kneewalker.planning import optimize_gait
            >>> from kneewalker.walker import Biped
            >>> gait = optimize_gait(Biped.default())
            >>> many = gait.desired_at([0.0, 0.3, gait.step_time])
            >>> many.shape, bool(np.allclose(many[1], gait.desired(0.3), rtol=1e-13, atol=1e-12))
            ((3, 12), True)
        """
        tc = np.clip(np.asarray(times, dtype=float).reshape(-1), 0.0, self.step_time)
        s = 2.0 * tc / self.step_time - 1.0
        return (self._stacked @ (s[None, :] ** self._powers[:, None])).T

    def start_state(self) -> tuple[np.ndarray, np.ndarray]:
        """The periodic orbit's state at the step start (absolute, rad and rad/s): the grid's first node."""
        return self.grid_q[0].copy(), self.grid_v[0].copy()

    def q(self, t: float) -> np.ndarray:
        """Desired absolute angles (4,) in rad at time t (s)."""
        return self.desired(t)[0:4].copy()

    def v(self, t: float) -> np.ndarray:
        """Desired absolute rates (4,) in rad/s at time t (s)."""
        return self.desired(t)[4:8].copy()

    def a(self, t: float) -> np.ndarray:
        """Desired absolute accelerations (4,) in rad/s^2 at time t (s)."""
        return self.desired(t)[8:12].copy()

    def sample(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, v, a at each of ``times`` (s): three (len(times), 4) arrays."""
        out = np.array([self.desired(float(t)).copy() for t in np.asarray(times, float).reshape(-1)])
        out = out.reshape(-1, 12)
        return out[:, 0:4], out[:, 4:8], out[:, 8:12]

    def interpolate(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The collocation grid between its nodes at ``times`` (s, clamped to the step): absolute q (rad) and v
        (rad/s) by cubic Hermite interpolation, exact at the nodes (unlike the polynomials), and T (N m)
        linearly; three (len(times), 4) arrays."""
        t = self.grid_t
        times = np.clip(np.asarray(times, float).reshape(-1), t[0], t[-1])
        q, v, _ = hermite_interpolate(t, self.grid_q, self.grid_v, times)
        T = np.column_stack([np.interp(times, t, self.grid_T[:, j]) for j in range(4)])
        return q, v, T

    @property
    def walking_speed(self) -> float:
        """m/s, step length over step time."""
        return self.step_length / self.step_time

    def positive_work(self) -> float:
        """J per step: the integral of sum_i |T_i qd_rel,i| over the grid (trapezoid rule)."""
        _, v_rel = coordinates.to_relative(self.grid_q, self.grid_v)
        power = np.abs(self.grid_T * v_rel).sum(axis=1)
        return float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(self.grid_t)))

    def cost_of_transport(self, total_mass: float) -> float:
        """Positive actuator work per weight and distance, dimensionless: W / (m g d)."""
        return self.positive_work() / (total_mass * 9.81 * self.step_length)

    # ------------------------------------------------------------------ checks
    def check(self, biped: Biped) -> GaitChecks:
        """Compute :class:`GaitChecks` with the numeric walker and store them in ``self.checks``."""
        t, q, v, T = self.grid_t, self.grid_q, self.grid_v, self.grid_T
        qr, vr = coordinates.to_relative(q, v)
        a = np.array([biped.forward_dynamics(qi, vi, Ti, "relative") for qi, vi, Ti in zip(qr, vr, T, strict=True)])
        # The transcription's own defect formulas, with accelerations from Pinocchio instead of the NLP.
        defects = []
        stride = 2 if self.method == "hermite-simpson" else 1
        for k in range(self.segments):
            i0, i1 = stride * k, stride * (k + 1)
            args = (qr[i0], vr[i0], a[i0], qr[i1], vr[i1], a[i1], t[i1] - t[i0])
            vm = am = None
            if stride == 2:
                qm, vm = hermite_simpson_midpoint(*args)
                am = biped.forward_dynamics(qm, vm, T[i0 + 1], "relative")
            defects.extend(float(np.abs(d).max()) for d in segment_defects(self.method, *args, vm, am))
        after = biped.impact(q[-1], v[-1])
        periodicity = max(np.abs(after.q - q[0]).max(), np.abs(after.v - v[0]).max())

        fit_q, fit_v, _ = self.sample(t)
        fit_error = float(np.abs(fit_q - q).max())
        q_end, v_end = self.q(self.step_time), self.v(self.step_time)
        poly_after = biped.impact(q_end, v_end)
        mismatch = max(np.abs(poly_after.q - self.q(0.0)).max(), np.abs(poly_after.v - self.v(0.0)).max())

        fine = np.linspace(0.1 * self.step_time, 0.9 * self.step_time, 161)
        fq, _, _ = self.sample(fine)
        clearance = min(biped.swing_foot_height(qi) for qi in fq)
        all_q, _, _ = self.sample(np.linspace(0.0, self.step_time, 201))
        knee = min(min(biped.knee_flexion(qi)) for qi in all_q)
        forces = [biped.contact_force(qi, vi, Ti) for qi, vi, Ti in zip(q, v, T, strict=True)]
        replay = replay_errors(biped, t, q, v, T, self.method)
        self.checks = GaitChecks(
            max_defect=float(max(defects)), periodicity_error=float(periodicity), fit_error=fit_error,
            fit_impact_mismatch=float(mismatch), min_clearance=float(clearance), min_knee_flexion=float(knee),
            min_normal_force=float(min(f.normal for f in forces)),
            max_friction_ratio=float(max(f.friction_ratio for f in forces)),
            replay_error=float(replay.max()), replay_error_median=float(np.median(replay)),
            replay_worst_segment=int(np.argmax(replay)), segment_replay_errors=tuple(replay.tolist()))
        return self.checks

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (versioned)."""
        return {
            "format": FORMAT, "version": VERSION,
            "step_time": self.step_time, "step_length": self.step_length,
            "method": self.method, "cost": self.cost, "segments": self.segments, "urdf": self.urdf, "body": self.body,
            "polynomial": {"order": POLY_ORDER, "basis": "chebyshev", "domain": "s = 2 t / step_time - 1",
                           "fit": self.fit,
                           "coordinates": "absolute", "coefficients": self.coefficients.tolist()},
            "grid": {"t": self.grid_t.tolist(), "q": self.grid_q.tolist(), "v": self.grid_v.tolist(),
                     "T": self.grid_T.tolist()},
            "solver": self.solver.to_dict(),
            "checks": None if self.checks is None else self.checks.__dict__,
            "virtual_constraints": None if self.virtual_constraints is None else self.virtual_constraints.to_dict(),
        }

    def save(self, path: str | Path) -> Path:
        """Write the gait as JSON atomically (a failed write leaves no partial file)."""
        return write_text_atomic(path, json.dumps(self.to_dict(), indent=1))

    @classmethod
    def load(cls, path: str | Path) -> Gait:
        """Read a gait JSON file.

        Raises:
            DataFileError: missing, not JSON, not a kneewalker gait, another version, or malformed.
        """
        return cls.from_dict(read_json(path, "gait"), source=str(path))

    @classmethod
    def from_dict(cls, data: Any, source: str = "gait") -> Gait:
        """Rebuild a gait from :meth:`to_dict` output; ``source`` names it in error messages."""
        check_format(data, source, FORMAT, VERSION, "gait")
        try:
            grid = data["grid"]
            arrays = {k: np.asarray(grid[k], dtype=float) for k in ("t", "q", "v", "T")}
            coefficients = np.asarray(data["polynomial"]["coefficients"], dtype=float)
            if arrays["t"].ndim != 1:
                raise ValueError("grid 't' must be a list of times")
            n = arrays["t"].shape[0]
            if coefficients.shape != (4, POLY_ORDER + 1) or any(arrays[k].shape != (n, 4) for k in "qvT"):
                raise ValueError("array shapes do not match")
            if not all(np.all(np.isfinite(x)) for x in (*arrays.values(), coefficients)):
                raise ValueError("non-finite numbers")
            for what, values, bound in (("polynomial coefficients", coefficients, MAX_ANGLE), ("grid q", arrays["q"],
                                        MAX_ANGLE), ("grid v", arrays["v"], MAX_RATE), ("grid T", arrays["T"],
                                        MAX_TORQUE)):
                if np.abs(values).max() > bound:
                    raise ValueError(f"{what} reach {np.abs(values).max():.3g}, beyond the {bound:g} a gait can hold")
            step_time = _bounded_field(data, "step_time", MAX_STEP_TIME, "s")
            step_length = _bounded_field(data, "step_length", MAX_STEP_LENGTH, "m")
            method, segments = data["method"], data["segments"]
            if method not in METHODS:
                raise ValueError(f"'method' must be one of {', '.join(METHODS)}, got {method!r}")
            if isinstance(segments, bool) or not isinstance(segments, int) or not 1 <= segments <= MAX_SEGMENTS:
                raise ValueError(f"'segments' must be a whole number from 1 to {MAX_SEGMENTS}, got {segments!r}")
            nodes = (2 if method == "hermite-simpson" else 1) * segments + 1
            if n != nodes:
                raise ValueError(f"the grid has {n} nodes, {method} with {segments} segments has {nodes}")
            t = arrays["t"]
            if np.any(np.diff(t) <= 0) or abs(t[0]) > 1e-9 or abs(t[-1] - step_time) > 1e-6 * step_time:
                raise ValueError(f"grid times must rise from 0 to the step time {step_time} s")
            checks = GaitChecks(**{**data["checks"], "segment_replay_errors": tuple(
                data["checks"].get("segment_replay_errors", ()))}) if data.get("checks") else None
            constraints = data.get("virtual_constraints")
            if constraints is not None:
                try:
                    constraints = VirtualConstraints.from_dict(constraints, source)
                except InvalidArgumentError as exc:
                    raise ValueError(str(exc).removeprefix(f"{source}: ")) from exc
                if constraints.phase_weights.shape != (4,):
                    raise ValueError("virtual_constraints must have 4 phase weights")
                falls = np.flatnonzero(np.diff(arrays["q"] @ constraints.phase_weights) <= 0.0)
                if falls.size:
                    k = int(falls[0])
                    raise ValueError(f"virtual_constraints: the phase c . q is not monotonic over the gait (it "
                                     f"falls between t = {arrays['t'][k]:.4f} and {arrays['t'][k + 1]:.4f} s)")
            return cls(step_time, step_length, arrays["t"], arrays["q"], arrays["v"],
                       arrays["T"], coefficients, method, str(data["cost"]), segments,
                       SolverReport.from_dict(dict(data.get("solver") or {})), checks, str(data.get("urdf", "")),
                       constraints, body=str(data.get("body", "")))
        except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
            raise DataFileError(f"{source}: malformed gait file ({exc})") from exc


def _bounded_field(data: dict[str, Any], key: str, upper: float, unit: str) -> float:
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value <= upper:
        raise ValueError(f"'{key}' must be a number in (0, {upper:g}] {unit}, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class GaitExtremes:
    """A gait's extreme angles and torques (for results.json; :mod:`kneewalker.planning.human` compares the whole
    stride with human data).

    Attributes:
        hip_flexion_range: (max, min) thigh angle from the downward vertical over a
            stride, degrees, + = thigh forward (flexion).
        peak_swing_knee: degrees, largest swing-knee flexion.
        peak_stance_knee: degrees, largest stance-knee flexion.
        speed: m/s.
        peak_torque: N m per joint (ankle, stance knee, hip, swing knee) on the grid.
    """

    hip_flexion_range: tuple[float, float]
    peak_swing_knee: float
    peak_stance_knee: float
    speed: float
    peak_torque: tuple[float, float, float, float]


def gait_extremes(gait: Gait) -> GaitExtremes:
    """:class:`GaitExtremes` of a gait, from its polynomials (angles) and grid (torques)."""
    q, _, _ = gait.sample(np.linspace(0.0, gait.step_time, 201))
    stance_thigh, stance_knee, swing_thigh, swing_knee = (np.degrees(a) for a in coordinates.leg_angles(q.T))
    hip = np.concatenate([stance_thigh, swing_thigh])
    peak = np.abs(gait.grid_T).max(axis=0)
    return GaitExtremes((float(hip.max()), float(hip.min())), float(swing_knee.max()), float(stance_knee.max()),
                        gait.walking_speed, tuple(float(x) for x in peak))  # type: ignore[arg-type]
