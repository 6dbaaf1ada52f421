"""Hybrid-zero-dynamics control of a robot with one passive joint (Westervelt, Grizzle and Koditschek 2003).

The outputs are virtual constraints (:class:`VirtualConstraints`)

    y = H q - h_d(s),   s = (c . q - theta_start) / (theta_end - theta_start),

one per actuated joint. Input-output linearization drives them to zero:
with ``M qdd + C qd + G = B T`` and the passive joints' torques held at
exactly 0 (``T = S u``, S selecting the actuated joints),

    y'' = J qdd - h_d''(s) s_dot^2,   J = H - h_d'(s) c' / (theta_end - theta_start),
    u = (J M^-1 B S)^-1 (h_d'' s_dot^2 - Kp y - Kd y' + J M^-1 (C qd + G)),

so that ``y'' = -Kp y - Kd y'``. The law depends on the state alone, not on
time: the walk is paced by the phase, and what remains on ``y = 0`` is the
zero dynamics, a one-degree-of-freedom system in (s, s_dot). Its hybrid
periodic orbit and stability are the subject of :mod:`kneewalker.control.zero_dynamics`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from kneewalker.control import laws
from kneewalker.control.base import Controller, DynamicsModel, Reference, checked_state, finite_torques, pd_gains
from kneewalker.walker.errors import InvalidArgumentError
from kneewalker.walker.virtual_constraints import VirtualConstraints

#: rad/s, the default natural frequency of the output dynamics (Kd = 2 omega_n, Kp = omega_n^2).
DEFAULT_OMEGA_N = 40.0


def actuated_selection(nu: int, passive: Sequence[int]) -> np.ndarray:
    """S (nu, nu - len(passive)): T = S u puts the actuated torques u in place and 0 at the passive joints."""
    passive_set = set(passive)
    if not passive_set or any(isinstance(j, bool) or not isinstance(j, int | np.integer) or not 0 <= j < nu
                              for j in passive_set) or len(passive_set) != len(passive):
        raise InvalidArgumentError(f"passive must list distinct joint indices in [0, {nu}), got {list(passive)!r}")
    actuated = [j for j in range(nu) if j not in passive_set]
    return np.eye(nu)[:, actuated]


class HybridZeroDynamics(Controller):
    """Virtual constraints enforced by input-output linearization; the passive joints get exactly 0 torque.

    Args:
        dynamics: the controller's model (M, C, G and the actuation B) in the coordinates of ``constraints``.
        constraints: the virtual constraints, one output per actuated joint.
        passive: indices of the unactuated joints (the physical torques that stay 0); default the first
            (a walker's ankle).
        omega_n: rad/s, natural frequency of the output dynamics.
        reference: optional trajectory (for example the gait the constraints came from): the start
            state of a run and the recorded desired angles; the law does not use it.

    Example:
        >>> import numpy as np
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped, Simulator
        >>> biped = Biped.default()
        >>> gait = optimize_gait(biped, passive_ankle=True, virtual_constraint_degree=6)
        >>> hzd = HybridZeroDynamics(biped.dynamics_model("absolute"), gait.virtual_constraints, reference=gait)
        >>> result = Simulator(biped, hzd, torque_limits=np.array([0.0, np.inf, np.inf, np.inf])).run(steps=2)
        >>> result.steps_completed, result.failure, float(np.abs(result.T[:, 0]).max())  # the ankle: 0 N m
        (2, None, 0.0)
    """

    def __init__(self, dynamics: DynamicsModel, constraints: VirtualConstraints, *, passive: Sequence[int] = (0,),
                 omega_n: float = DEFAULT_OMEGA_N, reference: Reference | None = None):
        if not isinstance(constraints, VirtualConstraints):
            raise InvalidArgumentError(f"constraints must be VirtualConstraints, got {type(constraints).__name__}")
        nv = dynamics.nv
        if constraints.phase_weights.shape != (nv,):
            raise InvalidArgumentError(f"the virtual constraints have {constraints.phase_weights.shape[0]} "
                                       f"coordinates, the model {nv}")
        B = np.asarray(dynamics.actuation, dtype=float)
        self.selection = actuated_selection(B.shape[1], tuple(passive))
        if self.selection.shape[1] != constraints.outputs.shape[0]:
            raise InvalidArgumentError(f"{self.selection.shape[1]} actuated joints for "
                                       f"{constraints.outputs.shape[0]} virtual constraints: they must match")
        self.dynamics = dynamics
        self.constraints = constraints
        self.passive = tuple(int(j) for j in passive)
        self.reference = reference
        self.omega_n = float(omega_n)
        #: Output-dynamics gains per output (y'' = -Kp y - Kd y'), 1/s^2 and 1/s.
        self.Kd, self.Kp = pd_gains(omega_n, self.selection.shape[1])
        self._params = {"c": constraints.phase_weights, "H": constraints.outputs, "alpha": constraints.alpha,
                        "theta_start": np.float64(constraints.theta_start), "span": np.float64(constraints.span),
                        "Kp": self.Kp, "Kd": self.Kd, "B_a": B @ self.selection, "S": self.selection}
        self._no_state = np.zeros(0)

    def reset(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """Stateless: nothing to clear (the arguments are still checked)."""
        checked_state(t, q, v, self.dynamics.nv)

    def output(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(y, dy/dt) at (q, v): how far the state is from the zero-dynamics manifold."""
        return self.constraints.output(q, v)

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Physical torques (N m), exactly 0 at the passive joints; ``t`` is checked but not used.

        Raises:
            InvalidArgumentError: t, q or v not finite or of the wrong size.
            NonFiniteError: the decoupling matrix J M^-1 B S is singular at this state.
        """
        t, q, v = checked_state(t, q, v, self.dynamics.nv)
        with np.errstate(all="ignore"):
            try:
                T = laws.hybrid_zero_dynamics_law(laws.NUMPY, self.dynamics.inverse_dynamics, q, v, None, None,
                                                  None, self._no_state, 0.0, self._params)[0]
            except np.linalg.LinAlgError:
                T = np.full(self.selection.shape[0], np.nan)
        return finite_torques(T, t)

    def symbolic_law(self) -> laws.ControlLaw:
        """This controller's law for a compiled closed loop (constraints and gains as parameters)."""
        return laws.ControlLaw("hzd", laws.hybrid_zero_dynamics_law, dict(self._params), 0)
