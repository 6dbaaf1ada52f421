"""Direct collocation of a second-order system on a fixed-duration grid (uniform or a given mesh).

The system is given implicitly, ``residual(q, v, a, u) = 0`` (for a robot:
inverse dynamics minus actuation), so the transcription needs no mass-matrix
inverse. Decision variables: q, v, a, u at every knot and, for
Hermite-Simpson, a and u at every segment midpoint (the midpoint state comes
from the cubic Hermite interpolant). Defects:

* ``"hermite-simpson"`` (compressed form)::

    q_m = (q_k + q_k1)/2 + h/8 (v_k - v_k1),   v_m = (v_k + v_k1)/2 + h/8 (a_k - a_k1)
    q_k1 - q_k = h/6 (v_k + 4 v_m + v_k1),    v_k1 - v_k = h/6 (a_k + 4 a_m + a_k1)

* ``"trapezoid"``::

    q_k1 - q_k = h/2 (v_k + v_k1),            v_k1 - v_k = h/2 (a_k + a_k1)

Two front ends share these equations: :func:`transcribe` builds them as MX expressions per node (the
examples' pendulum swing-up uses it), and :class:`CollocationLayout` places the variables for an NLP
assembled from per-segment pieces (:mod:`kneewalker.planning.separable`; the walker's gait).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, get_args

import casadi as ca
import numpy as np

from kneewalker.walker import validate
from kneewalker.walker.errors import InvalidArgumentError

#: Collocation methods.
Method = Literal["hermite-simpson", "trapezoid"]
#: The transcription methods, as a tuple (see :data:`Method`).
METHODS: tuple[str, ...] = get_args(Method)


def hermite_simpson_midpoint(q0, v0, a0, q1, v1, a1, h):
    """Midpoint state (q_m, v_m) of the cubic Hermite interpolant of a segment of length h.

    Works on CasADi expressions and numpy arrays alike.
    """
    return 0.5 * (q0 + q1) + h / 8.0 * (v0 - v1), 0.5 * (v0 + v1) + h / 8.0 * (a0 - a1)


def segment_defects(method: Method, q0, v0, a0, q1, v1, a1, h, vm=None, am=None) -> tuple:
    """(q defect, v defect) of one segment; Hermite-Simpson needs the midpoint v_m and a_m.

    Works on CasADi expressions and numpy arrays alike.
    """
    if method == "hermite-simpson":
        return q1 - q0 - h / 6.0 * (v0 + 4 * vm + v1), v1 - v0 - h / 6.0 * (a0 + 4 * am + a1)
    return q1 - q0 - h / 2.0 * (v0 + v1), v1 - v0 - h / 2.0 * (a0 + a1)


@dataclass
class Collocation:
    """The decision variables and defect constraints of one transcription.

    Attributes:
        method: "hermite-simpson" or "trapezoid".
        segments: number of uniform segments N.
        duration: s, fixed final time.
        nq, nu: sizes of q (= v = a) and u.
        x: all decision variables (SX column).
        times: node times (s), knots and (HS) midpoints in time order.
        q, v, a, u: SX expressions at each node, in the order of ``times``.
        knot: indices into the node lists of the knots (0 .. N).
        defects: SX column of the defect and dynamics-residual equalities.
        outputs: per node, the residual function's entries past the first nq (often empty).
        slices: where each variable kind sits in ``x``: name -> (start, stop, stride info).

    Example:
        >>> import casadi as ca
        >>> q, v, a, u = (ca.SX.sym(n) for n in "qvau")
        >>> c = transcribe(1, 1, 2, 1.0, "trapezoid", ca.Function("residual", [q, v, a, u], [a - u]))
        >>> c.method, c.segments, c.times.tolist()  # a trapezoid has no midpoints
        ('trapezoid', 2, [0.0, 0.5, 1.0])
    """

    method: Method
    segments: int
    duration: float
    nq: int
    nu: int
    x: ca.SX
    times: np.ndarray
    q: list
    v: list
    a: list
    u: list
    knot: list[int]
    defects: ca.SX
    index: dict[str, np.ndarray] = field(default_factory=dict)
    duration_expr: object = None
    outputs: list = field(default_factory=list)
    mesh: np.ndarray | None = None
    mesh_expr: object = None
    widths: list = field(default_factory=list)

    def quadrature(self, values: list) -> ca.SX:
        """Integral over the duration of a scalar given at every node (Simpson or trapezoid)."""
        total = 0
        if self.method == "hermite-simpson":
            for k, h in enumerate(self.widths):
                i = 2 * k
                total += h / 6.0 * (values[i] + 4 * values[i + 1] + values[i + 2])
        else:
            for k, h in enumerate(self.widths):
                total += h / 2.0 * (values[k] + values[k + 1])
        return total

    def unpack(self, x_value: np.ndarray) -> dict[str, np.ndarray]:
        """Numeric node values of a solution vector: t (n,), q, v, a (n, nq), u (n, nu)."""
        inputs, values = [self.x], [x_value]
        if self.duration_expr is not None:
            inputs.append(self.duration_expr)
            values.append(self.duration)
        if self.mesh_expr is not None:
            inputs.append(self.mesh_expr)
            values.append(self.mesh)
        f = ca.Function("unpack", inputs, [ca.horzcat(*self.q).T, ca.horzcat(*self.v).T,
                                           ca.horzcat(*self.a).T, ca.horzcat(*self.u).T])
        q, v, a, u = (np.array(m) for m in f(*values))
        return {"t": self.times.copy(), "q": q, "v": v, "a": a, "u": u}

    def pack(self, t: np.ndarray, q: np.ndarray, v: np.ndarray, a: np.ndarray, u: np.ndarray) -> np.ndarray:
        """A decision vector from node-sampled arrays (the inverse of :meth:`unpack` on the variables)."""
        out = np.zeros(self.x.shape[0])
        for name, arr in (("q", q), ("v", v), ("a", a), ("u", u)):
            for node, rows in enumerate(self.index[name]):
                if rows is not None:
                    out[rows] = arr[node]
        return out


@dataclass(frozen=True)
class CollocationLayout:
    """Where a stage-built collocation (:mod:`kneewalker.planning.separable`) keeps its variables.

    Knot k holds (q, v, a, u) in ``knot_size`` consecutive entries of x, knot after knot from
    ``start``; then, for Hermite-Simpson, each segment's midpoint holds (a, u): its q and v follow
    from the cubic Hermite interpolant of the segment's knots (:func:`hermite_simpson_midpoint`).
    Nodes are the knots and midpoints in time order.
    """

    method: Method
    segments: int
    nq: int
    nu: int
    start: int = 0

    @property
    def knot_size(self) -> int:
        """Variables per knot: q, v, a (nq each) and the torques (nu)."""
        return 3 * self.nq + self.nu

    @property
    def mid_size(self) -> int:
        """Variables per segment midpoint (Hermite-Simpson: q and the torques; 0 otherwise)."""
        return self.nq + self.nu if self.method == "hermite-simpson" else 0

    @property
    def n_variables(self) -> int:
        """Length of the decision vector."""
        return self.knot_size * (self.segments + 1) + self.mid_size * self.segments

    @property
    def n_nodes(self) -> int:
        """Nodes of the grid: knots and, for Hermite-Simpson, the midpoints between them."""
        return 2 * self.segments + 1 if self.method == "hermite-simpson" else self.segments + 1

    @property
    def knot_nodes(self) -> list[int]:
        """Node indices of the knots."""
        return list(range(0, self.n_nodes, 2 if self.method == "hermite-simpson" else 1))

    def knots(self) -> np.ndarray:
        """(knot_size, N + 1) indices into x: column k is knot k's (q, v, a, u)."""
        return self.start + np.arange(self.knot_size * (self.segments + 1)).reshape(-1, self.knot_size).T

    def mids(self) -> np.ndarray:
        """(mid_size, N) indices into x: column k is segment k's midpoint (a, u)."""
        first = self.start + self.knot_size * (self.segments + 1)
        return first + np.arange(self.mid_size * self.segments).reshape(self.segments, self.mid_size).T

    def segment_variables(self) -> np.ndarray:
        """(2 knot_size + mid_size, N) indices: segment k's first knot, last knot and midpoint."""
        knots = self.knots()
        return np.vstack([knots[:, :-1], knots[:, 1:], self.mids()])

    def rows(self, name: str) -> list[np.ndarray]:
        """Indices into x of q, v, a or u at every node that holds it as a variable (knots; a, u also at midpoints)."""
        part = {"q": 0, "v": 1, "a": 2, "u": 3}[name]
        lo = part * self.nq
        hi = lo + (self.nu if name == "u" else self.nq)
        out = [column[lo:hi] for column in self.knots().T]
        if self.mid_size and name in ("a", "u"):
            lo, hi = (0, self.nq) if name == "a" else (self.nq, self.nq + self.nu)
            out += [column[lo:hi] for column in self.mids().T]
        return out

    def pack(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, u: np.ndarray) -> np.ndarray:
        """This layout's slice of x from node-sampled arrays (the inverse of :meth:`unpack`)."""
        knots = slice(0, self.n_nodes, 2 if self.mid_size else 1)
        out = [np.hstack([q[knots], v[knots], a[knots], u[knots]]).ravel()]
        if self.mid_size:
            out.append(np.hstack([a[1::2], u[1::2]]).ravel())
        return np.concatenate(out)

    def unpack(self, x: np.ndarray, mesh: np.ndarray, duration: float) -> dict[str, np.ndarray]:
        """Node values of a solution: t (s, n), q, v, a (n, nq), u (n, nu); ``mesh`` as fractions of ``duration``."""
        nq, n_knots = self.nq, self.segments + 1
        values = np.asarray(x, dtype=float)[self.start:self.start + self.n_variables]
        Z = values[: self.knot_size * n_knots].reshape(n_knots, self.knot_size)
        q, v, a, u = Z[:, :nq], Z[:, nq:2 * nq], Z[:, 2 * nq:3 * nq], Z[:, 3 * nq:]
        times = node_times(np.asarray(mesh, dtype=float), duration, self.method)
        if not self.mid_size:
            return {"t": times, "q": q.copy(), "v": v.copy(), "a": a.copy(), "u": u.copy()}
        M = values[self.knot_size * n_knots:].reshape(self.segments, self.mid_size)
        h = duration * np.asarray(mesh, dtype=float)[:, None]
        qm, vm = hermite_simpson_midpoint(q[:-1], v[:-1], a[:-1], q[1:], v[1:], a[1:], h)

        def interleave(knot_values: np.ndarray, mid_values: np.ndarray) -> np.ndarray:
            out = np.empty((self.n_nodes, knot_values.shape[1]))
            out[0::2], out[1::2] = knot_values, mid_values
            return out

        return {"t": times, "q": interleave(q, qm), "v": interleave(v, vm), "a": interleave(a, M[:, :nq]),
                "u": interleave(u, M[:, nq:])}


def node_times(mesh: np.ndarray, duration: float, method: Method) -> np.ndarray:
    """Node times (s) of a mesh (segment widths as fractions of the duration): knots, and HS midpoints between."""
    knots = duration * np.concatenate(([0.0], np.cumsum(mesh)))
    knots[-1] = duration
    if method != "hermite-simpson":
        return knots
    out = np.empty(2 * len(mesh) + 1)
    out[0::2] = knots
    out[1::2] = 0.5 * (knots[:-1] + knots[1:])
    return out


def uniform_mesh(segments: int) -> np.ndarray:
    """Equal segment widths, as fractions of the duration."""
    return np.full(segments, 1.0 / segments)


def transcribe(nq: int, nu: int, segments: int, duration: float, method: Method,
               residual: ca.Function, duration_symbol: ca.MX | None = None, mesh: np.ndarray | None = None,
               mesh_symbol: ca.MX | None = None) -> Collocation:
    """Build the decision variables and defects of a collocation.

    Args:
        nq: number of coordinates (q, v, a each have nq entries).
        nu: number of inputs.
        segments: number of uniform segments (>= 1).
        duration: s, final time (> 0).
        method: one of :data:`METHODS`.
        residual: CasADi Function ``residual(q, v, a, u)``, zero along the dynamics
            (nq entries); entries past the first nq are not constrained but kept as
            :attr:`Collocation.outputs` (one evaluation serves both, e.g. a contact force).
        duration_symbol: optional NLP parameter standing for the duration in every
            expression (so one built problem serves any duration); ``duration`` then
            only sets the numeric node times.
        mesh: segment widths as fractions of the duration (positive, summing to 1); default uniform.
        mesh_symbol: optional NLP parameter (segments x 1) standing for the mesh, so that one built
            problem serves every mesh of the same number of segments.

    Returns:
        The :class:`Collocation`; add costs and constraints on its node expressions.

    Example:
        A unit mass pushed by u: the residual a - u, three Hermite-Simpson segments over 1 s.

        >>> import casadi as ca
        >>> q, v, a, u = (ca.SX.sym(n) for n in "qvau")
        >>> residual = ca.Function("residual", [q, v, a, u], [a - u])
        >>> c = transcribe(1, 1, 3, 1.0, "hermite-simpson", residual)
        >>> len(c.times), c.x.shape[0] > 0, c.defects.shape[1]  # knots and midpoints
        (7, True, 1)
    """
    validate.choice("method", method, METHODS)
    segments = validate.positive_int("segments", segments)
    duration = validate.positive("duration", duration)
    mesh = uniform_mesh(segments) if mesh is None else np.asarray(mesh, dtype=float)
    if mesh.shape != (segments,) or not np.all(mesh > 0) or abs(mesh.sum() - 1.0) > 1e-9:
        raise InvalidArgumentError(f"mesh must be {segments} positive fractions summing to 1, got {mesh.tolist()}")
    total = duration if duration_symbol is None else duration_symbol
    fractions = mesh if mesh_symbol is None else mesh_symbol
    widths = [total * fractions[k] for k in range(segments)]
    blocks: list[ca.MX] = []
    offset = 0
    index: dict[str, list] = {"q": [], "v": [], "a": [], "u": []}

    def new(name: str, size: int) -> ca.SX:
        nonlocal offset
        sym = ca.MX.sym(f"{name}{len(index[name])}", size)
        blocks.append(sym)
        index[name].append(np.arange(offset, offset + size))
        offset += size
        return sym

    def computed(name: str) -> None:
        index[name].append(None)

    knots_q, knots_v, knots_a, knots_u = [], [], [], []
    mids_a, mids_u = [], []
    hs = method == "hermite-simpson"
    for k in range(segments + 1):
        knots_q.append(new("q", nq))
        knots_v.append(new("v", nq))
        knots_a.append(new("a", nq))
        knots_u.append(new("u", nu))
        if hs and k < segments:
            computed("q")
            computed("v")
            mids_a.append(new("a", nq))
            mids_u.append(new("u", nu))
    x = ca.vertcat(*blocks)

    nodes_q, nodes_v, nodes_a, nodes_u, knot = [], [], [], [], []
    defects = []
    for k in range(segments + 1):
        knot.append(len(nodes_q))
        nodes_q.append(knots_q[k])
        nodes_v.append(knots_v[k])
        nodes_a.append(knots_a[k])
        nodes_u.append(knots_u[k])
        if k == segments:
            break
        h = widths[k]
        q0, v0, a0 = knots_q[k], knots_v[k], knots_a[k]
        q1, v1, a1 = knots_q[k + 1], knots_v[k + 1], knots_a[k + 1]
        if hs:
            qm, vm = hermite_simpson_midpoint(q0, v0, a0, q1, v1, a1, h)
            am = mids_a[k]
            defects.extend(segment_defects(method, q0, v0, a0, q1, v1, a1, h, vm, am))
            nodes_q.append(qm)
            nodes_v.append(vm)
            nodes_a.append(am)
            nodes_u.append(mids_u[k])
        else:
            defects.extend(segment_defects(method, q0, v0, a0, q1, v1, a1, h))
    # One call per node: faster to differentiate and evaluate here than a mapped call.
    outputs = []
    for qn, vn, an, un in zip(nodes_q, nodes_v, nodes_a, nodes_u, strict=True):
        r = residual(qn, vn, an, un)
        defects.append(r[:nq])
        outputs.append(r[nq:])
    return Collocation(method, segments, duration, nq, nu, x, node_times(mesh, duration, method), nodes_q, nodes_v,
                       nodes_a, nodes_u, knot, ca.vertcat(*defects), index, duration_symbol, outputs,  # type: ignore
                       mesh, mesh_symbol, widths)
