"""A second-order sliding mode for the underactuated walker: super-twisting on the virtual constraints.

The paper's future work: "a higher order sliding mode controller that can control an underactuated system".
:class:`SuperTwistingHZD` keeps the hybrid-zero-dynamics structure (the same virtual constraints, the same
decoupling through the actuated joints, the passive joints' torque exactly 0) and replaces the outputs' linear
feedback by the super-twisting algorithm (Levant 1993) on the sliding variable ``sigma = y' + lam y``:

    ``y'' = -lam y' + w``,   ``w = -k1 |sigma|^(1/2) sign(sigma) + z``,   ``z' = -k2 sign(sigma)``.

The control is continuous (the sign function acts inside the integral), with no boundary layer. If the model
error's effect on sigma' changes no faster than L, then ``k2 = 1.1 L`` and ``k1 = 1.5 sqrt(L)`` (Levant's
rule) bring sigma and sigma' to 0 in finite time, after which y decays at the rate lam; the linearizing
feedback of :class:`kneewalker.control.HybridZeroDynamics` instead relies on the model. The integral z restarts
at each step (the impact is a jump the continuous law is not asked to absorb).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from kneewalker.control import laws
from kneewalker.control.base import DynamicsModel, Reference, checked_state, finite_torques
from kneewalker.control.hybrid_zero_dynamics import HybridZeroDynamics
from kneewalker.walker.validate import positive
from kneewalker.walker.virtual_constraints import VirtualConstraints

#: 1/s, the sliding surface's rate (as fast as HZD's output dynamics, omega_n = 40 rad/s).
DEFAULT_LAMBDA = 40.0
#: 1/s^3, the bound on the rate of the model error's effect on sigma' that the default gains are made for.
DEFAULT_L = 2000.0


def levant_gains(L: float) -> tuple[float, float]:
    """(k1, k2) = (1.5 sqrt(L), 1.1 L): super-twisting gains for a perturbation rate bounded by ``L``.

    Example:
        >>> k1, k2 = levant_gains(2000.0)
        >>> round(k1, 2), k2
        (67.08, 2200.0)
    """
    L = positive("L", L)
    return 1.5 * float(np.sqrt(L)), 1.1 * L


class SuperTwistingHZD(HybridZeroDynamics):
    """Super-twisting sliding mode on the virtual constraints; the passive joints get exactly 0 torque.

    Args:
        dynamics, constraints, passive, reference: as :class:`kneewalker.control.HybridZeroDynamics`.
        lam: 1/s, the sliding surface sigma = y' + lam y.
        L: the perturbation-rate bound the gains are made for (:func:`levant_gains`); ignored if k1 and k2
            are both given.
        k1, k2: the super-twisting gains (1/s^(3/2)... per output: units of y'' over sqrt(sigma), and of y''' ).

    Example:
        >>> import numpy as np
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped, Simulator, urdf_variant
        >>> biped = Biped.default()
        >>> gait = optimize_gait(biped, passive_ankle=True, virtual_constraint_degree=6)
        >>> controller = SuperTwistingHZD(biped.dynamics_model("absolute"), gait.virtual_constraints, reference=gait)
        >>> plant = Biped.from_urdf(urdf_variant(biped.urdf_path, mass_scale=1.1))  # 10% above the model's masses
        >>> limits = np.array([0.0, np.inf, np.inf, np.inf])  # N m: the ankle passive
        >>> result = Simulator(plant, controller, torque_limits=limits, allow_other_body=True).run(steps=2)
        >>> result.steps_completed, result.failure
        (2, None)
    """

    def __init__(self, dynamics: DynamicsModel, constraints: VirtualConstraints, *, passive: Sequence[int] = (0,),
                 lam: float = DEFAULT_LAMBDA, L: float = DEFAULT_L, k1: float | None = None, k2: float | None = None,
                 reference: Reference | None = None):
        super().__init__(dynamics, constraints, passive=passive, omega_n=lam, reference=reference)
        default_k1, default_k2 = levant_gains(L)
        k1 = default_k1 if k1 is None else k1
        k2 = default_k2 if k2 is None else k2
        self.lam, self.k1, self.k2 = (positive(name, value)
                                      for name, value in (("lam", lam), ("k1", k1), ("k2", k2)))
        self._params = {**self._params, "lam": np.float64(self.lam), "k1": np.float64(self.k1),
                        "k2": np.float64(self.k2)}
        m = self.selection.shape[1]
        self.z = np.zeros(m)
        self._t_last: float | None = None

    def reset(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """Restart the integral term z (each step starts afresh)."""
        checked_state(t, q, v, self.dynamics.nv)
        self.z = np.zeros(self.selection.shape[1])
        self._t_last = None

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Physical torques (N m), exactly 0 at the passive joints.

        Raises:
            InvalidArgumentError: t, q or v not finite or of the wrong size.
            NonFiniteError: the decoupling matrix is singular at this state.
        """
        t, q, v = checked_state(t, q, v, self.dynamics.nv)
        elapsed = 0.0 if self._t_last is None else t - self._t_last
        self._t_last = t
        with np.errstate(all="ignore"):
            try:
                T, self.z = laws.super_twisting_law(laws.NUMPY, self.dynamics.inverse_dynamics, q, v, None, None,
                                                    None, self.z, elapsed, self._params)
            except np.linalg.LinAlgError:
                T = np.full(self.selection.shape[0], np.nan)
        return finite_torques(T, t)

    def symbolic_law(self) -> laws.ControlLaw:
        """This controller's law for a compiled closed loop (its integral z the loop's state)."""
        return laws.ControlLaw("hzd_st", laws.super_twisting_law, dict(self._params), self.selection.shape[1])
