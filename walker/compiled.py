"""The closed loop as compiled code: controller, zero-order hold and RK4 of the stance's domain, per control period.

Built from the project's CasADi transcription of the Pinocchio model
(:mod:`kneewalker.walker.symbolic`), for a plant and a controller's model of
the same kinematic structure. Everything that a study sweeps over is a
*parameter* of the compiled functions, not a constant baked into them: the
plant's and the controller model's inertias, the law's gains, the torque
limits, the reference polynomial and the step time. One compiled library
therefore serves every gait, gain, limit and mass scale of one walker
geometry and one control law.

Functions (relative state ``x = (q, v)`` of :mod:`kneewalker.walker.biped`):

* ``chunk``, ``reach`` and ``tail``: :data:`CHUNK`, :data:`REACH` and :data:`TAIL` control periods in a row:
  per period the law's torque from the absolute state, clipped to the limits and held while ``substeps`` RK4
  steps of the rolling domain (:mod:`kneewalker.walker.domains`, the numpy path's step,
  :func:`kneewalker.walker.rk4.rk4_step`) integrate the plant; out come the states, torques, contact forces at
  the period starts, the desired angles and the step kinematics after each period (the same periods whatever the
  chunk: its size only sets how many are computed per call, and how many past an event are discarded; the long
  ones call a block of :data:`BLOCK` periods in a row, which keeps the generated C quick to compile);
* ``advance``: the plant alone over h seconds with a held torque (to locate
  touchdowns inside a period);
* ``kinematics``: swing-foot height and lead, hip height.

On a floor with friction (``friction=True``) the rolling periods also give the contact force at each period's
end, and the sliding stance has its own functions on the state ``(q, v, s, s', w)`` (slip, its rate, the energy
friction took; :meth:`kneewalker.walker.rolling.RollingSymbolic.sliding_dynamics`), the signed kinetic
coefficient ``sigma`` a last input: ``slide_tail`` and ``slide_short`` (slides are short: no long chunk),
``short`` (a rolling chunk of :data:`SHORT` periods, for just after a switch), ``slide_advance``, ``contact`` /
``slide_contact`` (the reaction at a state; the sliding one also gives s''), ``held`` / ``slide_held`` (the rest
of a period after a switch with the torque held: the state at its end, the kinematics there, the reaction at its
start and, rolling, at its end, in one call), and ``switching``: :data:`SWITCHING` periods in either stance mode
with their stick-slip switches located and settled inside (:func:`switching_period`).

Compiling: the generated C is compiled once with the system C compiler and
cached on disk under a hash of the code (:func:`kneewalker.walker.native.cache_dir`); without a
compiler, or when compiling fails, CasADi's virtual machine runs the same
functions (one warning says so).
"""

from __future__ import annotations

import hashlib
import inspect
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import casadi as ca
import numpy as np

from kneewalker.walker import native
from kneewalker.walker.biped import Biped
from kneewalker.walker.coordinates import A_INV, A_MATRIX, OFFSET
from kneewalker.walker.domains import DOUBLE_SUPPORT, ROLLING, ContactDomain, SlidingSupport
from kneewalker.walker.fingerprint import LRUCache, body_fingerprint
from kneewalker.walker.friction import SLIDE_PROBE
from kneewalker.walker.rk4 import rk4_step
from kneewalker.walker.rolling import RollingSymbolic
from kneewalker.walker.roots import EVENT_TOLERANCE
from kneewalker.walker.symbolic import SymbolicModel, inertia_vector

#: Control periods per ``chunk`` call, long enough to amortize the call.
CHUNK = 256
#: Control periods per ``reach`` call: a step's last call when it ends just past the expected touchdown (periods
#: after an event are discarded). A step of the default gait (880 periods, its touchdowns within a period or two
#: of the plan's in the default sweep) takes three chunks and one reach where tails took seven calls.
REACH = 128
#: Control periods per ``tail`` call, used near the expected touchdown when a reach would not end past it, and
#: after a stick-slip switch, so that little is computed past the next event.
TAIL = 32
#: Control periods per call just after a stick-slip switch and while a slide is young (friction loops only).
SHORT = 8
#: Control periods per ``switching`` call (friction loops only): a chatter of stick-slip switches, handled inside.
SWITCHING = 64
#: Control periods per unrolled block of the longer chunks (:data:`CHUNK`, :data:`REACH`, :data:`TAIL`: each a
#: multiple of it). Unrolling a chunk's periods one by one gave the compiler hundreds of call sites to get through
#: (3.4 s per library at -O1, measured, against 0.8 s without the two longest chunks).
BLOCK = 16
#: Bump when the generated functions change meaning (part of the cache key with the code's hash).
FORMAT = 1
def _flat_parameters(law) -> tuple[list[str], list[tuple[int, ...]], np.ndarray]:
    names = sorted(law.parameters)
    shapes = [np.shape(law.parameters[k]) for k in names]
    # Column-major, as CasADi reshapes.
    values = np.concatenate([np.ravel(np.asarray(law.parameters[k], float), order="F") for k in names]) if names \
        else np.zeros(0)
    return names, shapes, values


@dataclass(frozen=True)
class LoopSymbols:
    """The closed loop's symbolic inputs (the state, the law's, the references', the plant's and the model's
    parameters) and the control law at a period's start: the torques after the limits, the law's next state,
    the desired angles and whether a limit clipped."""

    x: ca.SX
    z: ca.SX
    t: ca.SX
    elapsed: ca.SX
    dt: ca.SX
    limits: ca.SX
    coeffs: ca.SX
    step_time: ca.SX
    p_law: ca.SX
    p_plant: ca.SX
    p_model: ca.SX
    T: ca.SX
    z_next: ca.SX
    qd: ca.SX
    clipped: ca.SX


def _control_law(rolling: RollingSymbolic, ctrl: RollingSymbolic, law) -> LoopSymbols:
    """The law's torques at the state ``x`` (relative coordinates), with the controller's model ``ctrl``."""
    names, shapes, values = _flat_parameters(law)
    A, A_inv, off = ca.DM(A_MATRIX), ca.DM(A_INV), ca.DM(OFFSET)

    x = ca.SX.sym("x", 8)
    z = ca.SX.sym("z", law.state_size)
    t = ca.SX.sym("t")  # s since the step began
    elapsed = ca.SX.sym("elapsed")  # s since the previous control call (0 after a reset)
    dt = ca.SX.sym("dt")  # control period, s
    limits = ca.SX.sym("limits", 4)  # N m
    coeffs = ca.SX.sym("coeffs", 12, 11)  # desired q, v, a: power-basis coefficients in s = 2 t / T - 1
    step_time = ca.SX.sym("step_time")
    p_law = ca.SX.sym("p_law", values.size)
    p_plant = ca.SX.sym("p_plant", rolling.n_inertia)
    p_model = ca.SX.sym("p_model", ctrl.n_inertia)

    params: dict[str, Any] = {}
    offset = 0
    for name, shape in zip(names, shapes, strict=True):
        size = int(np.prod(shape)) if shape else 1
        block = p_law[offset:offset + size]
        params[name] = ca.reshape(block, *shape) if len(shape) == 2 else block
        offset += size

    q, v = x[:4], x[4:]
    q_abs, v_abs = A @ q + off, A @ v
    s = 2.0 * ca.fmin(ca.fmax(t, 0.0), step_time) / step_time - 1.0
    desired = coeffs @ ca.vertcat(*[s**k for k in range(11)])
    qd, vd, ad = desired[0:4], desired[4:8], desired[8:12]

    def controller_id(qa, va, aa):
        # The controller's model in absolute coordinates: q_rel = A^-1 (q - off), tau_abs = A^-T T_rel.
        T_rel, _ = ctrl.inverse_dynamics(A_inv @ (qa - off), A_inv @ va, A_inv @ aa, p_model)
        return A_inv.T @ T_rel

    T_cmd, z_next = law.symbolic(controller_id, q_abs, v_abs, qd, vd, ad, z, elapsed, params)
    low, high = T_cmd < -limits, T_cmd > limits  # comparisons, not fmin/fmax: a NaN torque stays NaN
    T = ca.if_else(low, -limits, ca.if_else(high, limits, T_cmd))
    clipped = ca.sum1(low + high) > 0
    return LoopSymbols(x, z, t, elapsed, dt, limits, coeffs, step_time, p_law, p_plant, p_model, T, z_next, qd,
                        clipped)


def build_functions(plant: Biped, model: Biped, law, substeps: int, friction: bool = False
                    ) -> dict[str, ca.Function]:
    """The CasADi (SX inside) functions of the compiled closed loop; see the module docstring.

    Args:
        plant: the simulated walker (its geometry; its inertias are a parameter).
        model: the controller's walker model (same geometry; inertias a parameter).
        law: the controller's law in absolute coordinates: a
            :class:`kneewalker.control.laws.ControlLaw` (anything with its ``name``, ``parameters``,
            ``state_size`` and ``symbolic(...)`` returning the physical torques).
        substeps: RK4 steps per control period.
        friction: also the functions of a foot that can slide (see the module docstring).
    """
    rolling = RollingSymbolic(plant)
    loop = _control_law(rolling, RollingSymbolic(model), law)
    x, T, p_plant = loop.x, loop.T, loop.p_plant
    q, v = x[:4], x[4:]

    T_in = ca.SX.sym("T", 4)
    h = ca.SX.sym("h")
    qs, vs = ca.SX.sym("qs", 4), ca.SX.sym("vs", 4)
    accel = ca.Function("accel", [qs, vs, T_in, p_plant], [rolling.forward_dynamics(qs, vs, T_in, p_plant)])

    def rk4(state, torque, step):
        return domain_rk4(ROLLING, rolling, state, torque, step, substeps, p_plant)

    a_start = accel(q, v, T, p_plant)
    _, contact = rolling.inverse_dynamics(q, v, a_start, p_plant)
    x_next = rk4(x, T, loop.dt)
    kin = ca.Function("kin", [qs], [rolling.kinematics(qs)])
    outputs = [x_next, loop.z_next, T, contact, loop.qd, kin(x_next[:4]), loop.clipped]
    xs = ca.SX.sym("x", 8)
    if friction:  # the contact force at each period's end under its torque, where the cone may be left
        contact_f = ca.Function("contact", [xs, T_in, p_plant], [
            rolling.inverse_dynamics(xs[:4], xs[4:], accel(xs[:4], xs[4:], T_in, p_plant), p_plant)[1]])
        outputs.append(contact_f(x_next, T, p_plant))
    period_sx = ca.Function("period_sx", [x, loop.z, loop.t, loop.elapsed, loop.dt, loop.limits, loop.coeffs,
                                          loop.step_time, loop.p_law, p_plant, loop.p_model],
                            ca.cse(outputs))  # cse: merge repeated kinematics
    block = _chunk(period_sx, BLOCK, f"block_{law.name}")  # one block for every long chunk
    functions = {
        "chunk": _chunk(period_sx, CHUNK, f"chunk_{law.name}", block),
        "reach": _chunk(period_sx, REACH, f"reach_{law.name}", block),
        "tail": _chunk(period_sx, TAIL, f"tail_{law.name}", block),
        "advance": ca.Function("advance", [xs, T_in, h, p_plant], [rk4(xs, T_in, h)]),
        "kinematics": kin,
    }
    if not friction:
        return functions
    x_held = rk4(xs, T_in, h)  # the held rest of a period after a switch, in one call
    held = ca.Function("held", [xs, T_in, h, p_plant], [x_held, kin(x_held[:4]), contact_f(xs, T_in, p_plant),
                                                         contact_f(x_held, T_in, p_plant)])
    sliding, slide_sx = _sliding_functions(rolling, loop, law.name, substeps, kin, T_in, h)
    functions |= {"short": _chunk(period_sx, SHORT, f"short_{law.name}"), "contact": contact_f, "held": held,
                  **sliding}
    switching = switching_period(loop, functions, kin, period_sx, slide_sx)
    block = _chunk(switching, BLOCK, f"switching_block_{law.name}")
    return functions | {"switching": _chunk(switching, SWITCHING, f"switching_{law.name}", block)}


def _sliding_functions(rolling: RollingSymbolic, loop: LoopSymbols, name: str, substeps: int, kin: ca.Function,
                       T_in: ca.SX, h: ca.SX) -> tuple[dict[str, ca.Function], ca.Function]:
    """The functions of the sliding stance: state (q, v, s, s', w), friction F_t = sigma F_n (see the module
    docstring); and the sliding chunks' period."""
    p_plant = loop.p_plant
    qs, vs = ca.SX.sym("qs", 4), ca.SX.sym("vs", 4)
    sigma = ca.SX.sym("sigma")
    sd_in = ca.SX.sym("sd")
    a_s, sdd_s, fn_s = rolling.sliding_dynamics(qs, vs, sd_in, T_in, sigma, p_plant)
    slide = ca.Function("slide", [qs, vs, sd_in, T_in, sigma, p_plant], [a_s, sdd_s, fn_s])

    def slide_rk4(state, torque, step, sg):
        return domain_rk4(SlidingSupport(sg), rolling, state, torque, step, substeps, p_plant)

    z, t, elapsed, limits, coeffs, step_time = loop.z, loop.t, loop.elapsed, loop.limits, loop.coeffs, loop.step_time
    law_f = ca.Function("law", [loop.x, z, t, elapsed, limits, coeffs, step_time, loop.p_law, loop.p_model],
                        [loop.T, loop.z_next, loop.qd, loop.clipped])
    y = ca.SX.sym("y", 11)
    T_y, z_y, qd_y, clipped_y = law_f(y[:8], z, t, elapsed, limits, coeffs, step_time, loop.p_law, loop.p_model)
    _, sdd_y, fn_y = slide(y[:4], y[4:8], y[9], T_y, sigma, p_plant)
    y_next = slide_rk4(y, T_y, loop.dt, sigma)
    slide_outputs = ca.cse([y_next, z_y, T_y, ca.vertcat(sigma * fn_y, fn_y), qd_y, kin(y_next[:4]), clipped_y])
    slide_sx = ca.Function("slide_sx", [y, z, t, elapsed, loop.dt, limits, coeffs, step_time, loop.p_law, p_plant,
                                        loop.p_model, sigma], slide_outputs)
    ys = ca.SX.sym("y", 11)
    _, sdd_c, fn_c = slide(ys[:4], ys[4:8], ys[9], T_in, sigma, p_plant)
    y_held = slide_rk4(ys, T_in, h, sigma)
    functions = {
        "slide_held": ca.Function("slide_held", [ys, T_in, h, sigma, p_plant],
                                  [y_held, kin(y_held[:4]), ca.vertcat(sigma * fn_c, fn_c)]),
        "slide_tail": _chunk(slide_sx, TAIL, f"slide_tail_{name}"),
        "slide_short": _chunk(slide_sx, SHORT, f"slide_short_{name}"),
        "slide_advance": ca.Function("slide_advance", [ys, T_in, h, sigma, p_plant], [slide_rk4(ys, T_in, h, sigma)]),
        "slide_contact": ca.Function("slide_contact", [ys, T_in, sigma, p_plant],
                                     [ca.vertcat(sigma * fn_c, fn_c, sdd_c)]),
    }
    return functions, slide_sx


#: Illinois iterations a compiled switch may take; one that needs more is left to the event loop.
SWITCH_ITERATIONS = 24


class SampleRows(NamedTuple):
    """The rows of one recorded sample in a switching period's record (:attr:`RecordRows.a`; :attr:`RecordRows.b`
    from its second row, its first the recorded flag), as the event loop reads them."""

    first: int = 0  # sample a: the recorded flag; sample b: its time (s)
    direction: int = 1  # of the slide (0 rolling, +1/-1)
    state: slice = slice(2, 13)  # (q, v, s, s', w) (11)
    reaction: slice = slice(13, 15)  # (F_t, F_n), N
    desired: slice = slice(15, 19)  # the reference's angles (rad)


#: The layout of a recorded sample.
SAMPLE = SampleRows()


class RecordRows(NamedTuple):
    """The rows of a switching period's record (:func:`switching_period`), as the event loop reads them."""

    ok: int = 0
    a: slice = slice(1, 20)  # the sample at the tick: recorded flag, direction, state (11), reaction (2), desired (4)
    b: slice = slice(20, 40)  # the sample at a switch: recorded flag, then as a's with the time first
    began: int = 40  # a slide began (flag), at (s)
    began_time: int = 41
    ended: int = 42  # a slide ended (flag), at (s), its slip (m) and the energy friction took (J)
    ended_time: int = 43
    slip: int = 44
    energy: int = 45
    ends: slice = slice(46, 68)  # the period's end without its switch, then with it: (q, v) (8), kinematics (3)
    height: int = 54  # the swing foot's height at the end without the switch (m)
    end_height: int = 65  # ... and with it


#: The layout of a switching period's record.
RECORD = RecordRows()
#: Rows of a switching period's record (its last field's end).
RECORD_ROWS = RECORD.ends.stop


def _branch(name: str, condition, inputs: list, if_true, if_false):
    """``if_true(*inputs)`` where ``condition`` holds, else ``if_false(*inputs)``: only the branch taken is
    computed (a CasADi switch of two functions of the same explicit inputs)."""
    symbols = [ca.MX.sym(f"{name}_{i}", value.sparsity()) for i, value in enumerate(inputs)]
    f_true = ca.Function(f"{name}_true", symbols, [if_true(*symbols)])
    f_false = ca.Function(f"{name}_false", symbols, [if_false(*symbols)])
    return ca.Function.if_else(name, f_true, f_false)(condition, *inputs)


def _illinois_function(name: str, f, p_size: int) -> ca.Function:
    """One iteration of :func:`kneewalker.walker.roots.illinois` (same arithmetic) on the bracket
    ``(a, fa, b, fb, side, c, done)``, skipped once done: ``f(h, state, T, p, extra)`` the guard at h s."""
    bracket, state, T, p, extra = (ca.MX.sym("bracket", 7), ca.MX.sym("state", 11), ca.MX.sym("T", 4),
                                   ca.MX.sym("p", p_size), ca.MX.sym("extra", 2))
    a, fa, b, fb, side = bracket[0], bracket[1], bracket[2], bracket[3], bracket[4]
    c = (a * fb - b * fa) / (fb - fa)
    fc = f(c, state, T, p, extra)
    above = fc > 0
    a_n = ca.if_else(above, c, a)
    fa_n = ca.if_else(above, fc, ca.if_else(side == 1, fa * 0.5, fa))
    b_n = ca.if_else(above, b, c)
    fb_n = ca.if_else(above, ca.if_else(side == -1, fb * 0.5, fb), fc)
    done = ca.logic_or(b_n - a_n < EVENT_TOLERANCE, fc == 0.0)
    step = ca.Function(f"{name}_step", [bracket, state, T, p, extra],
                       [ca.vertcat(a_n, fa_n, b_n, fb_n, ca.if_else(above, -1.0, 1.0), c, done)])
    keep = ca.Function(f"{name}_keep", [bracket, state, T, p, extra], [bracket])
    return ca.Function.if_else(name, keep, step)


def _illinois(iteration: ca.Function, b, fa, fb, state, T, p, extra):
    """:func:`kneewalker.walker.roots.illinois` on [0, b] (fa > 0 >= fb): (the root, converged within
    :data:`SWITCH_ITERATIONS`)."""
    bracket = ca.vertcat(0.0, fa, b, fb, 0.0, b, 0.0)
    for _ in range(SWITCH_ITERATIONS):
        bracket = iteration(bracket[6], bracket, state, T, p, extra)
    return bracket[5], bracket[6]


def switching_period(loop: LoopSymbols, functions: dict[str, ca.Function], kin: ca.Function, period: ca.Function,
                     slide_period: ca.Function) -> ca.Function:
    """One control period on a floor with friction, its stick-slip switches located and settled inside it.

    The same events, in the same order and with the same arithmetic, as the event loop
    (``Simulator._walk`` in :mod:`kneewalker.walker.simulator`) for the cases that make a foot chatter: a rolling foot
    whose reaction leaves the cone at the tick (it slides from there, the period held), or inside the period (the
    switch located, the slide's direction probed, the rest of the period held sliding); a sliding foot that sticks
    inside the period (located, its reaction inside the cone, the rest held rolling). Anything else (a lift-off, a
    jam, a second switch in the held rest, a slide from rest that stops within its first period, an instant switch,
    a located switch that did not converge, a non-finite number) clears ``ok``, and the event loop computes that
    period itself.

    Inputs: ``y`` (15,): the state (q, v, s, s', w) (zeros past q, v while rolling), the slide's direction (0
    rolling), the last located switch's time (s), whether to compute the period (1; 0 after a period left to the
    loop, or in which the swing foot came down to the ground: the rest of the chunk is skipped) and the swing
    foot's height at the period's start (m); the law's state; the
    period's start and end times (2,) (s, absolute); ``elapsed``; the loop's constants; ``cone`` (3,): mu, mu_k and
    the step's start time (s).
    Outputs: y and the law's state after the period, the torques, whether they were clipped, and the period's
    record (:data:`RECORD`): ``ok``; sample ``a`` at the tick and ``b`` at a switch (recorded flag, [b: time,]
    direction, state (11,), reaction (F_t, F_n), desired angles); the slide begun (flag, time) and ended (flag,
    time, slip, energy); the state (q, v) and swing kinematics at the period's end without its switch, then with
    it (the loop's failure checks).

    A period without a switch is the chunks' own (``period`` rolling, ``slide_period`` sliding: the same numbers
    bit for bit), and so are the functions a switch is located and settled with (``functions``: the plant's
    ``advance``, ``contact``, ``slide_advance``, ``slide_contact``).
    """
    roll_adv, slide_adv = functions["advance"], functions["slide_advance"]
    roll_contact, slide_contact = functions["contact"], functions["slide_contact"]
    desired = ca.Function("desired", [loop.t, loop.coeffs, loop.step_time], [loop.qd])
    Y, Z, times, elapsed = ca.MX.sym("y", 15), ca.MX.sym("z", loop.z.numel()), ca.MX.sym("t", 2), ca.MX.sym("elapsed")
    # The period's start and end times, both given: CasADi would simplify (t + dt) - t to dt, where the event loop
    # holds a period's rest for t_next - t.
    t = times[0]
    dt, limits, coeffs, step_time = ca.MX.sym("dt"), ca.MX.sym("limits", 4), ca.MX.sym("coeffs", 12, 11), \
        ca.MX.sym("step_time")
    p_law, p, p_model = (ca.MX.sym("p_law", loop.p_law.numel()), ca.MX.sym("p_plant", loop.p_plant.numel()),
                         ca.MX.sym("p_model", loop.p_model.numel()))
    cone = ca.MX.sym("cone", 3)
    since = t - cone[2]
    zeros3 = ca.DM.zeros(3)
    no_b, no_slide = ca.DM.zeros(20), ca.DM.zeros(6)

    def finite(*values):
        total = 0.0
        for value in values:
            total = total + ca.sum1(value)
        return ca.logic_and(total == total, ca.fabs(total) < ca.inf)

    def fits(c, mu):  # the event loop's test of a rolling reaction against the static cone
        return ca.fabs(c[0]) <= mu * c[1]

    def inside(c, mu):  # the cone's margin, the guard located (N)
        return mu * c[1] - ca.fabs(c[0])

    def all_of(*flags):
        out = flags[0]
        for flag in flags[1:]:
            out = ca.logic_and(out, flag)
        return out

    rolling_guard = _illinois_function("leaves", lambda h, state, T_, p_, extra: inside(
        roll_contact(roll_adv(state[:8], T_, h, p_), T_, p_), extra[0]), loop.p_plant.numel())
    sliding_guard = _illinois_function("sticks", lambda h, state, T_, p_, extra: extra[0] * slide_adv(
        state, T_, h, extra[1], p_)[9], loop.p_plant.numel())

    def probe(x_rest, T_, p_, mu_k):
        """The direction of a slide from rest at x_rest (+1, -1; 0 when neither is consistent)."""
        first = -ca.copysign(1.0, roll_contact(x_rest, T_, p_)[0])
        rest = ca.vertcat(x_rest, zeros3)
        forward = first * slide_adv(rest, T_, SLIDE_PROBE, -mu_k * first, p_)[9] > 0.0
        back = -first * slide_adv(rest, T_, SLIDE_PROBE, -mu_k * -first, p_)[9] > 0.0
        return ca.if_else(forward, first, ca.if_else(back, -first, 0.0))

    def slide_from(x_from, t_from, t_next, T_, p_, mu_k):
        """A slide from the rolling state x_from at t_from (s) to the tick t_next, the torque held: its direction
        (the probe's), the sliding state it starts from, the state at the tick and the reaction at its start."""
        direction = probe(x_from, T_, p_, mu_k)
        sigma = -mu_k * direction
        rest = ca.vertcat(x_from, zeros3)
        return direction, rest, slide_adv(rest, T_, t_next - t_from, sigma, p_), slide_contact(rest, T_, sigma,
                                                                                                p_)[:2]

    # A rolling foot: the chunks' period (its reaction at the tick c0, at the end c1).
    x1, z_roll, T_roll, c0, qd_roll, kin1, clipped_roll, c1 = period(Y[:8], Z, since, elapsed, dt, limits, coeffs,
                                                                     step_time, p_law, p, p_model)

    def tick_slide(Y_, T_, qd_, times_, dt_, coeffs_, step_time_, p_, cone_, c0_):
        """The reaction leaves the cone at the tick: a slide from there, the rest of the period held."""
        t_, t_next_ = times_[0], times_[1]
        x, last = Y_[:8], Y_[12]
        direction, rest, y1, reaction = slide_from(x, t_, t_next_, T_, p_, cone_[1])
        kin1 = kin(y1[:4])
        ok = all_of(c0_[1] > 0.0, finite(T_), direction != 0.0, reaction[1] > 0.0, direction * y1[9] > 0.0,
                    finite(y1))
        return ca.vertcat(y1, direction, last, ok, 1.0, direction, rest, reaction, qd_, no_b,
                          1.0, t_, 0.0, 0.0, 0.0, 0.0, y1[:8], kin1, y1[:8], kin1)

    def rolling_on(Y_, T_, qd_, times_, dt_, coeffs_, step_time_, p_, cone_, c0_, x1, c1, kin1):
        def plain(Y_, T_, qd_, times_, dt_, coeffs_, step_time_, p_, cone_, c0_, x1_, c1_, kin1_):
            ok = all_of(c0_[1] > 0.0, finite(T_), finite(x1_))
            return ca.vertcat(x1_, zeros3, 0.0, Y_[12], ok, 1.0, 0.0, Y_[:8], zeros3, c0_, qd_, no_b, no_slide,
                              x1_, kin1_, x1_, kin1_)

        def leaves(Y_, T_, qd_, times_, dt_, coeffs_, step_time_, p_, cone_, c0_, x1_, c1_, kin1_):
            """The reaction leaves the cone inside the period: located, the foot slides from there."""
            t_, t_next_ = times_[0], times_[1]
            x, last, mu = Y_[:8], Y_[12], cone_[0]
            s, converged = _illinois(rolling_guard, dt_, inside(c0_, mu), inside(c1_, mu), Y_[:11], T_, p_,
                                     ca.vertcat(mu, 0.0))
            x_at = roll_adv(x, T_, s, p_)
            t_switch = t_ + s
            direction, rest, y1, reaction = slide_from(x_at, t_switch, t_next_, T_, p_, cone_[1])
            ok = all_of(c0_[1] > 0.0, finite(T_), converged, direction != 0.0, t_switch != last,
                        reaction[1] > 0.0, direction * y1[9] > 0.0, finite(y1, x1_))
            return ca.vertcat(y1, direction, t_switch, ok, 1.0, 0.0, x, zeros3, c0_, qd_,
                              1.0, t_switch, direction, rest, reaction, desired(t_switch - cone_[2], coeffs_,
                                                                                step_time_),
                              1.0, t_switch, 0.0, 0.0, 0.0, 0.0, x1_, kin1_, y1[:8], kin(y1[:4]))

        inputs = [Y_, T_, qd_, times_, dt_, coeffs_, step_time_, p_, cone_, c0_, x1, c1, kin1]
        return _branch("rolling_switch", fits(c1, cone_[0]), inputs, plain, leaves)

    rolling = ca.vertcat(_branch("rolling_tick", fits(c0, cone[0]),
                                 [Y, T_roll, qd_roll, times, dt, coeffs, step_time, p, cone, c0, x1, c1, kin1],
                                 rolling_on, lambda *a: tick_slide(*a[:10])), z_roll, T_roll, clipped_roll)

    # A sliding foot: the sliding chunks' period (its reaction at the tick, its end without a switch).
    y_ns, z_slide, T_slide, start, qd_slide, _, clipped_slide = slide_period(
        Y[:11], Z, since, elapsed, dt, limits, coeffs, step_time, p_law, p, p_model, -cone[1] * Y[11])

    def slide_plain(Y_, T_, qd_, times_, dt_, coeffs_, step_time_, p_, cone_, start_, y1_):
        d = Y_[11]
        kin1 = kin(y1_[:4])
        ok = all_of(start_[1] > 0.0, finite(T_), finite(y1_))
        return ca.vertcat(y1_, d, Y_[12], ok, 1.0, d, Y_[:11], start_, qd_, no_b, no_slide, y1_[:8], kin1,
                          y1_[:8], kin1)

    def sticks(Y_, T_, qd_, times_, dt_, coeffs_, step_time_, p_, cone_, start_, y1_):
        """The slip rate reaches zero inside the period: located, the foot rolls from there."""
        t_, t_next_ = times_[0], times_[1]
        y, d, last, mu = Y_[:11], Y_[11], Y_[12], cone_[0]
        sigma_ = -cone_[1] * d
        s, converged = _illinois(sliding_guard, dt_, d * y[9], d * y1_[9], y, T_, p_, ca.vertcat(d, sigma_))
        y_at = slide_adv(y, T_, s, sigma_, p_)
        t_switch = t_ + s
        x_at = y_at[:8]
        c_at = roll_contact(x_at, T_, p_)
        x_end = roll_adv(x_at, T_, t_next_ - t_switch, p_)
        c_end = roll_contact(x_end, T_, p_)
        ok = all_of(start_[1] > 0.0, finite(T_), converged, y[9] != 0.0, t_switch != last, c_at[1] > 0.0,
                    fits(c_at, mu), fits(c_end, mu), finite(x_end, y1_))
        return ca.vertcat(x_end, zeros3, 0.0, t_switch, ok, 1.0, d, y, start_, qd_,
                          1.0, t_switch, 0.0, x_at, zeros3, c_at, desired(t_switch - cone_[2], coeffs_, step_time_),
                          0.0, 0.0, 1.0, t_switch, y_at[8], y_at[10], y1_[:8], kin(y1_[:4]), x_end, kin(x_end[:4]))

    sliding = ca.vertcat(_branch("sliding_switch", Y[11] * y_ns[9] > 0.0,
                                 [Y, T_slide, qd_slide, times, dt, coeffs, step_time, p, cone, start, y_ns],
                                 slide_plain, sticks), z_slide, T_slide, clipped_slide)
    inputs = [Y, Z, times, elapsed, dt, limits, coeffs, step_time, p_law, p, p_model, cone]
    rolling_f = ca.Function("rolling_period", inputs, [rolling])
    sliding_f = ca.Function("sliding_period", inputs, [sliding])
    done = ca.Function.if_else("switching_mode", rolling_f, sliding_f)(Y[11] == 0.0, *inputs)
    record = done[13:13 + RECORD_ROWS]
    # The periods after one this chunk leaves to the loop, or whose swing foot comes down to the ground (a
    # touchdown), are not computed.
    touchdown = ca.logic_and(ca.logic_or(record[RECORD.height] <= 0.0, record[RECORD.end_height] <= 0.0),
                             Y[14] > 0.0)
    going = ca.logic_and(record[RECORD.ok] != 0.0, ca.logic_not(touchdown))
    computed = ca.Function("switching_computed", inputs, [ca.vertcat(done[:13], going, record[RECORD.end_height],
                                                                     done[13:])])
    skipped = ca.Function("switching_skipped", inputs, [ca.vertcat(Y[:13], 0.0, Y[14], ca.DM.zeros(RECORD_ROWS), Z,
                                                                   ca.DM.zeros(5))])
    out = ca.Function.if_else("switching_or_not", computed, skipped)(Y[13] != 0.0, *inputs)
    rows, nz = 15 + RECORD_ROWS, loop.z.numel()
    return ca.Function("switching_period", inputs, [out[:15], out[rows:rows + nz], out[rows + nz:rows + nz + 4],
                                                    out[rows + nz + 4], out[15:rows]])


def domain_rk4(domain: ContactDomain, rolling: RollingSymbolic, state, torque, step, substeps: int, p_plant):
    """``substeps`` classical RK4 steps of a domain over ``step`` s, torque held (CasADi expressions).

    The rates are the domain's own (:meth:`kneewalker.walker.domains.ContactDomain.symbolic_rates`) on its
    relative state, and the step is the numpy path's (:func:`kneewalker.walker.rk4.rk4_step`).
    """
    def rate(y):
        return domain.symbolic_rates(rolling, y, torque, p_plant)

    for _ in range(substeps):
        state = rk4_step(rate, state, step / substeps)
    return state


def plant_functions(plant: Biped, substeps: int) -> dict[str, ca.Function]:
    """The plant alone in CasADi, from the RNEA transcription (no controller): the replay of a walk.

    ``advance(x, T, h, p)`` and ``slide_advance(y, T, h, sigma, p)`` (``substeps`` RK4 steps over h s),
    ``contact(x, T, p)`` (N, rolling) and ``slide_contact(y, T, sigma, p)`` ((F_t, F_n, s'')), ``p`` the plant's
    inertia vector (:func:`kneewalker.walker.symbolic.inertia_vector`); states as in the module docstring (double
    support's are :func:`double_support_plant_functions`).
    """
    rolling = RollingSymbolic(plant)
    p = ca.SX.sym("p_plant", rolling.n_inertia)
    qs, vs, T, h, sigma, sd = (ca.SX.sym(n, k) for n, k in (("q", 4), ("v", 4), ("T", 4), ("h", 1), ("sigma", 1),
                                                             ("sd", 1)))
    accel = ca.Function("accel", [qs, vs, T, p], [rolling.forward_dynamics(qs, vs, T, p)])
    slide = ca.Function("slide", [qs, vs, sd, T, sigma, p], list(rolling.sliding_dynamics(qs, vs, sd, T, sigma, p)))
    x, y = ca.SX.sym("x", 8), ca.SX.sym("y", 11)
    contact = rolling.inverse_dynamics(x[:4], x[4:], accel(x[:4], x[4:], T, p), p)[1]
    _, sdd, fn = slide(y[:4], y[4:8], y[9], T, sigma, p)
    return {
        "advance": ca.Function("advance", [x, T, h, p], [domain_rk4(ROLLING, rolling, x, T, h, substeps, p)]),
        "slide_advance": ca.Function("slide_advance", [y, T, h, sigma, p],
                                     [domain_rk4(SlidingSupport(sigma), rolling, y, T, h, substeps, p)]),
        "contact": ca.Function("contact", [x, T, p], [contact]),
        "slide_contact": ca.Function("slide_contact", [y, T, sigma, p], [ca.vertcat(sigma * fn, fn, sdd)]),
    }


def double_support_plant_functions(plant: Biped, substeps: int) -> dict[str, ca.Function]:
    """The plant in double support in CasADi (the replay of a walk's double supports): ``double_advance(x, T5, h,
    p)`` (``substeps`` RK4 steps over h s) and ``double_contact(x, T5, p)`` (both feet's (F_t, F_n), N), under the
    five torques T5 (N m), as :func:`plant_functions`."""
    rolling = RollingSymbolic(plant)
    p = ca.SX.sym("p_plant", rolling.n_inertia)
    x, T5, h = ca.SX.sym("x", 8), ca.SX.sym("T5", 5), ca.SX.sym("h")
    return {"double_advance": ca.Function("double_advance", [x, T5, h, p],
                                          [domain_rk4(DOUBLE_SUPPORT, rolling, x, T5, h, substeps, p)]),
            "double_contact": ca.Function("double_contact", [x, T5, p],
                                          [DOUBLE_SUPPORT.symbolic_forces(rolling, x, T5, p)])}


def _chunk(period: ca.Function, n: int, name: str, block: ca.Function | None = None) -> ca.Function:
    """``n`` periods in a row, the state carried over; times per period, every other input shared.

    Inputs: x0, z0, t (1 x n), elapsed (1 x n), then ``period``'s constant inputs. Outputs: the
    period outputs side by side (one column per period). With ``block`` (a chunk of :data:`BLOCK` periods of the
    same ``period``, dividing n), the chunk calls the block n / BLOCK times instead of the period n times: the same
    arithmetic, and generated C that the compiler gets through several times faster.
    """
    args = period.mx_in()
    times, elapsed = ca.MX.sym("t", period.size1_in(2), n), ca.MX.sym("elapsed", 1, n)
    step, width = (period, 1) if block is None else (block, BLOCK)
    if n % width:
        raise ValueError(f"a chunk of {n} periods is not made of blocks of {width}")
    state, memory = args[0], args[1]
    columns: list[list] = [[] for _ in range(period.n_out())]
    for k in range(0, n, width):
        out = step(state, memory, times[:, k:k + width], elapsed[:, k:k + width], *args[4:])
        state, memory = out[0][:, -1], out[1][:, -1]
        for j, value in enumerate(out):
            columns[j].append(value)
    return ca.Function(name, [args[0], args[1], times, elapsed, *args[4:]],
                       [ca.horzcat(*c) for c in columns])


@dataclass
class CompiledLoop:
    """The closed loop of one plant, controller model and law, ready to run.

    Attributes:
        functions: ``chunk``, ``reach``, ``tail``, ``advance`` and ``kinematics`` (compiled, or CasADi's virtual
            machine).
        compiled: True if they are compiled C.
        law_values, plant_inertias, model_inertias: the numeric parameter vectors.
        state_size: the law's internal state size.
        sizes: control periods per ``chunk``, ``reach``, ``tail``, ``short`` and ``switching`` call.
    """

    functions: dict[str, Any]
    compiled: bool
    law_values: np.ndarray
    plant_inertias: np.ndarray
    model_inertias: np.ndarray
    state_size: int
    sizes: tuple[int, int, int, int, int] = (CHUNK, REACH, TAIL, SHORT, SWITCHING)


#: The closed loops built in this process, by geometry, law and options (the most recent 32).
_LOOPS: LRUCache[tuple, tuple[dict[str, Any], bool]] = LRUCache(32)
#: The kind of the compiled loops' recipes in the cache index (:func:`kneewalker.walker.native.index_path`).
INDEX_KIND = f"loop{FORMAT}"


def closed_loop(plant: Biped, model: Biped, law, substeps: int, compile: bool = True, friction: bool = False
                ) -> CompiledLoop:
    """The :class:`CompiledLoop` of a plant, a controller model and a law (functions cached per process).

    Args:
        compile: False forces CasADi's virtual machine (no C compiler used).
        friction: with the functions of a foot that can slide (a library of its own).
    """
    # The generated code depends on the geometry, not on the inertias (parameters of the functions).
    key = (body_fingerprint(plant, inertias=False), body_fingerprint(model, inertias=False), law.name,
           law.state_size, tuple((k, np.shape(v)) for k, v in sorted(law.parameters.items())), substeps, compile)
    if friction:  # the frictionless key (and recipe) stays as it was
        key += ("friction",)

    def make() -> tuple[dict[str, Any], bool]:
        law_source = Path(inspect.getfile(law.function)).read_bytes()  # the law's own module
        recipe = hashlib.sha256(repr((FORMAT, key, _SOURCES, law_source)).encode()).hexdigest()[:20]
        cached = native.load_cached(INDEX_KIND, recipe) if compile else None
        if cached is not None:
            return cached, True
        functions = build_functions(plant, model, law, substeps, friction)
        tag = f"{law.name}_{substeps}" + ("_friction" if friction else "")
        compiled = native.compile_functions(functions, tag, recipe, INDEX_KIND, "the closed loop",
                                            salt=str(FORMAT)) if compile else None
        machine = {k: native.MachineFunction(f) for k, f in functions.items()}
        return compiled or machine, compiled is not None

    functions, is_compiled = _LOOPS.get_or_make(key, make)
    _, _, values = _flat_parameters(law)
    return CompiledLoop(functions, is_compiled, values, inertia_vector(plant.model), inertia_vector(model.model),
                        law.state_size)


#: What generates the code: a change to any of these sources makes new recipes (and new libraries).
_SOURCES = hashlib.sha256(b"".join(Path(m.__file__).read_bytes() for m in (
    sys.modules[__name__], sys.modules[SymbolicModel.__module__], sys.modules[RollingSymbolic.__module__],
    sys.modules[type(ROLLING).__module__], sys.modules[SlidingSupport.__module__],
    sys.modules[rk4_step.__module__]))).hexdigest()


