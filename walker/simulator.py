"""The hybrid walking simulator: rolling stance dynamics, located touchdowns, impacts, failures.

Between impacts the plant's rolling stance dynamics (Pinocchio's constrained
forward dynamics) are integrated with classical RK4, one step per control
period (or ``substeps``), the controller's torque held over the period (a
zero-order hold). When the swing foot crosses the ground ahead of the stance
foot, the crossing inside the period is located by root finding on the same
RK4 map (to ~1e-12 s), the impact map and relabeling are applied, the
controller is reset and the next step begins at the touchdown time.

A walk that falls is a result: the run stops with a :class:`Failure`
(reason, time, step), never an exception.

The controller is any :class:`StepController` (``reset(t, q, v)``,
``torque(t, q, v)`` and the ``reference`` it tracks, see
``kneewalker.control``); it is called with the time since the current step
began and the **absolute** state (the paper's link angles, rad and rad/s). It
sees only its own model; the ``plant`` is the walker that is really simulated.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from kneewalker.walker import coordinates, validate
from kneewalker.walker.audit import positive_work
from kneewalker.walker.biped import Biped, BipedDynamics, StepKinematics
from kneewalker.walker.defaults import DEFAULT_STEP_TIME
from kneewalker.walker.domains import DOUBLE_SUPPORT, LIFTOFF_MARGIN, SEPARATION_SPEED
from kneewalker.walker.errors import BodyMismatchError, InvalidArgumentError, NonFiniteError
from kneewalker.walker.failures import FALL, KNEE_HYPEREXTENSION, LIFTOFF, NO_TOUCHDOWN, NON_FINITE, SCUFF, SLIP
from kneewalker.walker.fingerprint import body_fingerprint
from kneewalker.walker.friction import SLIDE_PROBE, FrictionCone, slide_direction
from kneewalker.walker.impact import relabel_torques
from kneewalker.walker.integrator import PlantIntegrator
from kneewalker.walker.result import DoubleSupportEvent, Failure, ImpactEvent, SimResult, SlideEvent, WalkInfo
from kneewalker.walker.roots import EVENT_TOLERANCE, illinois
from kneewalker.walker.settings import WalkSettings


@runtime_checkable
class StepReference(Protocol):
    """What the simulator needs of the trajectory a controller tracks (absolute coordinates, SI units)."""

    def q(self, t: float) -> np.ndarray:
        """Desired link angles (4,) in rad at t s since the step began (recorded as ``q_desired``)."""

    def start_state(self) -> tuple[np.ndarray, np.ndarray]:
        """The state (q, v) a walk starts from when none is given (rad, rad/s)."""


@runtime_checkable
class StepController(Protocol):
    """What the simulator needs of a controller.

    Attributes:
        reference: the trajectory tracked, or None (then ``run`` needs q0 and v0,
            and ``q_desired`` records the state itself).
    """

    reference: StepReference | None

    def reset(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """Clear internal state at the start of a step (t = 0 s)."""

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Physical joint torques (4,) in N m at t s since the step began."""


@runtime_checkable
class PolynomialReference(Protocol):
    """A reference given by polynomials, which a compiled closed loop can evaluate itself.

    Attributes:
        power_coefficients: (12, 11) coefficients of q, v, a (rad, rad/s, rad/s^2) in powers 0..10 of
            ``s = 2 t / step_time - 1``, t clamped to [0, step_time].
        step_time: s.
    """

    power_coefficients: np.ndarray
    step_time: float


@runtime_checkable
class SymbolicController(Protocol):
    """A controller whose law a compiled closed loop can evaluate (see ``kneewalker.control.laws``)."""

    dynamics: Any

    def symbolic_law(self) -> Any:
        """The law in symbolic form, or None when this controller has none (then it runs in Python)."""


def compiled_path_refusal(controller: StepController) -> str | None:
    """Why ``controller`` cannot run on the compiled path (None if it can)."""
    if not isinstance(controller, SymbolicController) or controller.symbolic_law() is None:
        return f"{type(controller).__name__} offers no symbolic law"
    dynamics = controller.dynamics
    if not isinstance(dynamics, BipedDynamics) or dynamics.coords != "absolute":
        return "the controller's model is not a walker's dynamics in absolute coordinates"
    if not isinstance(controller.reference, PolynomialReference):
        return "the reference is not a polynomial gait"
    return None


def _require_walker_controller(controller: object, reference: object) -> None:
    """InvalidArgumentError unless ``controller`` drives the walker's 4 coordinates (its model's and reference's),
    and, for a two-domain gait, also its double support."""
    two_domain = getattr(reference, "liftoff_time", None) is not None
    if two_domain and not callable(getattr(controller, "double_support_torque", None)):
        raise InvalidArgumentError(f"{type(controller).__name__} is a single-support controller: a two-domain gait, "
                                   "with double support, is tracked by ComputedTorque, SlidingMode or TorqueQP "
                                   "(their double_support_torque)")
    nv = getattr(getattr(controller, "dynamics", None), "nv", 4)
    size = None
    if reference is not None and hasattr(reference, "q"):
        try:
            size = int(np.size(reference.q(0.0)))
        except Exception:  # a reference that cannot say at t = 0 is the controller's to refuse
            size = None
    if nv != 4 or size not in (None, 4):
        model = getattr(getattr(getattr(controller, "dynamics", None), "model", None), "name", "")
        raise InvalidArgumentError(
            f"{type(controller).__name__} drives {nv if nv != 4 else size} coordinates"
            + (f" (its model '{model}')" if model else "") + "; the walker has 4 (ankle, stance knee, hip, swing "
            "knee): build the controller on Biped.dynamics_model(); another robot runs in "
            "kneewalker.control.FixedBaseSimulator")


def require_same_body(fingerprint: str, biped: Biped, what: str) -> None:
    """Raise :class:`BodyMismatchError` if ``fingerprint`` (a file's body; "" = unknown, accepted) is not
    ``biped``'s, naming the file ``what`` and both bodies."""
    if fingerprint and fingerprint != body_fingerprint(biped):
        raise BodyMismatchError(f"{what} belongs to another body ({fingerprint[:12]}) than {biped.urdf_path.name} "
                                f"({body_fingerprint(biped)[:12]}): plan a gait for this walker (kneewalker gait "
                                f"--urdf {biped.urdf_path.name}), or, from Python, track it anyway with "
                                "Simulator(..., allow_other_body=True)")


class Simulator:
    """Walk a biped under a controller.

    Args:
        biped: the walker the controller was designed for (used for the plant if ``plant`` is None).
        controller: ``reset(t, q, v)`` + ``torque(t, q, v)`` -> physical torques (N m).
        plant: the walker that is simulated (e.g. from another URDF); default ``biped``.
        torque_limits: (4,) bounds on |T| (N m) applied to the commanded torques (inf: unlimited, 0: an
            unpowered joint); None = unlimited.
        step_time: s, nominal step time: no touchdown within ``2 * step_time`` is a failure (default: the
            reference's ``step_time`` if it has one, else the default gait's).
        min_step_length: m, the swing foot must land at least this far ahead of the
            stance foot, else the contact is a scuff (default: 25% of the leg length).
        allow_other_body: track a reference planned for another body than ``biped`` (one whose ``body``
            fingerprint differs); by default that is a :class:`BodyMismatchError`.

    The third argument, ``settings`` (:class:`~kneewalker.walker.settings.WalkSettings`; default: the paper's
    walk), says how the walk runs:

    - ``control_rate``: Hz, the controller's update rate (the torque held in between); ``substeps``: RK4 steps
      per control period.
    - ``clock``: "event" (the controller restarts at the located touchdown instant) or "fixed" (a digital
      controller on a fixed clock: the touchdown falls between ticks, the last torques are held, relabeled with
      the legs, until the next tick, where the controller restarts).
    - ``backend``: "auto" (compiled when the controller offers a symbolic law, else Python), "compiled" (an
      error if it cannot), "python" (Pinocchio in the loop, the reference path) or "virtual-machine" (the
      compiled path's functions in CasADi's virtual machine, no C compiler).
    - ``friction``: mu, the floor's static Coulomb coefficient: the stance foot rolls while the reaction it
      needs stays inside the cone ``|F_t| <= mu F_n`` and slides otherwise (see below); None (default): it
      always rolls, as the paper's model. ``kinetic_friction``: mu_k (<= mu, default mu), the coefficient a
      sliding foot feels.

    Example:
        >>> from kneewalker.control import ComputedTorque
        >>> from kneewalker.planning import optimize_gait
        >>> biped = Biped.default()
        >>> gait = optimize_gait(biped)  # the paper's step: 0.88 s, 0.55 m
        >>> result = Simulator(biped, ComputedTorque(biped.dynamics_model(), gait)).run(steps=4)
        >>> result.steps_completed, result.failure, result.info.backend
        (4, None, 'compiled')

    With ``friction``, the stance foot's horizontal slip s becomes a coordinate while it slides and only the
    contact height is held (:meth:`kneewalker.walker.Biped.sliding_dynamics`). A slide starts when the cone
    is left, at a control tick or located inside a period like a touchdown; it ends, located the same way,
    when the slip rate crosses zero, and the foot rolls again if the reaction is back inside the cone (else
    it slides the other way). The torque is held across either switch until the next tick. A heel strike
    sticks if its impulse fits the cone and slides through otherwise. A normal force that reaches 0 is a
    lift-off failure. The result's ``slides`` record each slide (distance, energy lost to friction), and
    its ``x_offset`` carries the slip, so that a replay shows the foot sliding.

    With a two-domain gait (a reference with a ``liftoff_time``, ``kneewalker.planning.TwoDomainGait``) each step
    begins in double support: the strike's KKT holds both feet (:meth:`kneewalker.walker.Biped.impact`,
    ``into="double"``; one that would lift the trailing foot faster than
    :data:`~kneewalker.walker.domains.double_support.SEPARATION_SPEED` is a single-support strike), both feet roll
    (:class:`~kneewalker.walker.domains.double_support.DoubleSupport`) under the controller's five torques
    (``double_support_torque(t, q, v)``, the trailing ankle's limit the ankle's) until the plan's lift-off time,
    then under its single-support law with the trailing ankle at 0; the trailing foot lifts off where its normal
    force reaches 0, located inside the period, and the swing begins, the controller's clock running on. Such a
    walk runs on the Python path, on the event clock and a floor without friction limits; ``push_off``,
    ``trailing_contact`` and ``double_supports`` record it.
    """

    def __init__(self, biped: Biped, controller: StepController, settings: WalkSettings | None = None, *,
                 plant: Biped | None = None, torque_limits: np.ndarray | tuple[float, ...] | None = None,
                 step_time: float | None = None, min_step_length: float | None = None,
                 allow_other_body: bool = False):
        settings = WalkSettings() if settings is None else settings
        if not isinstance(settings, WalkSettings):
            raise InvalidArgumentError(f"settings must be a WalkSettings, got {type(settings).__name__}")
        self.settings = settings
        self.biped = biped
        self.controller = controller
        reference = getattr(controller, "reference", None)
        _require_walker_controller(controller, reference)
        if not allow_other_body:
            urdf = getattr(reference, "urdf", "")
            require_same_body(getattr(reference, "body", ""), biped,
                              f"the gait planned for {Path(urdf).name}" if urdf else "the gait")
        if step_time is None:
            step_time = getattr(reference, "step_time", DEFAULT_STEP_TIME)
        self.plant = (plant or biped).copy()  # own workspaces: simulators never share Pinocchio data
        self._kinematics = functools.partial(self.plant.step_kinematics, self.plant.create_data())
        limits = np.full(4, np.inf) if torque_limits is None else np.asarray(torque_limits, float).reshape(-1)
        if limits.shape != (4,) or np.any(~(limits >= 0)):  # inf: unlimited, 0: unpowered; NaN refused
            raise InvalidArgumentError(f"torque_limits must be 4 numbers >= 0 (N m), got {torque_limits!r}")
        self.torque_limits = limits
        self.control_rate = settings.control_rate
        self.step_time = validate.positive("step_time", step_time)
        leg = self.plant.body.leg_length
        self.min_step_length = 0.25 * leg if min_step_length is None else \
            validate.non_negative("min_step_length", min_step_length)
        self.substeps = settings.substeps
        self._integrator = PlantIntegrator(self.plant, self.substeps)  # the hot path's Pinocchio workspace
        self.backend, self.clock = settings.backend, settings.clock
        self.friction: FrictionCone | None = settings.cone
        #: s from a step's start to the planned lift-off of a two-domain gait (None: single support only).
        self.liftoff_time: float | None = getattr(reference, "liftoff_time", None)
        if self.liftoff_time is not None:
            if self.friction is not None:
                raise InvalidArgumentError("a two-domain gait walks on a floor without friction limits: double support "
                                           "holds both feet rolling (leave friction=None)")
            if self.clock != "event":
                raise InvalidArgumentError("a two-domain gait walks on the event clock (clock='event'): its double "
                                           "support begins at the located strike")
            if self.backend == "compiled":
                raise InvalidArgumentError("backend 'compiled' is not available: a two-domain gait walks on the "
                                           "Python path (backend='auto' or 'python')")
        self.scuff_tolerance = 1e-4  # m of swing-foot penetration tolerated behind the stance foot
        self.fall_height = 0.6 * leg  # m: hip below 60% of its standing height is a fall

    # ------------------------------------------------------------------ run
    def run(self, steps: int = 4, q0: np.ndarray | None = None, v0: np.ndarray | None = None, *,
            slip_rate: float = 0.0) -> SimResult:
        """Simulate up to ``steps`` steps.

        Args:
            steps: number of steps to walk.
            q0, v0: initial absolute state (rad, rad/s); default: the controller
                reference's ``start_state()`` (a Gait's periodic state).
            slip_rate: m/s, the stance foot's initial slip rate (needs ``friction``; 0: it starts rolling).

        Returns:
            The :class:`SimResult` (check ``failure`` and ``steps_completed``); its ``info``
            (:class:`~kneewalker.walker.result.WalkInfo`): ``info.backend`` says which path ran ("compiled",
            "virtual machine" or "python"), and ``info.setup_seconds`` how long getting the closed loop took
            (s: generating and compiling it the first time for a walker, ~4 s; loading it after), which
            ``wall_time`` leaves out.
        """
        steps = validate.int_in("steps", steps, 1, validate.MAX_STEPS)
        controller = self.controller
        q0, v0 = validate.start_state(controller.reference, q0, v0)
        q, v = coordinates.to_relative(validate.vector("q0", q0, 4), validate.vector("v0", v0, 4))
        slip_rate = validate.finite("slip_rate", slip_rate)
        if slip_rate != 0.0 and self.friction is None:
            raise InvalidArgumentError("slip_rate needs a floor with friction (WalkSettings(friction=...))")
        run = _Run(self, steps)
        built = time.perf_counter()
        loop = self._closed_loop()  # generated and compiled on a walker's first compiled run (cached after)
        wall0 = time.perf_counter()
        self._walk(run, _PythonPeriods(self) if loop is None else _CompiledPeriods(self, loop), q, v, slip_rate)
        wall = time.perf_counter() - wall0
        arrays = run.trace.arrays()
        push_off, trailing = run.trace.double_support()
        work = positive_work(arrays[0], arrays[2], arrays[3], arrays[4], push_off)
        backend = "python" if loop is None else ("compiled" if loop.compiled else "virtual machine")
        info = WalkInfo(self.control_rate, tuple(float(x) if np.isfinite(x) else None for x in self.torque_limits),
                        str(self.plant.urdf_path), str(self.biped.urdf_path), body_fingerprint(self.plant),
                        body_fingerprint(self.biped), type(controller).__name__, work, run.saturated, self.step_time,
                        backend, wall0 - built, self.clock, self.substeps,
                        None if self.friction is None else {"static": self.friction.static,
                                                            "kinetic": self.friction.kinetic})
        return SimResult(*arrays, run.impacts, steps, min(run.step, steps), run.failure, wall, info, run.slides,
                         *run.trace.stance(), None, run.double_supports, push_off, trailing)

    # ------------------------------------------------------------------ backends
    def _closed_loop(self):
        """The compiled closed loop for this controller and plant, or None for the Python path."""
        if self.backend == "python" or self.liftoff_time is not None:
            return None
        controller = self.controller
        why = compiled_path_refusal(controller)
        if why is not None:
            if self.backend == "compiled":
                raise InvalidArgumentError(f"backend 'compiled' is not available: {why}")
            return None
        from kneewalker.walker.compiled import closed_loop  # CasADi only when it is used

        return closed_loop(self.plant, controller.dynamics.biped, controller.symbolic_law(), self.substeps,
                           compile=self.backend != "virtual-machine", friction=self.friction is not None)

    def _walk(self, run: _Run, stepper: _PythonPeriods | _CompiledPeriods, q: np.ndarray, v: np.ndarray,
              slip_rate: float = 0.0) -> None:
        """The one event loop of both paths (relative state ``q``, ``v``; the stance foot's ``slip_rate``, m/s).

        ``stepper`` computes control periods from a state (one at a time in Python, chunks of them compiled); the
        events are found here, in one order: the periods are scanned for a non-finite torque or state, a
        lift-off or a slide at a tick, a touchdown or a stick-slip switch inside a period, and a failure; the
        periods before the first event are recorded and accepted; at a touchdown its instant is located inside
        the period, the impact map and relabeling applied and the controller reset; at a switch its instant is
        located the same way and the rest of the period, the torque held, is scanned as a period of its own (on
        the compiled path with the chunk from the tick after it, one scan for both); a failure is recorded with the
        state that shows it. The periods after an event are discarded.

        On a floor with friction the compiled path also has a chunk that settles the stick-slip switches itself
        (:func:`kneewalker.walker.compiled.switching_period`, the same rules in the same order): it runs the periods
        while the foot slides or soon after a switch, and from a tick at which the loop meets one; the loop records
        and accepts what it settled (:meth:`_switching_periods`) and takes the period it left, from its tick.
        """
        trace = run.trace
        reference = self.controller.reference
        ref_q = reference.q if reference is not None else None
        kinematics = stepper.kinematics
        x = np.concatenate((q, v))
        stepper.reset(x)
        if slip_rate != 0.0:
            x = self._begin_slide(run, stepper, x, math.copysign(1.0, slip_rate), slip_rate)
        if self.liftoff_time is not None:
            x = self._double_support(run, x)
        height = kinematics(x[:4]).swing_height
        while run.failure is None and not trace.full:
            held = run.hold is not None
            if not held and stepper.switches(run, run.t):
                switched = self._switching_periods(run, stepper, x, height)
                if switched is not None:
                    x, height = switched
                    continue
            if held:
                p = self._held_period(run, stepper, x, ref_q)
                if stepper.speculative and p.finite[0]:
                    p = p.followed_by(stepper.periods(run, p.X[:, 0], float(p.times[1])))
            else:
                p = stepper.periods(run, x, run.t)
            run.hold = None
            sigma = stepper.mode
            scan = self._scan(run, p, x, height, held, sigma)
            first = int(scan.event.argmax())
            hit = bool(scan.event[first])
            last = first if hit else p.T.shape[1] - 1
            last = min(last, trace.capacity - trace.n - 1)
            if hit and last == first >= held and scan.slip_only is not None and scan.slip_only[first] and \
                    stepper.takes_switches and float(p.times[first]) != run.handed_back:
                # A stick-slip switch met at a tick of the stepper's: the compiled chunk that handles them takes
                # over from that tick (the periods before it recorded and accepted).
                self._record_periods(run, p, scan.before, first, sigma)
                if first - 1 >= held:
                    stepper.accept(first - 1 - held)
                x, run.t, height = scan.before[:, first].copy(), float(p.times[first]), float(scan.h_before[first])
                run.switch_from = run.t
                continue
            # A non-finite torque is not applied, nor recorded; a slide that starts at a tick is recorded by the
            # held period that follows, from the same instant.
            tick_slide = hit and last == first and scan.leaves is not None and bool(
                scan.leaves[first] and not scan.liftoff[first])
            self._record_periods(run, p, scan.before, last + (1 if p.torque_ok[last] and not tick_slide else 0),
                                 sigma)
            k = last
            if not hit or k != first:
                x, run.t, height = p.X[:, k].copy(), float(p.times[k + 1]), float(p.kin[0, k])
                if k >= held:  # the held rest of a period is no period of the stepper's
                    stepper.accept(k - held)
                continue
            x, height, stop = self._at_event(run, stepper, p, scan, k, held, sigma, ref_q, height)
            if stop:
                break
        if stepper.mode is not None and x.size > 8:  # a slide still going on when the walk ended
            self._end_slide(run, stepper, x, run.t)

    def _scan(self, run: _Run, p, x: np.ndarray, height: float, held: bool, sigma) -> _Scan:
        """The events of a chunk of periods ``p`` started from ``x`` (swing height ``height``, m), period by
        period: touchdown, the failures, and on a floor with friction the lift-off, a slide starting at a tick
        and a stick-slip switch inside a period. ``held``: the first period is the held rest of one."""
        n = p.T.shape[1]
        before = np.concatenate((x[:, None], p.X[:, :-1]), axis=1)
        h_before = np.concatenate(((height,), p.kin[0, :-1]))
        touchdown = (p.kin[0] <= 0.0) & (h_before > 0.0) & (p.kin[1] >= self.min_step_length)
        knee, scuff, fall, late = self._failure_flags(p.X[:4], p.times[1:] - run.t_step, p.kin[0], p.kin[1],
                                                      p.kin[2])
        event = ~p.torque_ok | ~p.finite | touchdown | knee | scuff | fall | late
        cone = self.friction
        if cone is None:
            return _Scan(before, h_before, touchdown, event, None, None, None, None)
        jammed = held and run.jammed  # no switch before the tick: neither slide was consistent
        run.jammed = False
        liftoff = ~(p.contact[1] > 0.0)
        if sigma is None:  # rolling: the cone left at a tick, or inside the period
            leaves = ~(np.abs(p.contact[0]) <= cone.static * p.contact[1])
            switch = ~(np.abs(p.end_contact[0]) <= cone.static * p.end_contact[1])
        else:  # sliding: the slip rate crosses zero
            leaves = np.zeros(n, bool)
            switch = run.direction * p.X[9] <= 0.0
        if jammed:
            leaves[0] = switch[0] = False
        return _Scan(before, h_before, touchdown, event | liftoff | leaves | switch, liftoff, leaves, switch,
                     (leaves | switch) & ~(event | liftoff))

    def _record_periods(self, run: _Run, p, before: np.ndarray, m: int, sigma) -> None:
        """Record the first ``m`` periods of ``p`` (their start states ``before``) and count their clipped
        torques."""
        q_abs, v_abs = coordinates.to_absolute(before[:4, :m].T, before[4:8, :m].T)
        if sigma is None:
            run.trace.add_many(p.times[:m], run.step, run.x_offset, q_abs, v_abs, p.T[:, :m].T, p.qd[:, :m].T,
                               p.contact[:, :m].T)
        else:
            run.trace.add_many(p.times[:m], run.step, run.x_offset + before[8, :m], q_abs, v_abs, p.T[:, :m].T,
                               p.qd[:, :m].T, p.contact[:, :m].T, run.direction, before[9, :m])
        run.saturated += int(p.clipped[:m].sum())

    def _at_event(self, run: _Run, stepper: _PythonPeriods | _CompiledPeriods, p, scan: _Scan, k: int, held: bool,
                  sigma, ref_q, height: float) -> tuple[np.ndarray, float, bool]:
        """Handle the event met in period ``k``: a failure, a slide starting at the tick, a touchdown or a
        stick-slip switch located inside the period, or a failure shown after it; returns the state to go on
        from, the swing height (m) and whether the walk stops."""
        run.t = float(p.times[k])
        T_k = p.T[:, k]
        x = scan.before[:, k].copy()  # the state the event is met in
        if not p.torque_ok[k]:
            run.failure = Failure(NON_FINITE, run.t, run.step,
                                  p.torque_failure or f"controller returned torques {p.T[:, k].tolist()}")
            return x, height, True
        if scan.liftoff is not None and scan.liftoff[k]:
            run.failure = Failure(LIFTOFF, run.t, run.step, f"the stance foot's normal force fell to "
                                                            f"{p.contact[1, k]:.1f} N")
            return x, height, True
        if scan.leaves is not None and scan.leaves[k]:
            if k >= held:
                stepper.accept(k - held)
            x = self._settle(run, stepper, scan.before[:, k], T_k)
            run.hold = (T_k.copy(), float(p.times[k + 1]))
            return x, float(scan.h_before[k]), False  # the swing height at this tick, not at the chunk's start
        if not p.finite[k]:
            run.failure = Failure(NON_FINITE, run.t + 1.0 / self.control_rate, run.step,
                                  "the state became non-finite")
            return x, height, True
        x_k = scan.before[:, k]
        # the event's period, s
        length = float(p.times[1] - p.times[0]) if held and k == 0 else 1.0 / self.control_rate
        touchdown = bool(scan.touchdown[k])
        s_touch = self._locate_touchdown(stepper, x_k, T_k, length, float(scan.h_before[k]),
                                         float(p.kin[0, k])) if touchdown else math.inf
        s_switch = self._locate_switch(run, stepper, x_k, T_k, length, p, k) \
            if scan.switch is not None and scan.switch[k] else math.inf
        if touchdown and s_touch <= s_switch:
            return self._after_touchdown(run, stepper, x_k, T_k, s_touch, float(p.times[k + 1]), ref_q)
        if s_switch < math.inf:
            if k >= held:
                stepper.accept(k - held)
            x_at = stepper.advance(x_k, T_k, s_switch)
            run.t = float(p.times[k]) + s_switch
            run.instant_switches = run.instant_switches + 1 if run.t == run.last_switch else 0
            if run.instant_switches > 4:  # switching without time passing: neither rolling nor sliding holds
                run.failure = Failure(SLIP, run.t, run.step, "the stance foot can neither roll nor slide "
                                                             "consistently here (a friction paradox)")
                return x, height, True
            run.last_switch = run.t
            x = self._switch(run, stepper, x_at, T_k)
            run.hold = (T_k.copy(), float(p.times[k + 1]))
            return x, stepper.kinematics(x[:4]).swing_height, False
        run.t = float(p.times[k + 1])
        x = p.X[:, k].copy()
        q_after = p.X[:4, k]
        run.failure = self._check(q_after, run.t, run.t_step, run.step, *p.kin[:, k].tolist())
        qa, va = coordinates.to_absolute(q_after, p.X[4:8, k])
        offset, slide, slip = (run.x_offset, 0.0, 0.0) if sigma is None else \
            (run.x_offset + float(p.X[8, k]), run.direction, float(p.X[9, k]))
        # The state that shows the failure, with the torque held into it and the contact force there.
        run.trace.add(run.t, run.step, offset, qa, va, p.T[:, k], qa if ref_q is None else ref_q(run.t - run.t_step),
                      self._integrator.contact(x, p.T[:, k], sigma), slide, slip)
        return x, height, False

    def _after_touchdown(self, run: _Run, stepper: _PythonPeriods | _CompiledPeriods, x_k: np.ndarray,
                         T_k: np.ndarray, s_touch: float, tick: float, ref_q) -> tuple[np.ndarray, float, bool]:
        """The touchdown located ``s_touch`` s into the period from ``x_k``: the impact, then the last sample or
        the next step (held to the ``tick`` on the fixed clock, through double support when planned)."""
        x_new = self._touchdown(run, stepper, x_k, T_k, s_touch)
        if run.step >= run.steps:
            self._record_last(run, stepper, x_new, T_k, ref_q)
            return x_new, math.nan, True
        if self.clock == "fixed":
            x_new = self._hold_to_tick(run, stepper, x_new, T_k, tick)
        stepper.reset(x_new)
        if self.liftoff_time is not None and run.double_support_next:
            x_new = self._double_support(run, x_new)
        return x_new, stepper.kinematics(x_new[:4]).swing_height, False

    # ------------------------------------------------------------------ double support
    def _double_support(self, run: _Run, x: np.ndarray) -> np.ndarray:
        """Both feet rolling from the strike (``run.t``, the step's start) to the trailing foot's lift-off.

        Each control period, the torques (limits applied, the trailing ankle's the ankle's) are held over RK4 on
        the double-support dynamics (Pinocchio, the Python path): the controller's five
        (``double_support_torque``) until the plan's lift-off time, then its single-support law's four with the
        trailing ankle at 0 (a foot about to leave pushes no more), the last period before that time cut short to
        it. The trailing foot lifts off where its normal force reaches 0: at a tick, under the new torques, or
        inside a period, located on the same RK4 map; a foot the controller keeps loaded stays on the ground. A
        stance normal force that is not positive, a non-finite torque or state, a fall, a knee bent backwards or
        no lift-off within twice the step time end the walk. Returns the relative state at lift-off, where single
        support begins.
        """
        integrator, trace, controller = self._integrator, run.trace, self.controller
        ref_q = controller.reference.q
        dt = 1.0 / self.control_rate
        switch = run.t_step + self.liftoff_time
        limits = np.append(self.torque_limits, self.torque_limits[0])
        start = run.t

        def trailing_force(y: np.ndarray, T: np.ndarray) -> float:
            return float(integrator.forces(DOUBLE_SUPPORT, y, T)[3])

        while run.failure is None and not trace.full:
            since = run.t - run.t_step
            planned = switch - run.t > LIFTOFF_MARGIN  # before the plan's lift-off: the controller's five torques
            h = min(dt, switch - run.t) if planned else dt
            qa, va = coordinates.to_absolute(x[:4], x[4:8])
            try:
                T_cmd = np.asarray(controller.double_support_torque(since, qa, va) if planned else
                                   np.append(controller.torque(since, qa, va), 0.0), dtype=float)
            except NonFiniteError as exc:
                run.failure = Failure(NON_FINITE, run.t, run.step, str(exc))
                break
            if T_cmd.shape != (5,):
                raise InvalidArgumentError(f"{type(controller).__name__}.double_support_torque must return 5 torques "
                                           f"(N m), got shape {T_cmd.shape}")
            T = np.minimum(np.maximum(T_cmd, -limits), limits)
            run.saturated += int(not np.array_equal(T, T_cmd))
            if not np.isfinite(T).all():
                run.failure = Failure(NON_FINITE, run.t, run.step, f"controller returned torques {T_cmd.tolist()}")
                break
            x_next, forces = integrator.run_with_forces(DOUBLE_SUPPORT, x, T, h)
            if not forces[1] > 0.0:
                run.failure = Failure(LIFTOFF, run.t, run.step, f"the stance foot's normal force fell to "
                                                                f"{forces[1]:.1f} N in double support")
                break
            if not forces[3] > 0.0:  # the new torques unload the trailing foot: it lifts off at this tick
                break
            trace.add(run.t, run.step, run.x_offset, qa, va, T[:4], ref_q(since), forces[:2], push_off=T[4],
                      trailing=forces[2:])
            if not math.isfinite(float(x_next @ x_next)):
                run.failure = Failure(NON_FINITE, run.t + h, run.step, "the state became non-finite")
                break
            if not trailing_force(x_next, T) > 0.0:  # its normal force crosses 0 inside the period
                s_off, x = integrator.locate(DOUBLE_SUPPORT, x, T, h, lambda y, T=T: trailing_force(y, T))
                run.t += s_off
                break
            run.t += h
            run.failure = self._check(x_next[:4], run.t, run.t_step, run.step, *self._kinematics(x_next[:4]))
            x = x_next
        if run.failure is None:
            (tangential, normal), separation = run.strike
            run.double_supports.append(DoubleSupportEvent(start, run.t, run.step, (float(tangential), float(normal)),
                                                          separation, run.t - switch))
        return x

    def _record_double_support_start(self, run: _Run, x: np.ndarray, qc: np.ndarray, vc: np.ndarray) -> None:
        """The sample at a last strike into double support: the controller's first five torques and both forces."""
        limits = np.append(self.torque_limits, self.torque_limits[0])
        self.controller.reset(0.0, qc, vc)
        try:
            T = np.minimum(np.maximum(np.asarray(self.controller.double_support_torque(0.0, qc, vc), dtype=float),
                                      -limits), limits)
        except NonFiniteError:
            T = np.zeros(5)
        forces = self._integrator.forces(DOUBLE_SUPPORT, x, T)
        run.trace.add(run.t, run.step, run.x_offset, qc, vc, T[:4], self.controller.reference.q(0.0), forces[:2],
                      push_off=T[4], trailing=forces[2:])

    # ------------------------------------------------------------------ friction events
    def _begin_slide(self, run: _Run, stepper, x: np.ndarray, direction: float, slip_rate: float = 0.0
                     ) -> np.ndarray:
        """The stance foot starts sliding now, along ``direction`` (+1 forward, -1 back), kinetic friction against
        it: the sliding state (q, v, s, s', w)."""
        stepper.mode = -self.friction.kinetic * direction  # sigma: F_t = sigma F_n
        run.direction = direction
        run.slide_start = run.t
        return np.concatenate((x[:8], (0.0, slip_rate, 0.0)))

    def _end_slide(self, run: _Run, stepper, x: np.ndarray, t: float) -> np.ndarray:
        """The slide ends at ``t``: record it, carry its slip into the step frame's offset; the rolling state.

        A slide that took no time (one a walk's last strike began) is not recorded: it moved nothing.
        """
        if t > run.slide_start:
            run.slides.append(SlideEvent(run.slide_start, t, run.step, float(x[8]), float(x[10])))
        run.x_offset += float(x[8])
        stepper.mode = None
        return x[:8].copy()

    def _switch(self, run: _Run, stepper, x: np.ndarray, T: np.ndarray) -> np.ndarray:
        """At a located stick-slip switch: the state in the new stance mode."""
        if stepper.mode is not None:  # the slip rate is back to zero (located to ~1e-13 m/s)
            x = x.copy()
            x[9] = 0.0
            x = self._end_slide(run, stepper, x, run.t)
            return self._settle(run, stepper, x, T)
        return self._settle(run, stepper, x, T, leaving=True)

    def _settle(self, run: _Run, stepper, x: np.ndarray, T: np.ndarray, leaving: bool = False) -> np.ndarray:
        """The stance mode of a foot at rest on the ground (rolling state x, torque T held).

        It rolls if the reaction it needs fits the cone; else it slides the way it needed the force against,
        if that slide is consistent (else the other way, if that one is). When neither slide is consistent
        (Painleve's case), it rolls, jammed, until the next tick. ``leaving``: the reaction was located on the
        cone's edge as the foot rolled out of it, so it slides (to rounding, the edge is inside).
        """
        contact = stepper.contact(x, T, None)
        cone = self.friction
        if not leaving and cone.holds(float(contact[0]), float(contact[1])):
            return x
        first = slide_direction(float(contact[0]))
        sliding = np.concatenate((x[:8], (0.0, 0.0, 0.0)))
        for direction in (first, -first):
            if direction * stepper.slip_after(sliding, T, -cone.kinetic * direction, SLIDE_PROBE) > 0.0:
                return self._begin_slide(run, stepper, x, direction)
        run.jammed = True
        return x

    def _locate_switch(self, run: _Run, stepper, x: np.ndarray, T: np.ndarray, dt: float, p: _Periods, k: int) -> float:
        """s into the period at which the stance mode switches (the torque T held from state x)."""
        sigma, cone = stepper.mode, self.friction
        if sigma is None:
            def inside(s: float) -> float:
                contact = stepper.contact_after(x, T, s) if s > 0.0 else p.contact[:, k]
                return cone.static * float(contact[1]) - abs(float(contact[0]))

            end = p.end_contact[:, k]
            return illinois(inside, 0.0, dt, inside(0.0), cone.static * float(end[1]) - abs(float(end[0])),
                            EVENT_TOLERANCE)

        direction = run.direction
        if x[9] != 0.0:
            def slipping(s: float) -> float:
                return direction * float(stepper.advance(x, T, s)[9])

            return illinois(slipping, 0.0, dt, direction * float(x[9]), direction * float(p.X[9, k]), EVENT_TOLERANCE)

        # A slide that starts here, from rest: its slip rate's root at 0 is not the stick. The mean slip
        # acceleration since the start, s'(s) / s, is positive until the foot stops. Its limit at 0, s'', is 0 to
        # rounding for a slide that began on the cone's edge, so the bracket opens where the slide was judged
        # consistent (Simulator._settle), SLIDE_PROBE into it.
        def mean_acceleration(s: float) -> float:
            return direction * float(stepper.advance(x, T, s)[9]) / s

        opening = min(SLIDE_PROBE, 0.5 * dt)
        start = mean_acceleration(opening)
        if not start > 0.0:
            return opening
        return illinois(mean_acceleration, opening, dt, start, direction * float(p.X[9, k]) / dt, EVENT_TOLERANCE)

    def _switching_periods(self, run: _Run, stepper: _CompiledPeriods, x: np.ndarray, height: float
                           ) -> tuple[np.ndarray, float] | None:
        """The periods from ``run.t`` that the compiled chunk took through their stick-slip switches
        (:meth:`_CompiledPeriods.switching_periods`), recorded and accepted as the loop would have: up to the first
        one it left to the loop, or that meets another event (a failure, the swing foot coming down to the ground
        from ``height``, m). Returns the state and the swing height (m) after them, or None when it took none (the
        loop goes on from that tick)."""
        times, since, Y, Z, T, clipped, R = stepper.switching_periods(run, x, run.t, height)
        rows, sample = stepper.record, stepper.sample
        # The period's end without its switch, then with it: (q, v) and the swing kinematics, (11, 2, n).
        end = R[rows.ends].reshape(2, 11, -1).transpose(1, 0, 2)
        knee, scuff, fall, late = self._failure_flags(end[:4], times[1:] - run.t_step, end[8], end[9], end[10])
        down = ~(end[8] > 0.0) & (np.concatenate(((height,), R[rows.end_height, :-1])) > 0.0)  # a touchdown
        ok = (R[rows.ok] != 0.0) & ~(knee | scuff | fall | late | down).any(axis=0)
        m = int(ok.argmin()) if not ok.all() else ok.size
        if m < ok.size:  # the loop takes that period from its tick (not this chunk again)
            run.handed_back = float(times[m])
        m = min(m, (run.trace.capacity - run.trace.n - 1) // 2)
        if m <= 0:
            return None
        # The samples in time order: each period's at its tick (a), then the one at its switch (b) if it has one;
        # b's rows as a's with its time in place of the recorded flag.
        R = R[:, :m]
        has_b = R[rows.b.start] != 0.0
        count = 1 + has_b
        at_a = np.cumsum(count) - count
        at_b = (at_a + 1)[has_b]
        samples = np.empty((sample.desired.stop, int(count.sum())))
        samples[:, at_a] = R[rows.a]
        samples[:, at_b] = R[rows.b.start + 1:rows.b.stop][:, has_b]
        t_samples = samples[sample.first].copy()
        t_samples[at_a] = times[:m]
        # The slides begun and ended, in order: the slip of each one ended carried into the offset from then on
        # (added one after another, as the loop adds them).
        ended = R[rows.ended] != 0.0
        offsets = np.cumsum(np.concatenate(((run.x_offset,), np.where(ended, R[rows.slip], 0.0))))
        offset = np.empty(samples.shape[1])
        offset[at_a] = offsets[:-1]
        offset[at_b] = offsets[1:][has_b]
        began = R[rows.began] != 0.0
        events = np.flatnonzero(ended | began)
        start, slide = run.slide_start, run.direction
        for b, t_b, e, t_e, slip, energy, direction in zip(
                began[events].tolist(), R[rows.began_time, events].tolist(), ended[events].tolist(),
                R[rows.ended_time, events].tolist(), R[rows.slip, events].tolist(), R[rows.energy, events].tolist(),
                Y[11, events].tolist(), strict=True):
            if e and t_e > start:
                run.slides.append(SlideEvent(start, t_e, run.step, slip, energy))
            if b:
                start, slide = t_b, direction
        run.slide_start, run.direction = start, slide
        run.x_offset = float(offsets[-1])
        directions, states = samples[sample.direction], samples[sample.state]
        sliding = directions != 0.0
        q_abs, v_abs = coordinates.to_absolute(states[:4].T, states[4:8].T)
        run.trace.add_many(t_samples, run.step, np.where(sliding, offset + states[8], offset), q_abs, v_abs,
                           np.repeat(T[:, :m], count, axis=1).T, samples[sample.desired].T, samples[sample.reaction].T,
                           directions, np.where(sliding, states[9], 0.0))
        run.saturated += int(clipped[0, :m].sum())
        y_end = Y[:, m - 1]
        direction = float(y_end[11])
        if float(y_end[12]) != run.last_switch:
            run.last_switch, run.instant_switches = float(y_end[12]), 0
        stepper.mode = None if direction == 0.0 else -self.friction.kinetic * direction
        stepper.z, stepper.previous = Z[:, m - 1].copy(), float(since[m - 1])
        run.t = float(times[m])
        return (y_end[:8].copy() if direction == 0.0 else y_end[:11].copy()), float(R[rows.end_height, m - 1])

    def _held_period(self, run: _Run, stepper, x: np.ndarray, ref_q) -> _Periods:
        """The rest of a control period after a switch: the torque held to the tick, scanned as a period."""
        T, until = run.hold
        x_next, kin, contact, end = stepper.held(x, T, until - run.t)
        finite = math.isfinite(float(x_next @ x_next))
        qd = ref_q(run.t - run.t_step) if ref_q is not None else coordinates.to_absolute(x[:4], x[4:8])[0]
        return _Periods(np.array([run.t, until]), x_next[:, None], T[:, None], contact[:, None],
                        np.asarray(qd)[:, None], kin[:, None], _NO, _YES, _YES if finite else _NO,
                        end_contact=end[:, None])

    def _record_last(self, run: _Run, stepper, x: np.ndarray, T: np.ndarray, ref_q) -> None:
        """The sample at the last touchdown: the post-impact state, the torque applied from that instant and the
        contact force under it.

        That torque is the one the step that would follow starts with, as every step's first sample records it: on
        the event clock, the controller's first command of that step (limits applied); on the fixed clock, the
        motors' held torques in the legs' new labels (:func:`~kneewalker.walker.impact.relabel_torques`).
        """
        qc, vc = coordinates.to_absolute(x[:4], x[4:8])
        if self.liftoff_time is not None and run.double_support_next:
            self._record_double_support_start(run, x, qc, vc)
            return
        applied = relabel_torques(T)
        if self.clock == "event":
            try:
                self.controller.reset(0.0, qc, vc)
                command = np.asarray(self.controller.torque(0.0, qc, vc), dtype=float)
                applied = np.minimum(np.maximum(command, -self.torque_limits), self.torque_limits)
            except NonFiniteError:
                pass
            if not np.isfinite(applied).all():
                applied = relabel_torques(T)
        contact = self._integrator.contact(x, applied, stepper.mode)
        slide, slip = (0.0, 0.0) if stepper.mode is None else (run.direction, float(x[9]))
        run.trace.add(run.t, run.step, run.x_offset, qc, vc, applied, ref_q(0.0) if ref_q is not None else qc, contact,
                      slide, slip)

    def _hold_to_tick(self, run: _Run, stepper, x: np.ndarray, T: np.ndarray, tick: float) -> np.ndarray:
        """Fixed clock: the motors hold their last command from the impact to the next tick (relative state).

        The legs have swapped roles, so the held torques are relabeled with them: the old stance knee's
        motor drives the new swing knee, the hip motor's torque changes sign, and the new stance ankle,
        the old swing foot's, had no command. (A stick-slip switch in this part of a period is not looked for.)
        """
        x = stepper.advance(x, relabel_torques(T), tick - run.t)
        run.t = tick
        return x

    def _locate_touchdown(self, stepper, x: np.ndarray, T: np.ndarray, dt: float, height: float, h_next: float
                          ) -> float:
        """s into the period at which the swing foot reaches the ground, on the same RK4 map."""
        def height_at(s: float) -> float:
            return stepper.kinematics(stepper.advance(x, T, s)[:4]).swing_height

        return illinois(height_at, 0.0, dt, height, h_next, EVENT_TOLERANCE)

    def _touchdown(self, run: _Run, stepper, x: np.ndarray, T: np.ndarray, s_hit: float) -> np.ndarray:
        """Apply the impact map at the located touchdown ``s_hit`` into the period and start the next step.

        Returns the post-impact relative state (sliding, with the slip coordinates, if the strike slides);
        ``run`` gains the impact event, the step, the x offset and the new step's start time.
        """
        x_pre = stepper.advance(x, T, s_hit)
        q_pre, v_pre = x_pre[:4], x_pre[4:8]
        slip_rate = 0.0
        if stepper.mode is not None:  # the stance foot slides into the strike
            slip_rate = float(x_pre[9])
            self._end_slide(run, stepper, x_pre, run.t + s_hit)
        plant = self.plant
        descent = float(plant.swing_foot_velocity(q_pre, v_pre, "relative")[1])
        after = plant.impact(q_pre, v_pre, "relative", friction=self.friction, slip_rate=slip_rate)
        run.double_support_next = False
        if self.liftoff_time is not None:  # into double support, unless the trailing foot would leave the ground
            both = plant.impact(q_pre, v_pre, "relative", into="double")
            pushed = both.trailing_impulse[1] >= 0.0
            separation = 0.0 if pushed else float(np.hypot(*after.liftoff_velocity))
            if separation <= SEPARATION_SPEED:
                after, run.double_support_next = both, True
                run.strike = (both.trailing_impulse, separation)
        q_abs, v_abs = coordinates.to_absolute(q_pre, v_pre)
        event = ImpactEvent(
            run.t + s_hit, run.step, (float(after.impulse[0]), float(after.impulse[1])), float(after.energy_lost),
            (float(after.liftoff_velocity[0]), float(after.liftoff_velocity[1])),
            stepper.kinematics(q_pre).swing_height, -descent, tuple(float(x) for x in q_abs),
            tuple(float(x) for x in v_abs), after.sliding, slip_rate)
        run.impacts.append(event)
        run.step += 1
        run.x_offset += after.x_shift
        run.t = run.t_step = event.time
        x_new = np.concatenate((after.q, after.v))
        if after.sliding and after.slip_rate != 0.0:
            return self._begin_slide(run, stepper, x_new, math.copysign(1.0, after.slip_rate), after.slip_rate)
        return x_new

    def _failure_flags(self, q, elapsed, height, ahead, hip_z):
        """(knee hyperextension, scuff, fall, no touchdown) of relative q (4,) or (4, n) states.

        One set of rules for both paths: scalars give booleans, the compiled path's chunk arrays give masks.
        """
        return ((-q[1] < 0.0) | (q[3] < 0.0),
                (height < -self.scuff_tolerance) & (ahead < self.min_step_length),
                hip_z < self.fall_height,
                elapsed > 2.0 * self.step_time)

    def _check(self, q: np.ndarray, t: float, t_step: float, step: int, height: float, ahead: float,
               hip_z: float) -> Failure | None:
        """The failure, if the state (relative q) at time t ends the walk."""
        knee, scuff, fall, late = self._failure_flags(q, t - t_step, height, ahead, hip_z)
        if knee:
            stance_flex, swing_flex = -q[1], q[3]
            which = "stance" if stance_flex < 0.0 else "swing"
            value = math.degrees(min(stance_flex, swing_flex))
            return Failure(KNEE_HYPEREXTENSION, t, step, f"{which} knee bent backwards to {value:.2f} deg")
        if scuff:
            return Failure(SCUFF, t, step, f"swing foot struck the ground {ahead:.3f} m from the stance foot "
                                           f"(needs >= {self.min_step_length:.3f} m)")
        if fall:
            return Failure(FALL, t, step, f"hip height {hip_z:.3f} m below {self.fall_height:.3f} m")
        if late:
            return Failure(NO_TOUCHDOWN, t, step, f"no touchdown within {2.0 * self.step_time:.2f} s")
        return None


class _Scan(NamedTuple):
    """The events a chunk of control periods meets, one flag per period (:meth:`Simulator._scan`).

    ``before``: the states the periods start from; ``h_before``: m, the swing foot's height there; ``event``:
    any event in the period. ``liftoff``, ``leaves`` and ``switch`` (the stance foot's normal force gone, the
    cone left at a tick, a stick-slip switch inside the period) and ``slip_only`` (one of the last two and no other
    event) are None on a floor without friction.
    """

    before: np.ndarray
    h_before: np.ndarray
    touchdown: np.ndarray
    event: np.ndarray
    liftoff: np.ndarray | None
    leaves: np.ndarray | None
    switch: np.ndarray | None
    slip_only: np.ndarray | None


@dataclass
class _Periods:
    """Control periods computed from one state, as the event loop scans them (relative coordinates).

    Attributes:
        times: (n + 1,) s, each period's start time and the last one's end.
        X: (8, n) state (q, v) after each period.
        T: (4, n) N m, the torques applied (after the limits).
        contact: (2, n) N, the stance contact force (tangential, normal) at each period's start.
        qd: (4, n) rad, the reference's absolute angles at each period's start (the state's own without a reference).
        kin: (3, n) swing-foot height (m), its lead over the stance foot (m) and the hip height (m) after each.
        clipped: (n,) whether the limits clipped the commanded torques.
        torque_ok, finite: (n,) whether each period's torques, and the state after it, are finite.
        torque_failure: why a torque is not finite, when the controller said so.
        end_contact: (2, n) N, the rolling contact force at each period's end under its torque (only on a floor
            with friction, while the foot rolls).

    While the stance foot slides, ``X`` has 11 rows: (q, v, s, s', w), the slip s (m) and its rate (m/s) since the
    slide began and the energy w (J) friction took.
    """

    times: np.ndarray
    X: np.ndarray
    T: np.ndarray
    contact: np.ndarray
    qd: np.ndarray
    kin: np.ndarray
    clipped: np.ndarray
    torque_ok: np.ndarray
    finite: np.ndarray
    torque_failure: str | None = None
    end_contact: np.ndarray | None = None

    def followed_by(self, after: _Periods) -> _Periods:
        """These periods, then ``after`` (which start where these end), as one run of periods."""
        def joined(a, b):
            return np.concatenate((a, b), axis=-1)

        end = None if self.end_contact is None or after.end_contact is None else \
            joined(self.end_contact, after.end_contact)
        return _Periods(joined(self.times, after.times[1:]), joined(self.X, after.X), joined(self.T, after.T),
                        joined(self.contact, after.contact), joined(self.qd, after.qd), joined(self.kin, after.kin),
                        joined(self.clipped, after.clipped), joined(self.torque_ok, after.torque_ok),
                        joined(self.finite, after.finite), after.torque_failure, end)


_YES, _NO = np.ones(1, bool), np.zeros(1, bool)  # one period's flags (never written to)


class _PythonPeriods:
    """One control period at a time: the controller object, then RK4 on Pinocchio's rolling dynamics."""

    #: Computing a period advances the controller object's own state: periods are computed only when they will be
    #: scanned next.
    speculative = False

    #: Stick-slip switches are the event loop's on this path.
    takes_switches = False

    def switches(self, run: _Run, t: float) -> bool:
        """Stick-slip switches are the event loop's on this path."""
        return False

    def __init__(self, sim: Simulator):
        self.controller = sim.controller
        reference = self.controller.reference
        self.ref_q = reference.q if reference is not None else None
        self.limits = sim.torque_limits
        self.limited = bool(np.any(np.isfinite(self.limits)))
        self.dt = 1.0 / sim.control_rate
        self.kinematics = sim._kinematics
        self.integrator = sim._integrator
        self.contact = self.integrator.contact
        self.cone = sim.friction is not None
        #: The stance mode: None while the foot rolls, else the signed kinetic coefficient of its slide.
        self.mode: float | None = None

    def advance(self, x: np.ndarray, T: np.ndarray, h: float) -> np.ndarray:
        """The state after h seconds with T held, in the current stance mode."""
        return self.integrator.advance(x, T, h, self.mode)

    def slip_after(self, x: np.ndarray, T: np.ndarray, sigma: float, h: float) -> float:
        """The slip rate s' (m/s) h seconds into a slide from x under T with friction ``sigma F_n``."""
        return float(self.integrator.advance(x, T, h, sigma)[9])

    def held(self, x: np.ndarray, T: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """h seconds from x with T held in the current stance mode: the state at the end, the swing kinematics
        there (m), the reaction (F_t, F_n) at x and, while the foot rolls, the rolling reaction at the end (N; NaN
        while it slides or where the state is not finite)."""
        x_next = self.advance(x, T, h)
        finite = math.isfinite(float(x_next @ x_next))
        kin = np.array(self.kinematics(x_next[:4]) if finite else (np.nan,) * 3)
        end = self.contact(x_next, T, None) if self.mode is None and finite else np.full(2, np.nan)
        return x_next, kin, self.contact(x, T, self.mode), end

    def contact_after(self, x: np.ndarray, T: np.ndarray, h: float) -> np.ndarray:
        """The rolling reaction (F_t, F_n) in N h seconds from x under T (the foot rolling)."""
        return self.contact(self.advance(x, T, h), T, None)

    def reset(self, x: np.ndarray) -> None:
        qc, vc = coordinates.to_absolute(x[:4], x[4:8])
        self.controller.reset(0.0, qc, vc)

    def accept(self, k: int) -> None:
        """The loop kept period ``k``: nothing to carry (the controller holds its own state)."""

    def periods(self, run: _Run, x: np.ndarray, t: float) -> _Periods:
        """The control period from state ``x`` at time ``t`` (s)."""
        dt = self.dt
        q, v = x[:4], x[4:8]
        qc, vc = coordinates.to_absolute(q, v)
        qd = (self.ref_q(t - run.t_step) if self.ref_q is not None else qc)[:, None]
        times = np.array([t, t + dt])
        try:
            T_cmd = np.asarray(self.controller.torque(t - run.t_step, qc, vc), dtype=float)
        except NonFiniteError as exc:  # a controller far outside its range: the walk ends, as a result
            return _Periods(times, np.full((8, 1), np.nan), np.full((4, 1), np.nan), np.zeros((2, 1)), qd,
                            np.full((3, 1), np.nan), _NO, _NO, _NO, str(exc))
        if T_cmd.shape != (4,):
            raise InvalidArgumentError(f"{type(self.controller).__name__}.torque must return 4 torques (N m), "
                                       f"got shape {T_cmd.shape}")
        T = np.minimum(np.maximum(T_cmd, -self.limits), self.limits) if self.limited else T_cmd
        clipped = _YES if self.limited and not np.array_equal(T, T_cmd) else _NO
        if not math.isfinite(float(T @ T)):
            return _Periods(times, np.full((8, 1), np.nan), T[:, None], np.zeros((2, 1)), qd,
                            np.full((3, 1), np.nan), clipped, _NO, _NO, f"controller returned torques {T_cmd.tolist()}")
        if self.mode is not None:
            contact = self.contact(x, T, self.mode)
            x_next = self.advance(x, T, dt)
        else:
            q_next, v_next, contact = self.integrator.roll(q, v, T, dt)
            x_next = np.concatenate((q_next, v_next))
        finite = math.isfinite(float(x_next @ x_next))
        kin = np.array(self.kinematics(x_next[:4]) if finite else (np.nan,) * 3)[:, None]
        end = None
        if self.cone and self.mode is None:
            end = (self.contact(x_next, T, None) if finite else np.full(2, np.nan))[:, None]
        return _Periods(times, x_next[:, None], T[:, None], np.asarray(contact)[:2, None],
                        qd, kin, clipped, _YES, _YES if finite else _NO, end_contact=end)


class _CompiledPeriods:
    """Control periods in compiled chunks: the law, the zero-order hold and RK4 of the rolling dynamics in C."""

    #: A chunk's periods carry nothing until the loop accepts one of them (:meth:`accept`).
    speculative = True

    def __init__(self, sim: Simulator, loop):
        reference = sim.controller.reference
        self.loop = loop
        self.big, self.reach, self.small, self.short, self.switch_size = loop.sizes
        self.dt = dt = 1.0 / sim.control_rate
        # Shorter chunks once a long one would reach into the last tail's time before the reference's step end,
        # where the touchdown is expected: one that ends at least a quarter of a tail past it when it can (the
        # default sweep's touchdowns come within 1 ms of the plan's), else tails. On a floor with friction, tails
        # unless a compiled chunk settles the stick-slip switches (the loop hands a switch met in the reach to it;
        # otherwise what a long chunk computes past the switch is lost).
        self.step_time = reference.step_time
        self.tail_from = reference.step_time - (self.big + self.small) * dt
        self.switching = loop.functions.get("switching")
        self.reaches = sim.friction is None or self.takes_switches
        self.margin = 0.25 * self.small * dt
        self.constants = (dt, sim.torque_limits, reference.power_coefficients, reference.step_time,
                          loop.law_values, loop.plant_inertias, loop.model_inertias)
        functions = loop.functions
        self._advance, self._kinematics = functions["advance"], functions["kinematics"]
        if self.takes_switches:
            from kneewalker.walker.compiled import RECORD, SAMPLE  # CasADi only when it is used

            self.record, self.sample = RECORD, SAMPLE
        self.cone = (0.0, 0.0) if sim.friction is None else (sim.friction.static, sim.friction.kinetic)
        self.mode: float | None = None  # as _PythonPeriods.mode
        self.z = np.zeros(loop.state_size)
        self.previous: float | None = None  # the last control call's time since the step began (None after a reset)
        self._chunk: tuple[np.ndarray, np.ndarray] | None = None

    def advance(self, x: np.ndarray, T: np.ndarray, h: float) -> np.ndarray:
        """The state after h seconds with T held, in the current stance mode."""
        inertias = self.loop.plant_inertias
        if self.mode is None:
            return self._advance(x, T, h, inertias)[0].ravel().copy()
        return self.loop.functions["slide_advance"](x, T, h, self.mode, inertias)[0].ravel().copy()

    def contact(self, x: np.ndarray, T: np.ndarray, sigma: float | None) -> np.ndarray:
        """The ground reaction (F_t, F_n) in N at state x under T, rolling (sigma None) or sliding."""
        functions, inertias = self.loop.functions, self.loop.plant_inertias
        if sigma is None:
            return functions["contact"](x[:8], T, inertias)[0].ravel().copy()
        return functions["slide_contact"](x, T, sigma, inertias)[0].ravel()[:2].copy()

    def slip_after(self, x: np.ndarray, T: np.ndarray, sigma: float, h: float) -> float:
        """The slip rate s' (m/s) h seconds into a slide from x under T with friction ``sigma F_n``."""
        return float(self.loop.functions["slide_advance"](x, T, h, sigma, self.loop.plant_inertias)[0].ravel()[9])

    def held(self, x: np.ndarray, T: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """As :meth:`_PythonPeriods.held`, in one compiled call (``held``, ``slide_held``)."""
        functions, inertias = self.loop.functions, self.loop.plant_inertias
        if self.mode is None:
            x_next, kin, start, end = functions["held"](x, T, h, inertias)
            return x_next.ravel().copy(), kin.ravel().copy(), start.ravel().copy(), end.ravel().copy()
        y_next, kin, start = functions["slide_held"](x, T, h, self.mode, inertias)
        return y_next.ravel().copy(), kin.ravel().copy(), start.ravel().copy(), np.full(2, np.nan)

    def contact_after(self, x: np.ndarray, T: np.ndarray, h: float) -> np.ndarray:
        """As :meth:`_PythonPeriods.contact_after`, in one compiled call."""
        return self.loop.functions["held"](x, T, h, self.loop.plant_inertias)[3].ravel().copy()

    def kinematics(self, q0: np.ndarray) -> StepKinematics:
        return StepKinematics(*self._kinematics(q0)[0].ravel().tolist())

    def reset(self, x: np.ndarray) -> None:
        self.z, self.previous = np.zeros(self.loop.state_size), None

    def accept(self, k: int) -> None:
        """The loop kept the chunk up to period ``k``: the controller's state and clock continue from there."""
        Z, since = self._chunk
        self.z, self.previous = Z[:, k].copy(), float(since[k])

    def periods(self, run: _Run, x: np.ndarray, t: float) -> _Periods:
        """A chunk of control periods from state ``x`` at time ``t`` (s)."""
        # Short chunks near the expected touchdown, while the foot slides, and for a while after a stick-slip
        # switch (where the next one tends to come soon): the periods after an event are computed for nothing.
        functions, dt = self.loop.functions, self.dt
        if self.mode is not None:
            young = t - run.slide_start < self.short * dt
            chunk, n = (functions["slide_short"], self.short) if young else (functions["slide_tail"], self.small)
        elif t - run.last_switch < self.short * dt:
            chunk, n = functions["short"], self.short
        elif t - run.last_switch < self.small * dt:
            chunk, n = functions["tail"], self.small
        elif t - run.t_step >= self.tail_from:
            left = self.step_time - (t - run.t_step)  # s to the expected touchdown
            reach = self.reaches and self.small * dt < left + self.margin <= self.reach * dt
            chunk, n = (functions["reach"], self.reach) if reach else (functions["tail"], self.small)
        else:
            chunk, n = functions["chunk"], self.big
        times, since, elapsed = self._clock(run, t, n)
        extra = () if self.mode is None else (self.mode,)
        out = chunk(x, self.z, since, elapsed, *self.constants, *extra)
        X, Z, T, contact, qd, kin, clipped, *end = (np.array(o) for o in out)  # copies: the buffers are reused
        self._chunk = (Z, since)
        return _Periods(times, X, T, contact, qd, kin, clipped[0], np.isfinite(T).all(axis=0),
                        np.isfinite(X).all(axis=0), end_contact=end[0] if end else None)


    def _clock(self, run: _Run, t: float, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """n periods from t: their start times and the last one's end (s), the controller's clock at each start
        (s since the step began) and the time since its previous call (s)."""
        # Accumulated as the Python path does (t += dt: accumulate adds in sequence, not pairwise).
        times = np.full(n + 1, self.dt)
        times[0] = t
        times = np.add.accumulate(times)
        since = times[:-1] - run.t_step
        elapsed = np.empty(n)  # since's differences, the first from the previous call (0 after a reset)
        elapsed[0] = 0.0 if self.previous is None else since[0] - self.previous
        np.subtract(since[1:], since[:-1], out=elapsed[1:])
        return times, since, elapsed

    @property
    def takes_switches(self) -> bool:
        """Whether a compiled chunk locates and settles stick-slip switches (on a floor with friction)."""
        return self.switching is not None

    def switches(self, run: _Run, t: float) -> bool:
        """Whether the next periods, from t (s), go to the compiled chunk that locates and settles stick-slip
        switches itself: on a floor with friction, while the foot slides or soon after a switch (where they
        chatter), and not again from the tick where that chunk last left a period to the event loop."""
        return self.takes_switches and t != run.handed_back and (
            self.mode is not None or t - run.last_switch < self.small * self.dt or t == run.switch_from)

    def switching_periods(self, run: _Run, x: np.ndarray, t: float, height: float) -> tuple[np.ndarray, ...]:
        """:data:`~kneewalker.walker.compiled.SWITCHING` periods from the tick t (s), the swing foot ``height`` m
        above the ground there, stick-slip switches inside
        them located and settled (:func:`kneewalker.walker.compiled.switching_period`): the period start times and
        the last one's end (s), the controller's clock at each start, then the states (15, n), the law's states,
        the torques, the clipped flags and the records (one column per period)."""
        n = self.switch_size
        times, since, elapsed = self._clock(run, t, n)
        y = np.zeros(15)
        y[:x.size] = x
        y[11] = 0.0 if self.mode is None else run.direction
        y[12], y[13], y[14] = run.last_switch, 1.0, height
        mu, mu_k = self.cone
        out = self.switching(y, self.z, np.vstack((times[:-1], times[1:])), elapsed, *self.constants,
                             np.array((mu, mu_k, run.t_step)))
        return (times, since, *(np.array(o) for o in out))


class _Run:
    """The state of one run between control periods: time, step, offsets, events, the trace."""

    def __init__(self, sim: Simulator, steps: int):
        self.steps = steps
        # (+ 2 steps: a lift-off inside a period, or at a planned time between ticks, adds a sample)
        periods = int(math.ceil(steps * 2.0 * sim.step_time * sim.control_rate)) + 3 * steps + 8
        # On a floor with friction, each stick-slip switch adds one sample (its held rest of a period).
        self.trace = _Trace(periods if sim.friction is None else 2 * periods + 64)
        self.impacts: list[ImpactEvent] = []
        self.slides: list[SlideEvent] = []
        self.double_supports: list[DoubleSupportEvent] = []
        self.double_support_next = False  # the last strike went into double support
        self.strike: tuple[tuple[float, float], float] = ((0.0, 0.0), 0.0)  # its trailing impulse and separation
        self.failure: Failure | None = None
        self.hold: tuple[np.ndarray, float] | None = None  # the torque held to the next tick after a switch
        self.slide_start = 0.0
        self.direction = 0.0  # of the slide going on: +1 forward, -1 back
        self.jammed = False  # the held rest of a period rolls without a switch (see Simulator._settle)
        self.last_switch = -math.inf
        self.instant_switches = 0
        self.handed_back = math.nan  # the tick from which the switching chunk last left a period to the loop
        self.switch_from = math.nan  # a tick at which the loop met a stick-slip switch and handed it to that chunk
        self.t = self.t_step = self.x_offset = 0.0
        self.step = self.saturated = 0


class _Trace:
    """Preallocated per-sample buffers of a run."""

    def __init__(self, capacity: int):
        self.capacity = capacity
        self.n = 0
        self.t = np.zeros(capacity)
        self.step = np.zeros(capacity, dtype=int)
        self.x = np.zeros(capacity)
        self.q, self.v, self.T, self.qd = (np.zeros((capacity, 4)) for _ in range(4))
        self.contact = np.zeros((capacity, 2))
        self.sliding = np.zeros(capacity)
        self.slip_rate = np.zeros(capacity)
        self.push_off = np.zeros(capacity)
        self.trailing = np.zeros((capacity, 2))

    @property
    def full(self) -> bool:
        return self.n >= self.capacity

    def add(self, t: float, step: int, x: float, q: np.ndarray, v: np.ndarray, T: np.ndarray, qd: np.ndarray,
            contact: np.ndarray, sliding: float = 0.0, slip_rate: float = 0.0, push_off: float = 0.0,
            trailing: np.ndarray | None = None) -> None:
        n = self.n
        if trailing is not None:  # a sample in double support
            self.push_off[n] = push_off
            self.trailing[n] = trailing[0], trailing[1]
        self.t[n], self.step[n], self.x[n] = t, step, x
        self.q[n], self.v[n], self.T[n], self.qd[n] = q, v, T, qd
        self.contact[n] = contact[0], contact[1]
        self.sliding[n], self.slip_rate[n] = sliding, slip_rate
        self.n = n + 1

    def add_many(self, t: np.ndarray, step: int, x: float | np.ndarray, q: np.ndarray, v: np.ndarray, T: np.ndarray,
                 qd: np.ndarray, contact: np.ndarray, sliding: float = 0.0, slip_rate: float | np.ndarray = 0.0
                 ) -> None:
        n, m = self.n, len(t)
        rows = slice(n, n + m)
        self.t[rows], self.step[rows], self.x[rows] = t, step, x
        self.q[rows], self.v[rows], self.T[rows], self.qd[rows], self.contact[rows] = q, v, T, qd, contact
        self.sliding[rows], self.slip_rate[rows] = sliding, slip_rate
        self.n = n + m

    def arrays(self) -> tuple[np.ndarray, ...]:
        """t, step, q, v, T, q_desired, contact, x_offset (trimmed), in SimResult's order.

        Views of the buffers, not copies: a trace serves one run, whose result then owns them.
        """
        n = self.n
        return (self.t[:n], self.step[:n], self.q[:n], self.v[:n], self.T[:n], self.qd[:n], self.contact[:n],
                self.x[:n])

    def double_support(self) -> tuple[np.ndarray, np.ndarray]:
        """The trailing foot's ankle torque (N m) and (tangential, normal) force (N) at each sample (0 in single
        support; views, as :meth:`arrays`)."""
        n = self.n
        return self.push_off[:n], self.trailing[:n]

    def stance(self) -> tuple[np.ndarray, np.ndarray]:
        """The stance foot's mode (0 rolling, +1/-1 sliding forward/back) and slip rate (m/s) at each sample."""
        n = self.n
        return self.sliding[:n].astype(int), self.slip_rate[:n]
