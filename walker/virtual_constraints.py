"""Virtual constraints: outputs that vanish on a gait, as functions of a phase of the configuration.

A walker's configuration q (nv,) gives a phase ``theta = c . q`` (rad, linear in
q) and its normalised form ``s = (theta - theta_start) / (theta_end - theta_start)``,
0 at the step's start and 1 at its end. The virtual constraints are the outputs

    y = H q - h_d(s),

``H`` (n_y, nv) selecting the controlled combinations of q and ``h_d`` Bézier
polynomials of degree M in s with coefficients ``alpha`` (n_y, M + 1), the
convention of hybrid-zero-dynamics control (Westervelt, Grizzle and Koditschek,
IEEE TAC 2003). Where ``y = 0`` and ``dy/dt = 0`` the configuration is a function
of s alone: the zero-dynamics manifold, ``q = Q^-1 (theta, h_d(s))`` with
``Q = [c; H]``.

The polynomial functions use arithmetic only, so the same code evaluates numpy
arrays and CasADi symbols (the gait optimizer makes ``alpha`` a decision
variable; a compiled closed loop makes it a parameter).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from kneewalker.walker.errors import InvalidArgumentError

#: Largest Bézier degree accepted (beyond it the basis is ill conditioned and nothing is gained).
MAX_DEGREE = 20


def bezier(alpha: Any, s: Any) -> tuple[Any, Any, Any]:
    """h(s), dh/ds and d2h/ds2 of the Bézier polynomials with coefficient columns ``alpha[:, k]``.

    Args:
        alpha: (n_y, M + 1) coefficients (numpy array or CasADi matrix), M >= 2.
        s: the phase (a number or a CasADi scalar); values outside [0, 1] extrapolate the polynomial.
    """
    degree = alpha.shape[1] - 1

    def basis(order: int, k: int) -> Any:
        return math.comb(order, k) * s**k * (1 - s) ** (order - k)

    h = sum(alpha[:, k] * basis(degree, k) for k in range(degree + 1))
    dh = degree * sum((alpha[:, k + 1] - alpha[:, k]) * basis(degree - 1, k) for k in range(degree))
    ddh = degree * (degree - 1) * sum((alpha[:, k + 2] - 2 * alpha[:, k + 1] + alpha[:, k]) * basis(degree - 2, k)
                                      for k in range(degree - 1))
    return h, dh, ddh


@dataclass(frozen=True)
class VirtualConstraints:
    """``y = H q - h_d(s)`` with the phase ``s = (c . q - theta_start) / (theta_end - theta_start)``.

    Attributes:
        phase_weights: c (nv,), the phase ``theta = c . q`` (rad for angles q in rad).
        outputs: H (nv - 1, nv): the controlled combinations; ``[c; H]`` must be invertible.
        theta_start, theta_end: rad, the phase at the step's start (s = 0) and end (s = 1).
        alpha: (nv - 1, M + 1) Bézier coefficients of h_d (the units of H q).
    """

    phase_weights: np.ndarray
    outputs: np.ndarray
    theta_start: float
    theta_end: float
    alpha: np.ndarray

    def __post_init__(self) -> None:
        c = np.asarray(self.phase_weights, dtype=float).reshape(-1)
        H = np.atleast_2d(np.asarray(self.outputs, dtype=float))
        alpha = np.atleast_2d(np.asarray(self.alpha, dtype=float))
        nv = c.shape[0]
        if H.shape != (nv - 1, nv):
            raise InvalidArgumentError(f"virtual constraints: outputs must be ({nv - 1}, {nv}) for {nv} phase "
                                       f"weights, got {H.shape}")
        if alpha.ndim != 2 or alpha.shape[0] != nv - 1 or not 2 <= alpha.shape[1] - 1 <= MAX_DEGREE:
            raise InvalidArgumentError(f"virtual constraints: alpha must be ({nv - 1}, M + 1) with Bézier degree M "
                                       f"in [2, {MAX_DEGREE}], got {alpha.shape}")
        for name, value in (("phase_weights", c), ("outputs", H), ("alpha", alpha),
                            ("theta_start", self.theta_start), ("theta_end", self.theta_end)):
            if not np.isfinite(value).all():
                raise InvalidArgumentError(f"virtual constraints: {name} must be finite, got {np.asarray(value)}")
        if not abs(self.theta_end - self.theta_start) > 1e-9:
            raise InvalidArgumentError(f"virtual constraints: theta_end ({self.theta_end}) must differ from "
                                       f"theta_start ({self.theta_start}) rad")
        Q = np.vstack((c, H))
        if np.linalg.cond(Q) > 1e12:
            raise InvalidArgumentError("virtual constraints: [phase_weights; outputs] is singular: the phase and "
                                       "the outputs must determine the configuration")
        object.__setattr__(self, "phase_weights", c)
        object.__setattr__(self, "outputs", H)
        object.__setattr__(self, "alpha", alpha)
        object.__setattr__(self, "theta_start", float(self.theta_start))
        object.__setattr__(self, "theta_end", float(self.theta_end))

    @property
    def degree(self) -> int:
        """Bézier degree M."""
        return self.alpha.shape[1] - 1

    @property
    def span(self) -> float:
        """theta_end - theta_start, rad."""
        return self.theta_end - self.theta_start

    def phase(self, q: np.ndarray) -> float:
        """s of configuration q (0 at the step start, 1 at its end)."""
        return float((self.phase_weights @ q - self.theta_start) / self.span)

    def output(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(y, dy/dt) at state (q, v): the constraint's violation and its rate.

        ``q`` and ``v`` are one state (nv,) or a trajectory (n, nv); y and dy/dt then are (n_y,) or (n, n_y).
        """
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        s = (q @ self.phase_weights - self.theta_start) / self.span
        s_dot = (v @ self.phase_weights) / self.span
        if q.ndim == 2:  # one column of phases: the Bézier sums broadcast to (n, n_y)
            s, s_dot = s[:, None], s_dot[:, None]
        h, dh, _ = bezier(self.alpha, s)
        return q @ self.outputs.T - h, v @ self.outputs.T - dh * s_dot

    def configuration(self, theta: float, outputs: np.ndarray) -> np.ndarray:
        """The q with phase ``c . q = theta`` (rad) and ``H q = outputs``: ``Q^-1 (theta, outputs)``, Q = [c; H].

        Linear, so it also maps rates and accelerations (pass d theta and d(H q)).
        """
        return np.linalg.solve(np.vstack((self.phase_weights, self.outputs)), np.concatenate(([theta], outputs)))

    def manifold(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The zero-dynamics manifold at phase s: q(s), dq/ds and d2q/ds2 (where y = 0 and dy/dt = 0)."""
        h, dh, ddh = bezier(self.alpha, s)
        return (self.configuration(self.theta_start + s * self.span, h), self.configuration(self.span, dh),
                self.configuration(0.0, ddh))

    def manifold_state(self, s: float, s_dot: float) -> tuple[np.ndarray, np.ndarray]:
        """The state (q, v) on the zero-dynamics manifold (y = 0, dy/dt = 0) at phase s and rate ds/dt (1/s)."""
        q, dq, _ = self.manifold(s)
        return q, dq * s_dot

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"basis": "bezier", "phase_weights": self.phase_weights.tolist(), "outputs": self.outputs.tolist(),
                "theta_start": self.theta_start, "theta_end": self.theta_end, "alpha": self.alpha.tolist()}

    @classmethod
    def from_dict(cls, data: Any, source: str = "virtual constraints") -> VirtualConstraints:
        """Parse :meth:`to_dict`'s output; InvalidArgumentError naming ``source`` and the field otherwise."""
        if not isinstance(data, dict):
            raise InvalidArgumentError(f"{source}: virtual_constraints must be an object, got {type(data).__name__}")
        fields = ("phase_weights", "outputs", "theta_start", "theta_end", "alpha")
        missing = [k for k in fields if k not in data]
        if missing or data.get("basis", "bezier") != "bezier":
            raise InvalidArgumentError(f"{source}: virtual_constraints needs basis 'bezier' and {', '.join(fields)}"
                                       f"{'; missing ' + ', '.join(missing) if missing else ''}")
        try:
            values = {k: np.asarray(data[k], dtype=float) for k in fields}
        except (TypeError, ValueError) as exc:
            raise InvalidArgumentError(f"{source}: virtual_constraints fields must be numbers ({exc})") from exc
        for k in ("theta_start", "theta_end"):
            if values[k].shape != ():
                raise InvalidArgumentError(f"{source}: virtual_constraints.{k} must be a number")
        try:
            return cls(values["phase_weights"], values["outputs"], float(values["theta_start"]),
                       float(values["theta_end"]), values["alpha"])
        except InvalidArgumentError as exc:
            raise InvalidArgumentError(f"{source}: {exc}") from exc
