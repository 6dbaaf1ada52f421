"""The gait NLP's pieces: one SX function per kind of segment, knot and boundary condition.

Each piece is a :class:`kneewalker.planning.separable.StageFunctions` of a few variables (relative
coordinates, SI units), differentiated once per walker and reused by every NLP built for it:
every mesh, segment count, step time and step length (:mod:`kneewalker.planning.gait_nlp` maps
them over the instances).

Variables of a knot (``KNOT_SIZE``): q, v, a, T. A Hermite-Simpson midpoint holds a and T; its q
and v come from the segment's cubic Hermite interpolant.
"""

from __future__ import annotations

import hashlib
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from kneewalker.planning.collocation import Method, hermite_simpson_midpoint, segment_defects
from kneewalker.planning.gait import Cost
from kneewalker.planning.human import HumanTargets, Mapping
from kneewalker.planning.separable import StageFunctions
from kneewalker.planning.symbolic_walker import SymbolicWalker
from kneewalker.walker import Biped, coordinates
from kneewalker.walker.coordinates import A_MATRIX, OFFSET
from kneewalker.walker.domains import SEPARATION_SPEED
from kneewalker.walker.fingerprint import body_fingerprint
from kneewalker.walker.virtual_constraints import bezier

if TYPE_CHECKING:
    from kneewalker.planning.gait_nlp import GaitOptions

TORQUE_SCALE = 100.0  # N m
LAGRANGIAN_SCALE = 500.0  # J
RATE_TIME = 0.1  # s, time scale of the torque-rate penalty
#: The fraction of the mean phase rate the phase rate must keep at every knot (a monotonic phase).
MIN_PHASE_RATE = 0.2
#: Absolute links the virtual constraints control: stance thigh, swing thigh, swing shank.
CONTROLLED_LINKS = np.eye(4)[1:]
NQ = 4
KNOT_SIZE = 4 * NQ
MID_SIZE = 2 * NQ
#: Variables of the boundary piece: q, v at the first knot, q, v at the last, v_plus (6) and F (2).
BOUNDARY_SIZE = 4 * NQ + 8
#: A double-support node's "u": the 5 torques (the fifth the trailing foot's ankle) and the trailing foot's force
#: (F_t, F_n), N.
DOUBLE_SUPPORT_NU = 7
DOUBLE_SUPPORT_KNOT_SIZE = 3 * NQ + DOUBLE_SUPPORT_NU
DOUBLE_SUPPORT_MID_SIZE = NQ + DOUBLE_SUPPORT_NU
#: Variables of the two-domain boundary: q, v at the double support's first and last knots and the single
#: support's first and last, v_plus (6) and the strike's impulses on both feet (4).
TWO_DOMAIN_BOUNDARY_SIZE = 8 * NQ + 10


def hip_phase_weights(biped: Biped) -> np.ndarray:
    """c (4,) of the phase ``theta = c . q_abs``: the hip's lead over the stance disc, linearised.

    The hip sits ``R q1 + d sin q1 + l sin q2`` ahead of where the stance disc touched at q1 = 0
    (R foot radius, d disc centre below the knee, l thigh length); its linear part, normalised, is
    a phase that rises through a forward step while the ankle is passive (the stance-shank angle
    alone need not).

    Example:
        >>> from kneewalker.walker import Biped
        >>> hip_phase_weights(Biped.default()).shape  # theta = c . q_abs, the phase of the virtual constraints
        (4,)
    """
    body = biped.body
    shank = biped.foot_radius + body.foot_centre_below_knee
    thigh = body.thigh.length
    return np.array([shank, thigh, 0.0, 0.0]) / (shank + thigh)


#: A stage's bounds: block name -> (lower, upper), each broadcastable to (instances, rows of the block).
Bounds = dict[str, tuple[Any, Any]]


@dataclass(frozen=True)
class BoundsContext:
    """What the bounds of a stage's rows depend on: the problem and its knots' times.

    Attributes:
        options: the problem (:class:`kneewalker.planning.GaitOptions`).
        knot_fractions: (segments + 1,) the knots' times as fractions of the step.
        touchdown_speed: m/s, the least downward speed of the swing foot at a strike into double support.
        min_stance_force: N, the least normal force on the stance foot at a knot.
    """

    options: GaitOptions
    knot_fractions: np.ndarray
    touchdown_speed: float = 0.0
    min_stance_force: float = 0.0


@dataclass(frozen=True)
class GaitStage:
    """One kind of stage of the gait NLP: its rows (in ``functions``, named by block), the bounds of each block,
    and a name. Like crocoddyl's ``ConstraintModelResidual(state, residual, lower, upper)``, the rows and their
    bounds come together: nothing matches them up elsewhere.

    Attributes:
        name: "segment", "knot", "clearance", "boundary", "virtual_constraints" or "zero_dynamics_multiplier".
        functions: the piece: its cost, rows and exact derivatives (shared by every NLP of the body).
        bounds: the bounds of its blocks for a problem.
    """

    name: str
    functions: StageFunctions
    bounds: Callable[[BoundsContext], Bounds]

    def row_bounds(self, context: BoundsContext, instances: int) -> tuple[np.ndarray, np.ndarray]:
        """lbg, ubg of ``instances`` instances of the rows, instance after instance (as the assembly orders them)."""
        names = self.functions.rows
        blocks = self.bounds(context)
        lower = np.empty((instances, len(names)))
        upper = np.empty((instances, len(names)))
        for name in dict.fromkeys(names):
            columns = [i for i, n in enumerate(names) if n == name]
            lo, hi = blocks[name]
            lower[:, columns] = np.broadcast_to(np.asarray(lo, float), (instances, len(columns)))
            upper[:, columns] = np.broadcast_to(np.asarray(hi, float), (instances, len(columns)))
        return lower.ravel(), upper.ravel()


#: The contact rows' bounds: the dynamics hold, the stance foot is pushed, the force inside the friction cone.
_CONTACT_BOUNDS: Bounds = {"collocation + dynamics": (0.0, 0.0), "stance foot pushed": (0.0, np.inf),
                           "friction cone": (0.0, np.inf)}


def _segment_bounds(c: BoundsContext) -> Bounds:
    r = c.options.joint_ranges
    (knee_lo, knee_hi), (hip_lo, hip_hi), f = r.knee_flexion, r.thigh_angle, c.knot_fractions
    return {**_knot_bounds(c),
            "swing foot clearance": (clearance_profile(r.min_clearance, 0.5 * (f[:-1] + f[1:]))[:, None], r.max_lift),
            "joint ranges (midpoints)": ([knee_lo, knee_lo, hip_lo], [knee_hi, knee_hi, hip_hi])}


def _knot_bounds(c: BoundsContext) -> Bounds:
    return {**_CONTACT_BOUNDS, "stance foot pushed": (c.min_stance_force, np.inf)}


def _double_support_knot_bounds(c: BoundsContext) -> Bounds:
    return {**_knot_bounds(c), "trailing foot pushed": (0.0, np.inf)}


def _double_support_segment_bounds(c: BoundsContext) -> Bounds:
    r = c.options.joint_ranges
    (knee_lo, knee_hi), (hip_lo, hip_hi) = r.knee_flexion, r.thigh_angle
    return {**_double_support_knot_bounds(c),
            "joint ranges (midpoints)": ([knee_lo, knee_lo, hip_lo], [knee_hi, knee_hi, hip_hi]),
            "weight passes forward": (0.0, np.inf)}


def _trailing_contact_bounds(c: BoundsContext) -> Bounds:
    return {"trailing foot on the ground": (0.0, 0.0), "trailing foot rolls": (0.0, 0.0)}


def _two_domain_boundary_bounds(c: BoundsContext) -> Bounds:
    return {**_boundary_bounds(c), "lift-off (state continuous)": (0.0, 0.0), "friction cone": (0.0, np.inf),
            "trailing foot held (separation speed squared)": (-np.inf, (0.25 * SEPARATION_SPEED) ** 2),
            "swing foot arrives downward": (-np.inf, -c.touchdown_speed)}


def _clearance_bounds(c: BoundsContext) -> Bounds:
    r = c.options.joint_ranges
    return {"swing foot clearance": (clearance_profile(r.min_clearance, c.knot_fractions[1:-1])[:, None],
                                     r.max_lift)}


def _boundary_bounds(c: BoundsContext) -> Bounds:
    length = c.options.step_length
    return {"impact KKT": (0.0, 0.0), "periodicity": (0.0, 0.0), "impulse pushes": (0.0, np.inf),
            "touchdown on ground": (0.0, 0.0), "step length": (length, length),
            "swing foot leaves upward": (0.0, np.inf), "swing foot arrives downward": (-np.inf, 0.0)}


def _virtual_constraint_bounds(c: BoundsContext) -> Bounds:
    return {"virtual constraints y = 0, dy/dt = 0": (0.0, 0.0), "monotonic phase": (0.0, np.inf)}


def _multiplier_bounds(c: BoundsContext) -> Bounds:
    return {"zero-dynamics multiplier (log)": (-np.inf, math.log(c.options.max_zero_dynamics_multiplier or 1.0))}


#: rad, the deviation from the human curves that costs as much as the torque scale does (the human cost's unit).
HUMAN_SCALE = 0.1
#: N m/kg, the unit of the human cost's moment deviation (about half the class's largest knee moment).
MOMENT_SCALE = 0.1


@dataclass(frozen=True)
class HumanCost:
    """The human-likeness term of a gait cost: the deviation from a class's mean curves, weighted.

    Attributes:
        targets: the class's curves (:func:`kneewalker.planning.human.human_targets`).
        weight: the weight of the mean squared deviation (in :data:`HUMAN_SCALE` units) against the torque cost.
        mapping: how a step maps onto the class's cycle. "phase": the one-domain step is the stance leg's whole
            stance (cycle 0 to foot-off) and the swing leg's swing (foot-off to 1), each squeezed into the step;
            "time": a step is half the cycle, the stance leg's 0 to 50% and the other leg's 50 to 100% (a
            two-domain step, whose double support is the other leg's stance up to its foot-off).
        moment_weight: the weight of the hip and knee extensor moments' mean squared deviation from the class's
            (in :data:`MOMENT_SCALE` units; 0: the angles alone), against the torque cost.
        mass: kg, the walker's, by which its torques are made moments per kg (as
            :func:`kneewalker.planning.human.stride_curves` makes them).
    """

    targets: HumanTargets
    weight: float
    mapping: Mapping = "phase"
    moment_weight: float = 0.0
    mass: float = 1.0

    def _cycle(self, s):
        """The stance and the other leg's cycle fractions at step fraction ``s``."""
        if self.mapping == "phase":
            return self.targets.foot_off * s, self.targets.foot_off + (1.0 - self.targets.foot_off) * s
        return 0.5 * s, 0.5 + 0.5 * s

    def deviation(self, q, s):
        """Mean squared deviation (in HUMAN_SCALE units) of the stance and swing legs' thigh angles and knee
        flexions (relative q) from the class's mean curves at step fraction ``s``."""
        targets = self.targets
        q_abs = ca.DM(A_MATRIX) @ q + ca.DM(OFFSET)
        walker = coordinates.leg_angles(q_abs)
        wanted = tuple(HumanTargets.value(curve, c, ca.cos, ca.sin)
                       for c in self._cycle(s) for curve in (targets.thigh, targets.knee))
        return sum((a - b) ** 2 for a, b in zip(walker, wanted, strict=True)) / (4 * HUMAN_SCALE**2)

    def moment_deviation(self, u, s):
        """Mean squared deviation (in MOMENT_SCALE units) of both legs' hip and knee extensor moments from the
        class's mean curves at step fraction ``s``, the torques ``u`` (ankle, stance knee, hip, swing knee, N m;
        a fifth, the trailing ankle's, is not compared): on the stance leg -T_hip and +T_stance_knee, on the other
        +T_hip and -T_swing_knee, per kg."""
        targets = self.targets
        walker = (-u[2] / self.mass, u[1] / self.mass, u[2] / self.mass, -u[3] / self.mass)
        wanted = tuple(HumanTargets.value(curve, c, ca.cos, ca.sin)
                       for c in self._cycle(s) for curve in (targets.hip_moment, targets.knee_moment))
        return sum((a - b) ** 2 for a, b in zip(walker, wanted, strict=True)) / (4 * MOMENT_SCALE**2)

    def _term(self, q, u, s):
        return self.weight * self.deviation(q, s) + self.moment_weight * self.moment_deviation(u, s)

    def over_segment(self, hs: bool, start, fraction, knots: tuple, middle: tuple | None = None):
        """The weighted deviation's share of a segment from step fraction ``start``, ``fraction`` wide (Simpson's
        rule on Hermite-Simpson's knots and midpoint, as the torque cost; the trapezoid rule otherwise). ``knots``:
        the segment's ends as ((q0, u0), (q1, u1)); ``middle``: its midpoint's (qm, um)."""
        (q0, u0), (q1, u1) = knots
        end = start + fraction
        if self.moment_weight == 0.0:  # the angles alone, the expression as it was (gaits unchanged bit for bit)
            if hs:
                dm = self.deviation(middle[0], start + fraction / 2)
                return self.weight * fraction / 6.0 * (self.deviation(q0, start) + 4 * dm + self.deviation(q1, end))
            return self.weight * fraction / 2.0 * (self.deviation(q0, start) + self.deviation(q1, end))
        if hs:
            qm, um = middle
            return fraction / 6.0 * (self._term(q0, u0, start) + 4 * self._term(qm, um, start + fraction / 2)
                                     + self._term(q1, u1, end))
        return fraction / 2.0 * (self._term(q0, u0, start) + self._term(q1, u1, end))


def _split(z):
    return z[0:NQ], z[NQ:2 * NQ], z[2 * NQ:3 * NQ], z[3 * NQ:4 * NQ]


def _split_double_support(z):
    """q, v, a, the 5 torques and the trailing foot's force of a double-support knot."""
    return z[0:NQ], z[NQ:2 * NQ], z[2 * NQ:3 * NQ], z[3 * NQ:3 * NQ + 5], z[3 * NQ + 5:3 * NQ + 7]


class GaitStages:
    """The pieces of the gait NLPs of one walker, each built (and differentiated) on first use.

    Attributes:
        symbolic: the walker's symbolic twin the pieces are built from.
        fingerprint: the body's :func:`~kneewalker.walker.fingerprint.body_fingerprint` (every walker with it
            has these pieces).
    """

    def __init__(self, symbolic: SymbolicWalker):
        self.symbolic = symbolic
        self.fingerprint = body_fingerprint(symbolic.biped)
        self._built: dict[tuple, StageFunctions] = {}

    def _get(self, key: tuple, build) -> StageFunctions:
        if key not in self._built:
            recipe = hashlib.sha256(repr((self.fingerprint, _SOURCES, ca.__version__, key)).encode()).hexdigest()
            self._built[key] = replace(build(), recipe=recipe[:20])
        return self._built[key]

    def _contact_rows(self, r, friction: float | None) -> list[tuple[str, ca.SX]]:
        """Dynamics residual (r[:4]) and the contact force's rows (r[4] tangential, r[5] normal)."""
        rows = [("collocation + dynamics", r[:NQ]), ("stance foot pushed", r[5])]
        if friction is not None:
            rows.append(("friction cone", ca.vertcat(friction * r[5] - r[4], friction * r[5] + r[4])))
        return rows

    def segment(self, method: Method, cost: Cost, torque_weight: float, smoothness_weight: float,
                friction: float | None, human: HumanCost | None = None) -> GaitStage:
        """One collocation segment: its defects, and for Hermite-Simpson its midpoint's dynamics,
        contact force, clearance and joint ranges; its share of the cost.

        Variables: first knot, last knot (and the midpoint's a, T). Parameters: the segment's width as a
        fraction of the step, the step time (s), 1 / (number of segments), and with the human cost the segment's
        start as a fraction of the step. ``human``: the human-likeness term of the cost, if any.
        """
        key = ("segment", method, cost, torque_weight, smoothness_weight, friction,
               human)
        functions = self._get(key, lambda: self._segment(method, cost, torque_weight, smoothness_weight, friction,
                                                         human))
        return GaitStage("segment", functions, _segment_bounds)

    def _segment(self, method, cost, torque_weight, smoothness_weight, friction, human=None) -> StageFunctions:
        sw = self.symbolic
        hs = method == "hermite-simpson"
        w = ca.SX.sym("w", 2 * KNOT_SIZE + (MID_SIZE if hs else 0))
        p = ca.SX.sym("p", 3 if human is None else 4)
        fraction, step_time, per_segment = p[0], p[1], p[2]
        q0, v0, a0, u0 = _split(w[:KNOT_SIZE])
        q1, v1, a1, u1 = _split(w[KNOT_SIZE:2 * KNOT_SIZE])
        h = step_time * fraction
        scale = TORQUE_SCALE**2
        rate_weight = smoothness_weight * (RATE_TIME / step_time) ** 2 * per_segment / scale

        def lagrangian_sq(q, v):
            kinetic, potential = sw.energy(q, v)
            return ((kinetic - potential) / LAGRANGIAN_SCALE) ** 2

        if hs:
            am, um = w[2 * KNOT_SIZE:2 * KNOT_SIZE + NQ], w[2 * KNOT_SIZE + NQ:]
            qm, vm = hermite_simpson_midpoint(q0, v0, a0, q1, v1, a1, h)
            dq, dv = segment_defects(method, q0, v0, a0, q1, v1, a1, h, vm, am)
            r = sw.stance_node(qm, vm, am, um)
            contact = self._contact_rows(r, friction)
            rows = [("collocation + dynamics", ca.vertcat(dq, dv, r[:NQ])), *contact[1:],
                    ("swing foot clearance", sw.swing_foot(qm)[1]),
                    ("joint ranges (midpoints)", ca.vertcat(-qm[1], qm[3], qm[2]))]
            # Integrals over the step divided by the step time: Simpson's rule in fractions of the step.
            torque = fraction / 6.0 * (ca.sumsqr(u0) + 4 * ca.sumsqr(um) + ca.sumsqr(u1)) / scale
            lagrangian = fraction / 6.0 * (lagrangian_sq(q0, v0) + 4 * lagrangian_sq(qm, vm) + lagrangian_sq(q1, v1))
            rates = (ca.sumsqr(um - u0) + ca.sumsqr(u1 - um)) / (fraction / 2.0) ** 2
        else:
            dq, dv = segment_defects(method, q0, v0, a0, q1, v1, a1, h)
            rows = [("collocation + dynamics", ca.vertcat(dq, dv))]
            torque = fraction / 2.0 * (ca.sumsqr(u0) + ca.sumsqr(u1)) / scale
            lagrangian = fraction / 2.0 * (lagrangian_sq(q0, v0) + lagrangian_sq(q1, v1))
            rates = ca.sumsqr(u1 - u0) / fraction**2
        # Torque-rate penalty: without it the optimum hides impulsive motions in the last segments,
        # which no 10th-order polynomial can follow.
        objective = lagrangian + torque_weight * torque if cost == "lagrangian" else torque
        if human is not None:
            objective = objective + human.over_segment(hs, p[3], fraction, ((q0, u0), (q1, u1)),
                                                       (qm, um) if hs else None)
        return StageFunctions.of("segment", w, p, objective + rate_weight * rates, rows)

    def knot(self, friction: float | None) -> GaitStage:
        """A knot's rolling dynamics residual and contact force. Variables: the knot."""
        def build():
            w = ca.SX.sym("w", KNOT_SIZE)
            r = self.symbolic.stance_node(*_split(w))
            return StageFunctions.of("knot", w, ca.SX.sym("p", 0), 0, self._contact_rows(r, friction))
        return GaitStage("knot", self._get(("knot", friction), build), _knot_bounds)

    def clearance(self) -> GaitStage:
        """The swing foot's lowest point above ground. Variables: a knot's q."""
        def build():
            q = ca.SX.sym("q", NQ)
            return StageFunctions.of("clearance", q, ca.SX.sym("p", 0), 0,
                                     [("swing foot clearance", self.symbolic.swing_foot(q)[1])])
        return GaitStage("clearance", self._get(("clearance",), build), _clearance_bounds)

    def boundary(self) -> GaitStage:
        """Periodicity through the impact and relabeling, and the touchdown conditions.

        Variables: q, v at the first knot, q, v at the last, the post-impact floating velocity (6) and the
        heel-strike impulse F (2).
        """
        def build():
            sw = self.symbolic
            w = ca.SX.sym("w", BOUNDARY_SIZE)
            q0, v0, qN, vN = w[0:4], w[4:8], w[8:12], w[12:16]
            v_plus, F = w[16:22], w[22:24]
            q_re, v_re = sw.relabel(qN, v_plus)
            foot = sw.swing_foot(qN)
            rows = [("impact KKT", sw.impact_residual(qN, vN, v_plus, F)),
                    ("periodicity", ca.vertcat(q0 - q_re, v0 - v_re)),
                    ("impulse pushes", F[1]),
                    ("touchdown on ground", foot[1]),
                    ("step length", foot[0] - sw.stance_foot_x(qN)),
                    ("swing foot leaves upward", sw.swing_foot_velocity(q0, v0)[1]),
                    ("swing foot arrives downward", sw.swing_foot_velocity(qN, vN)[1])]
            return StageFunctions.of("boundary", w, ca.SX.sym("p", 0), 0, rows)
        return GaitStage("boundary", self._get(("boundary",), build), _boundary_bounds)

    # ------------------------------------------------------------------ two domains: double, then single support
    def _double_support_rows(self, q, v, a, u, lam, friction: float | None) -> list[tuple[str, ca.SX]]:
        """Both feet rolling: the dynamics and the trailing foot's rolling (acceleration level), both feet pushed,
        both inside the cone."""
        r = self.symbolic.double_support_node(q, v, a, u, lam)
        rows = [("collocation + dynamics", r[:6]), ("stance foot pushed", r[7]), ("trailing foot pushed", lam[1])]
        if friction is not None:
            rows.append(("friction cone", ca.vertcat(friction * r[7] - r[6], friction * r[7] + r[6],
                                                     friction * lam[1] - lam[0], friction * lam[1] + lam[0])))
        return rows

    def double_support_segment(self, method: Method, smoothness_weight: float, friction: float | None,
                               human: HumanCost | None = None) -> GaitStage:
        """One collocation segment of double support: its defects, its midpoint's rows (Hermite-Simpson), the weight
        passing forward (the trailing foot's normal force never rises, node to node, as in a person's double
        support: without it the torque-optimal step rides on the trailing foot and hands the weight over in a
        few milliseconds before lift-off) and its share of the cost (the torque cost of all 5 torques, and the
        human-likeness term if any).

        Variables: first knot, last knot (q, v, a, 5 torques, trailing force), and the midpoint's (a, torques,
        force). Parameters as :meth:`segment`'s: the width as a fraction of the step, the step time (s), the
        torque-rate penalty's weight of the segment (its width), and with ``human`` its start (step fraction).
        """
        key = ("double support segment", method, smoothness_weight, friction, human)
        functions = self._get(key, lambda: self._double_support_segment(method, smoothness_weight, friction, human))
        return GaitStage("double_support_segment", functions, _double_support_segment_bounds)

    def _double_support_segment(self, method, smoothness_weight, friction, human) -> StageFunctions:
        hs = method == "hermite-simpson"
        K = DOUBLE_SUPPORT_KNOT_SIZE
        w = ca.SX.sym("w", 2 * K + (DOUBLE_SUPPORT_MID_SIZE if hs else 0))
        p = ca.SX.sym("p", 3 if human is None else 4)
        fraction, step_time, per_segment = p[0], p[1], p[2]
        q0, v0, a0, u0, f0 = _split_double_support(w[:K])
        q1, v1, a1, u1, f1 = _split_double_support(w[K:2 * K])
        h = step_time * fraction
        scale = TORQUE_SCALE**2
        rate_weight = smoothness_weight * (RATE_TIME / step_time) ** 2 * per_segment / scale
        if hs:
            am, um, fm = w[2 * K:2 * K + NQ], w[2 * K + NQ:2 * K + NQ + 5], w[2 * K + NQ + 5:]
            qm, vm = hermite_simpson_midpoint(q0, v0, a0, q1, v1, a1, h)
            dq, dv = segment_defects(method, q0, v0, a0, q1, v1, a1, h, vm, am)
            mid = self._double_support_rows(qm, vm, am, um, fm, friction)
            rows = [("collocation + dynamics", ca.vertcat(dq, dv, mid[0][1])), *mid[1:],
                    ("joint ranges (midpoints)", ca.vertcat(-qm[1], qm[3], qm[2])),
                    ("weight passes forward", ca.vertcat(f0[1] - fm[1], fm[1] - f1[1]))]
            torque = fraction / 6.0 * (ca.sumsqr(u0) + 4 * ca.sumsqr(um) + ca.sumsqr(u1)) / scale
            rates = (ca.sumsqr(um - u0) + ca.sumsqr(u1 - um)) / (fraction / 2.0) ** 2
        else:
            dq, dv = segment_defects(method, q0, v0, a0, q1, v1, a1, h)
            rows = [("collocation + dynamics", ca.vertcat(dq, dv)), ("weight passes forward", f0[1] - f1[1])]
            torque = fraction / 2.0 * (ca.sumsqr(u0) + ca.sumsqr(u1)) / scale
            rates = ca.sumsqr(u1 - u0) / fraction**2
        objective = torque + rate_weight * rates
        if human is not None:
            objective = objective + human.over_segment(hs, p[3], fraction, ((q0, u0), (q1, u1)),
                                                       (qm, um) if hs else None)
        return StageFunctions.of("double_support_segment", w, p, objective, rows)

    def with_free_width(self, stage: GaitStage) -> GaitStage:
        """A segment piece (:meth:`segment`, :meth:`double_support_segment`) whose width is a variable: the domains'
        durations free.

        The width, as a fraction of the step, is affine in one more variable, the double-support share ``F`` of the
        step (the piece's last variable): ``width = a + b F``, and with the human cost the start ``c + d F``.
        Parameters: ``(a, b, step time s)``, then ``(c, d)`` with the human cost. The width also weighs the
        segment's torque-rate penalty, as the two-domain step's fixed widths do. The piece's own cost and rows,
        differentiated with ``F`` in them.
        """
        inner = stage.functions
        key = ("free width", inner.recipe)

        def build() -> StageFunctions:
            w = ca.SX.sym("w", inner.n_variables + 1)
            human = inner.n_parameters == 4
            p = ca.SX.sym("p", 5 if human else 3)
            share = w[-1]
            width = p[0] + p[1] * share
            fixed = [width, p[2], width] + ([p[3] + p[4] * share] if human else [])
            cost, g = inner.value(w[:-1], ca.vertcat(*fixed))
            rows, start = [], 0
            for name in dict.fromkeys(inner.rows):  # a piece's blocks are contiguous, in order
                count = inner.rows.count(name)
                rows.append((name, g[start:start + count]))
                start += count
            built = StageFunctions.of(f"{inner.value.name()}_free", w, p, cost, rows)
            if built.rows != inner.rows:
                raise RuntimeError(f"{inner.value.name()}: its row blocks are not contiguous")
            return built

        return GaitStage(stage.name, self._get(key, build), stage.bounds)

    def double_support_knot(self, friction: float | None) -> GaitStage:
        """A double-support knot's dynamics, the trailing foot's rolling and both feet's forces. Variables: the
        knot."""
        def build():
            w = ca.SX.sym("w", DOUBLE_SUPPORT_KNOT_SIZE)
            return StageFunctions.of("double_support_knot", w, ca.SX.sym("p", 0), 0,
                                     self._double_support_rows(*_split_double_support(w), friction))
        return GaitStage("double_support_knot", self._get(("double support knot", friction), build),
                         _double_support_knot_bounds)

    def trailing_contact(self) -> GaitStage:
        """The trailing foot on the ground and rolling, at the position and velocity levels (the acceleration
        level is in the dynamics rows: alone it would let the discretization drift the foot off the ground).
        Variables: a double-support knot's q, v (every knot but the first, where the strike puts it so)."""
        def build():
            w = ca.SX.sym("w", 2 * NQ)
            q, v = w[:NQ], w[NQ:]
            J, _ = self.symbolic.rolling.swing_rolling_terms(q, v)
            rows = [("trailing foot on the ground", self.symbolic.swing_foot(q)[1]), ("trailing foot rolls", J @ v)]
            return StageFunctions.of("trailing_contact", w, ca.SX.sym("p", 0), 0, rows)
        return GaitStage("trailing_contact", self._get(("trailing contact",), build), _trailing_contact_bounds)

    def two_domain_boundary(self, friction: float | None = None) -> GaitStage:
        """The two-domain step's switches: the strike into double support (the KKT holding both feet, both
        impulses inside the friction cone if there is one) and the relabeling into the double support's start; the
        lift-off, where the state carries over into single support; the touchdown conditions.

        Variables: q, v at the double support's first and last knots, at the single support's first and last,
        the post-impact floating velocity (6) and the impulses (4: the new stance foot's, then the trailing one's).
        """
        def build():
            sw = self.symbolic
            w = ca.SX.sym("w", TWO_DOMAIN_BOUNDARY_SIZE)
            d0q, d0v, dNq, dNv, s0q, s0v, sNq, sNv = (w[NQ * k:NQ * (k + 1)] for k in range(8))
            v_plus, F = w[8 * NQ:8 * NQ + 6], w[8 * NQ + 6:]
            q_re, v_re = sw.relabel(sNq, v_plus)
            foot = sw.swing_foot(sNq)
            separation = sw.single_strike_separation(sNq, sNv)
            rows = [("impact KKT", sw.double_impact_residual(sNq, sNv, v_plus, F)),
                    ("periodicity", ca.vertcat(d0q - q_re, d0v - v_re)),
                    ("lift-off (state continuous)", ca.vertcat(s0q - dNq, s0v - dNv)),
                    ("impulse pushes", F[1]),
                    ("trailing foot held (separation speed squared)", ca.dot(separation, separation)),
                    ("touchdown on ground", foot[1]),
                    ("step length", foot[0] - sw.stance_foot_x(sNq)),
                    ("swing foot arrives downward", sw.swing_foot_velocity(sNq, sNv)[1])]
            if friction is not None:
                rows.append(("friction cone", ca.vertcat(friction * F[1] - F[0], friction * F[1] + F[0])))
            return StageFunctions.of("two_domain_boundary", w, ca.SX.sym("p", 0), 0, rows)
        return GaitStage("two_domain_boundary", self._get(("two domain boundary", friction), build),
                         _two_domain_boundary_bounds)

    def virtual_constraints(self, degree: int, weights: np.ndarray) -> GaitStage:
        """y = 0, dy/dt = 0 and a monotonic phase at one knot.

        Variables: the knot's q, v, the Bézier coefficients (3 (degree + 1), column-major), q at the first
        and at the last knot (which fix the phase's range). Parameter: the step time (s).
        """
        def build():
            n_alpha = 3 * (degree + 1)
            w = ca.SX.sym("w", 2 * NQ + n_alpha + 2 * NQ)
            q, v, alpha = w[0:NQ], w[NQ:2 * NQ], w[2 * NQ:2 * NQ + n_alpha]
            q_first, q_last = w[2 * NQ + n_alpha:3 * NQ + n_alpha], w[3 * NQ + n_alpha:]
            step_time = ca.SX.sym("step_time")
            s, s_dot, h, dh, _ = _phase(q, v, alpha, q_first, q_last, weights, degree)
            A, offset, H = ca.DM(A_MATRIX), ca.DM(OFFSET), ca.DM(CONTROLLED_LINKS)
            outputs = ca.vertcat(H @ (A @ q + offset) - h, H @ (A @ v) - dh * s_dot)
            rows = [("virtual constraints y = 0, dy/dt = 0", outputs),
                    ("monotonic phase", s_dot * step_time - MIN_PHASE_RATE)]
            return StageFunctions.of("virtual_constraints", w, step_time, 0, rows)
        return GaitStage("virtual_constraints", self._get(("virtual constraints", degree, tuple(weights)), build),
                         _virtual_constraint_bounds)

    def zero_dynamics_multiplier(self, degree: int, weights: np.ndarray, knots: int) -> GaitStage:
        """The log of the zero dynamics' restricted Poincaré multiplier, estimated over the knots.

        ``2 log(s_dot_0 / s_dot_N) - integral of 2 k / m ds`` (:mod:`kneewalker.control.zero_dynamics`):
        ``m`` and ``k`` come from the ankle row of the rolling inverse dynamics (relative coordinates, whose
        generalized forces are the joint torques) along the manifold's tangent ``dq/ds`` and curvature
        ``d2q/ds2`` at each knot; the integral is the trapezoid rule over the knots' phases.

        Variables: q at every knot (knot after knot), v at the first and the last knot, the coefficients.
        """
        def build():
            sw = self.symbolic
            n_alpha = 3 * (degree + 1)
            w = ca.SX.sym("w", NQ * knots + 2 * NQ + n_alpha)
            qs = [w[NQ * j:NQ * (j + 1)] for j in range(knots)]
            v_first, v_last = w[NQ * knots:NQ * knots + NQ], w[NQ * knots + NQ:NQ * knots + 2 * NQ]
            alpha = w[NQ * knots + 2 * NQ:]
            # The manifold's tangent and curvature in s, relative coordinates: q_abs = Q^-1 (theta, h(s)).
            Q_inv = ca.DM(np.linalg.inv(np.vstack((weights, CONTROLLED_LINKS))))
            A_inv = ca.DM(np.linalg.inv(A_MATRIX))
            zero = ca.SX.zeros(NQ)
            phases, ratios, rates = [], [], []
            for j, q in enumerate(qs):
                v = v_first if j == 0 else v_last
                s, s_dot, _, dh, ddh = _phase(q, v, alpha, qs[0], qs[-1], weights, degree)
                span = _span(qs[0], qs[-1], weights)
                dq = A_inv @ Q_inv @ ca.vertcat(span, dh)
                ddq = A_inv @ Q_inv @ ca.vertcat(0.0, ddh)
                gravity = sw.inverse_dynamics(q, zero, zero)[0]
                m = sw.inverse_dynamics(q, zero, dq)[0] - gravity
                k = sw.inverse_dynamics(q, dq, ddq)[0] - gravity
                phases.append(s)
                ratios.append(2.0 * k / m)
                rates.append(s_dot)
            integral = sum(0.5 * (phases[j + 1] - phases[j]) * (ratios[j] + ratios[j + 1]) for j in range(knots - 1))
            row = 2.0 * ca.log(rates[0] / rates[-1]) - integral
            return StageFunctions.of("zero_dynamics_multiplier", w, ca.SX.sym("p", 0), 0,
                                     [("zero-dynamics multiplier (log)", row)])
        functions = self._get(("zero-dynamics multiplier", degree, tuple(weights), knots), build)
        return GaitStage("zero_dynamics_multiplier", functions, _multiplier_bounds)


#: The code that builds the pieces: a change to any of these makes new recipes.
_SOURCES = hashlib.sha256(b"".join(Path(sys.modules[name].__file__).read_bytes() for name in (
    __name__, "kneewalker.planning.separable", "kneewalker.planning.symbolic_walker",
    "kneewalker.planning.collocation", "kneewalker.walker.symbolic", "kneewalker.walker.rolling",
    "kneewalker.walker.coordinates",
    "kneewalker.walker.virtual_constraints"))).hexdigest()


def _span(q_first, q_last, weights: np.ndarray):
    c, A = ca.DM(weights).T, ca.DM(A_MATRIX)
    return c @ (A @ q_last) - c @ (A @ q_first)


def _phase(q, v, alpha, q_first, q_last, weights: np.ndarray, degree: int):
    """Phase s, its rate (1/s) and the Bézier outputs h, dh/ds, d2h/ds2 at (q, v) (relative coordinates)."""
    c, A, offset = ca.DM(weights).T, ca.DM(A_MATRIX), ca.DM(OFFSET)
    theta0 = c @ (A @ q_first + offset)
    span = _span(q_first, q_last, weights)
    s = (c @ (A @ q + offset) - theta0) / span
    h, dh, ddh = bezier(ca.reshape(alpha, 3, degree + 1), s)
    return s, (c @ (A @ v)) / span, h, dh, ddh


def clearance_profile(min_clearance: float, fractions: np.ndarray) -> np.ndarray:
    """m, the swing foot's required clearance at the given fractions of the step."""
    return min_clearance * np.sin(math.pi * np.asarray(fractions, dtype=float))
