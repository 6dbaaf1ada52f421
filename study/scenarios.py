"""Scenarios of the paper's study: controllers, torque limits, model mismatch, thresholds, Floquet multipliers."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from kneewalker.study.controllers import (
    controller_entry,
)
from kneewalker.study.records import PAPER_SMC_EPSILON
from kneewalker.walker.biped import Biped
from kneewalker.walker.errors import InvalidArgumentError
from kneewalker.walker.result import SimResult
from kneewalker.walker.settings import WalkSettings
from kneewalker.walker.simulator import Simulator
from kneewalker.walker.variants import urdf_variant


def make_controller(kind: str, biped: Biped, gait, *, omega_n: float | None = None,
                    torque_limits: np.ndarray | None = None, smc_epsilon: float | None = None):
    """A controller of the walker's nominal model tracking ``gait`` with the paper's gains.

    Args:
        kind: "ctm" (omega_n 40 rad/s), "smc" (omega_n 15, eps 0.5, eta_c 1, K 21/16/5/5), "qp"
            (computed torque with a box QP on the torques, omega_n 40), "hzd-smc" (super-twisting on the virtual
            constraints, lam 40, L 2000) or "hzd" (hybrid zero dynamics on
            the gait's virtual constraints, output omega_n 40, the ankle passive).
        biped: the controller's model (not necessarily the plant).
        gait: the reference (a :class:`kneewalker.planning.Gait`).
        omega_n: override of the natural frequency, rad/s.
        torque_limits: (4,) N m, used by "qp" (the others are saturated by the simulator).
        smc_epsilon: rad/s, override of SMC's boundary layer (the paper's 0.5); ignored by the others.

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> smc = make_controller("smc", biped, optimize_gait(biped), smc_epsilon=1.0)  # the paper's gains, eps 1
        >>> type(smc).__name__
        'SlidingMode'
    """
    entry = controller_entry(kind)
    settings = dict(entry.settings)
    if omega_n is not None:
        settings["omega_n"] = omega_n
    if smc_epsilon is not None and kind == "smc":
        settings["epsilon"] = smc_epsilon
    return entry.build(biped.dynamics_model("absolute"), gait, settings, torque_limits)


def ankle_limits(limit: float | None) -> np.ndarray | None:
    """Torque limits with only the ankle bounded (N m); None when ``limit`` is None.

    Example:
        >>> ankle_limits(30.0).tolist(), ankle_limits(None)  # N m: only the ankle bounded
        ([30.0, inf, inf, inf], None)
    """
    return None if limit is None else np.array([float(limit), np.inf, np.inf, np.inf])


@dataclass
class StudyContext:
    """The walker, its gait, how every run is simulated and controlled, and the plants built so far.

    Attributes:
        biped: the walker the controllers are designed for; gait: the reference they track.
        walk: how every run is simulated: backend, clock, control rate, floor
            (:class:`kneewalker.walker.WalkSettings`).
        smc_epsilon: rad/s, SMC's boundary layer (the paper's 0.5).

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.study import StudyContext, run_scenario
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> context = StudyContext(biped, optimize_gait(biped))
        >>> run_scenario(context, "smc", steps=2, mass_scale=0.9).steps_completed  # the plant 10% lighter
        2
        >>> context.on_floor(0.6).walk.friction  # the same walker and gait on a floor of mu 0.6
        0.6
    """

    biped: Biped
    gait: Any
    walk: WalkSettings = field(default_factory=WalkSettings)
    smc_epsilon: float = PAPER_SMC_EPSILON
    _plants: dict[float, Biped] = field(default_factory=dict)

    def on_floor(self, friction: float | None, kinetic_friction: float | None = None) -> StudyContext:
        """The same context on another floor (its plants shared): mu, mu_k as in
        :class:`kneewalker.walker.WalkSettings`."""
        return replace(self, walk=replace(self.walk, friction=friction, kinetic_friction=kinetic_friction))

    def plant(self, mass_scale: float) -> Biped:
        """The walker with masses and inertias scaled by ``mass_scale`` (cached)."""
        if mass_scale == 1.0:
            return self.biped
        if mass_scale not in self._plants:
            self._plants[mass_scale] = Biped.from_urdf(urdf_variant(self.biped.urdf_path, mass_scale=mass_scale))
        return self._plants[mass_scale]


def run_scenario(context: StudyContext, controller: str, *, steps: int = 4, ankle_limit: float | None = None,
                 torque_limits: np.ndarray | None = None, mass_scale: float = 1.0, plant: Biped | None = None,
                 omega_n: float | None = None, q0: np.ndarray | None = None,
                 v0: np.ndarray | None = None) -> SimResult:
    """Walk ``steps`` steps with one controller.

    Args:
        context: walker, gait and plant cache.
        controller: a registered controller's name (:func:`kneewalker.study.controllers.controller_names`:
            "ctm", "smc", "qp", "hzd", "hzd-smc" and any registered since).
        steps: steps to walk.
        ankle_limit: N m bound on the ankle (others unlimited); ignored if ``torque_limits`` is given.
        torque_limits: (4,) N m bounds on all joints.
        mass_scale: the plant's masses and inertias relative to the controller's model.
        plant: another walker to simulate (e.g. from its own URDF); overrides ``mass_scale``.
        omega_n: rad/s, override of the controller's natural frequency.
        q0, v0: start state (absolute); default the gait's periodic start.

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> context = StudyContext(biped, optimize_gait(biped))
        >>> result = run_scenario(context, "smc", steps=4, mass_scale=1.1)  # SMC on a plant 10% heavier
        >>> result.steps_completed, result.info.controller_kind, result.info.mass_scale
        (4, 'smc', 1.1)
    """
    limits = torque_limits if torque_limits is not None else ankle_limits(ankle_limit)
    ctrl = make_controller(controller, context.biped, context.gait, omega_n=omega_n, torque_limits=limits,
                           smc_epsilon=context.smc_epsilon)
    sim = Simulator(context.biped, ctrl, context.walk, plant=plant or context.plant(mass_scale), torque_limits=limits,
                    step_time=context.gait.step_time)
    result = sim.run(steps, q0, v0)
    return replace(result, info=replace(result.info, controller_kind=controller, mass_scale=mass_scale,
                                        ankle_limit=None if limits is None else float(limits[0])))


@dataclass(frozen=True)
class Threshold:
    """Smallest ankle torque limit that still walks the requested steps.

    Attributes:
        controller: a registered controller's name (:func:`kneewalker.study.controllers.controller_names`:
            "ctm", "smc", "qp", "hzd", "hzd-smc" and any registered since).
        steps: steps required.
        walks_at: N m, a limit at which all ``steps`` were walked.
        fails_at: N m, a limit below it (by at most ``tolerance``) at which they were not.
        tolerance: N m.
        evaluations: number of simulations run.

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> from kneewalker.study import StudyContext, torque_threshold
        >>> t = torque_threshold(StudyContext(biped, optimize_gait(biped)), "smc", steps=1, high=60.0, tolerance=5.0)
        >>> isinstance(t, Threshold), t.steps, t.tolerance
        (True, 1, 5.0)
    """

    controller: str
    steps: int
    walks_at: float
    fails_at: float
    tolerance: float
    evaluations: int


def torque_threshold(context: StudyContext, controller: str, *, steps: int = 4, low: float = 0.0,
                     high: float | None = None, tolerance: float = 0.5, mass_scale: float = 1.0,
                     joint: int = 0) -> Threshold:
    """Bisection on one joint's torque limit (default the ankle) for walking ``steps`` steps.

    Args:
        low: N m, a limit assumed (and checked) to fail; 0 means "no torque at all".
        high: N m, a limit that walks; default: 1.5 x the unlimited run's peak torque on that joint.
        tolerance: N m, bracket width at which to stop.
        joint: 0 ankle, 1 stance knee, 2 hip, 3 swing knee.

    Raises:
        InvalidArgumentError: if ``high`` does not walk (nothing to bracket).

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> from kneewalker.study import StudyContext
        >>> t = torque_threshold(StudyContext(biped, optimize_gait(biped)), "ctm", steps=1, high=60.0, tolerance=5.0)
        >>> bool(0.0 < t.walks_at - t.fails_at <= 5.0), t.controller  # N m: the smallest ankle limit, bracketed
        (True, 'ctm')
    """
    evaluations = 0

    def walks(limit: float) -> bool:
        nonlocal evaluations
        evaluations += 1
        limits = np.full(4, np.inf)
        limits[joint] = limit
        return run_scenario(context, controller, steps=steps, torque_limits=limits,
                            mass_scale=mass_scale).steps_completed >= steps

    if high is None:
        unlimited = run_scenario(context, controller, steps=steps, mass_scale=mass_scale)
        evaluations += 1
        if unlimited.steps_completed < steps:
            raise InvalidArgumentError(f"{controller} does not walk {steps} steps even without torque limits")
        high = 1.5 * float(np.abs(unlimited.T[:, joint]).max())
    if not walks(high):
        raise InvalidArgumentError(f"{controller} does not walk {steps} steps with a limit of {high:.3f} N m")
    lo = max(low, 1e-6)
    if walks(lo):
        return Threshold(controller, steps, lo, 0.0, tolerance, evaluations)
    lo, hi = bisect_walking(walks, lo, high, tolerance)
    return Threshold(controller, steps, hi, lo, tolerance, evaluations)


def bisect_walking(walks: Callable[[float], bool], fails: float, walking: float, tolerance: float
                   ) -> tuple[float, float]:
    """Bisection of a bracket (``fails``, ``walking``) of a parameter on ``walks`` until it is at most
    ``tolerance`` wide: the bracket (a value that fails, one that walks)."""
    lo, hi = fails, walking
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        if walks(mid):
            hi = mid
        else:
            lo = mid
    return lo, hi


@dataclass(frozen=True)
class Floquet:
    """Stability of a periodic walk: the step-to-step map's linearization at its fixed point.

    Attributes:
        multipliers: eigenvalues of the Jacobian (complex), largest modulus first.
        fixed_point: absolute post-impact state (q, v) of the periodic walk.
        fixed_point_residual: |P(x*) - x*|.
        epsilon: finite-difference step.
        jacobian: (8, 8).

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> from kneewalker.study import StudyContext, walker_floquet
        >>> f = walker_floquet(StudyContext(biped, optimize_gait(biped)), "smc", settle_steps=3)
        >>> isinstance(f, Floquet), f.jacobian.shape, bool(f.fixed_point_residual < 1e-3)
        (True, (8, 8), True)
    """

    multipliers: np.ndarray
    fixed_point: np.ndarray
    fixed_point_residual: float
    epsilon: float
    jacobian: np.ndarray

    @property
    def max_modulus(self) -> float:
        """Largest |multiplier|: < 1 means the walk is locally stable."""
        return float(np.abs(self.multipliers).max())


def floquet_multipliers(step_map: Callable[[np.ndarray], np.ndarray], x_star: np.ndarray,
                        epsilon: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (largest modulus first) and Jacobian of ``step_map`` at ``x_star`` by central differences.

    Example:
        A linear map's multipliers are its matrix's eigenvalues:

        >>> import numpy as np
        >>> A = np.array([[0.5, 0.2], [0.0, -0.3]])
        >>> multipliers, jacobian = floquet_multipliers(lambda x: A @ x, np.zeros(2))
        >>> np.abs(multipliers).round(6).tolist(), bool(np.allclose(jacobian, A))
        ([0.5, 0.3], True)
    """
    x_star = np.asarray(x_star, dtype=float)
    n = x_star.size
    J = np.zeros((n, n))
    for i in range(n):
        dx = np.zeros(n)
        dx[i] = epsilon
        J[:, i] = (step_map(x_star + dx) - step_map(x_star - dx)) / (2.0 * epsilon)
    eig = np.linalg.eigvals(J)
    return eig[np.argsort(-np.abs(eig))], J


def walker_step_map(context: StudyContext, controller: str, mass_scale: float = 1.0,
                    ankle_limit: float | None = None) -> Callable[[np.ndarray], np.ndarray]:
    """The closed-loop Poincare map: post-impact state (8,) -> next post-impact state (absolute).

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> from kneewalker.study import StudyContext
        >>> context = StudyContext(biped, optimize_gait(biped))
        >>> step_map = walker_step_map(context, "ctm")
        >>> x_star = walker_floquet(context, "ctm", settle_steps=3).fixed_point  # the periodic walk's state
        >>> bool(np.abs(step_map(x_star) - x_star).max() < 1e-3)  # maps to itself, one step later
        True
    """

    def step_map(x: np.ndarray) -> np.ndarray:
        r = run_scenario(context, controller, steps=1, mass_scale=mass_scale, ankle_limit=ankle_limit,
                         q0=x[:4], v0=x[4:])
        if r.steps_completed < 1:
            return np.full(8, np.nan)
        return np.concatenate([r.q[-1], r.v[-1]])

    return step_map


def walker_floquet(context: StudyContext, controller: str, *, settle_steps: int = 12, epsilon: float = 1e-6,
                   mass_scale: float = 1.0) -> Floquet:
    """Floquet multipliers of a controller's periodic walk.

    The fixed point is found by walking ``settle_steps`` steps from the gait's
    start (the closed loop converges to its own periodic orbit), then the
    Jacobian of the step-to-step map by central differences.

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> from kneewalker.study import StudyContext
        >>> f = walker_floquet(StudyContext(biped, optimize_gait(biped)), "ctm", settle_steps=3)
        >>> bool(np.abs(f.multipliers).max() < 1.0), f.fixed_point.shape  # a stable periodic walk; post-impact state
        (True, (8,))
    """
    settle = run_scenario(context, controller, steps=settle_steps, mass_scale=mass_scale)
    if settle.steps_completed < settle_steps:
        nan = np.full(8, np.nan)
        return Floquet(np.full(8, np.nan + 0j), nan, float("nan"), epsilon, np.full((8, 8), np.nan))
    x_star = np.concatenate([settle.q[-1], settle.v[-1]])
    step_map = walker_step_map(context, controller, mass_scale)
    residual = float(np.abs(step_map(x_star) - x_star).max())
    multipliers, J = floquet_multipliers(step_map, x_star, epsilon)
    return Floquet(multipliers, x_star, residual, epsilon, J)


#: A tracked peak torque this many times the plan's is reported (:func:`torque_warnings`).
TORQUE_OVER_PLAN = 2.0


def torque_warnings(result: SimResult, planned: np.ndarray, factor: float = TORQUE_OVER_PLAN) -> list[str]:
    """The joints whose tracked peak torque exceeds ``factor`` times the plan's (``planned``: (4,) N m, e.g. the
    gait grid's peak |T| per joint), each with where the peak occurs: in the 20 ms after an impact, or mid-step."""
    from kneewalker.walker.result import JOINTS

    peaks = result.peak_torques()
    out = []
    for j, name in enumerate(JOINTS):
        after, mid = peaks.after_impact[j], peaks.mid_step[j]
        tracked = max(after, mid)
        if tracked > factor * planned[j] and tracked > 1e-9:
            where = "just after an impact" if after >= mid else "mid-step"
            out.append(f"the {name} reaches {tracked:.1f} N m, {tracked / max(planned[j], 1e-12):.1f}x the plan's "
                       f"{planned[j]:.1f} N m, {where}")
    return out
