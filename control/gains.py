"""Gains from the paper's own rules, for any dynamics model: the sliding mode's switching gains (eq. 15).

The paper chose K "by varying M, C, and G in simulation by 10% in either direction and approximately finding
the maximum of the expression in (15)", ``K_i >= |M~ qdd_r + C~ qd_r + G~|_i + eta_i``. Along the reference
(no tracking error, so ``qd_r = qd_d`` and ``qdd_r = qdd_d``) the worst of the eight sign combinations of
M, C and G each off by ``variation`` is ``variation (|M qdd_d|_i + |C qd_d|_i + |G|_i)``; :func:`switching_gains`
takes its maximum over the reference and adds eta_c.

On the default walker's gait this gives K = (31.3, 26.4, 8.3, 4.0) in the paper's absolute coordinates against
the paper's (21, 16, 5, 5): its body and gait differ (its peak torque was at the ankle, ours is at the stance
knee), and the study keeps the paper's numbers (:mod:`kneewalker.study.controllers`), a test
holds the rule to these figures.

The boundary layer's defaults come from the robot and the control rate (:func:`boundary_layer`). Inside the
layer the switching term ``(K + eta) s / eps`` acts on s like a gain, and s answers through the joint's inertia
m_i: ``m_i s' = -(K_i / eps_i) s``. A zero-order hold at period dt keeps that loop smooth only while its gain per
period, ``K_i dt / (eps_i m_i)``, stays well below 1; at 2 it oscillates from period to period (chatter). The
paper's eta_c = 1 N m and eps = 0.5 rad/s suit the walker (m_i of 0.5 to 12 kg m^2), not a wrist of 3e-4 kg m^2
at 1 kHz (a gain per period of 13). So by default

    eta_c_i = min(1, rho eps m_i / dt),  K_i = 0.1 w_i + eta_c_i (eq. 15),  eps_i = max(0.5, K_i dt / (rho m_i))

with rho = 1/2 and m_i the smallest effective inertia ``1 / (M^-1)_ii`` along the reference (the joint's inertia
when the others move freely: on a coupled chain it is smaller than M_ii, and it is what the loop sees): eta_c
shrinks with the joint's inertia and the period until the loop gain is rho, and the layer widens only where the
model-error term alone is stiffer. On the walker both stay the paper's.

Both read the model along :data:`SAMPLES` points of the reference. A model that offers
``model_error_terms(q, v, a)`` (the walker's, compiled: :mod:`kneewalker.walker.model_terms`) gives all of them in
one call, and a reference with ``desired_at(times)`` (a gait) all its states in one product, so a
:class:`kneewalker.control.SlidingMode` with these defaults is made in about a millisecond; any other model is read
state by state through its ``terms``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kneewalker.control.base import DynamicsModel, Reference, desired_states, reference_span
from kneewalker.walker.errors import InvalidArgumentError

#: The paper's model variation (10% in either direction) and its eta_c.
PAPER_VARIATION, PAPER_ETA_C = 0.1, 1.0
#: Samples of the reference the maximum is taken over.
SAMPLES = 201


#: The paper's boundary layer, rad/s; and the layer's loop gain per control period the defaults keep.
PAPER_EPSILON, LAYER_GAIN = 0.5, 0.5


def _reference_times(reference: Reference, times: np.ndarray | None) -> np.ndarray:
    if times is None:
        span = reference_span(reference)
        if span is None:
            raise InvalidArgumentError("switching_gains needs times, or a reference with a duration (a "
                                       "SampledTrajectory or a Gait)")
        times = np.linspace(0.0, span, SAMPLES)
    times = np.asarray(times, dtype=float).reshape(-1)
    if times.size == 0 or not np.isfinite(times).all():
        raise InvalidArgumentError("switching_gains: times must be finite and not empty")
    return times


def _along(dynamics: DynamicsModel, reference: Reference, times: np.ndarray, inertia: bool = False
           ) -> tuple[np.ndarray, np.ndarray]:
    """The largest ``|M a| + |C v| + |G|`` per coordinate along the reference, and (with ``inertia``) the smallest
    effective inertia ``1 / (M^-1)_ii``: the coordinate's inertia when the others move freely.

    A model with ``model_error_terms(q, v, a)`` (both at many states at once, as the walker's) computes them in
    one call; any other model, state by state from its ``terms``.
    """
    Q, V, A = desired_states(reference, times, dynamics.nv)
    batch = getattr(dynamics, "model_error_terms", None)
    if batch is not None:
        worst, lightest = batch(Q, V, A)
        return worst.max(axis=0), lightest.min(axis=0) if inertia else np.full(dynamics.nv, np.inf)
    worst, lightest = np.zeros(dynamics.nv), np.full(dynamics.nv, np.inf)
    for q, v, a in zip(Q, V, A, strict=True):
        M, C, G = dynamics.terms(q, v)
        worst = np.maximum(worst, np.abs(M @ a) + np.abs(C @ v) + np.abs(G))
        if inertia:
            lightest = np.minimum(lightest, 1.0 / np.diag(np.linalg.inv(M)))
    return worst, lightest


def switching_gains(dynamics: DynamicsModel, reference: Reference, times: np.ndarray | None = None, *,
                    variation: float = PAPER_VARIATION, eta_c: float | np.ndarray = PAPER_ETA_C) -> np.ndarray:
    """(nv,) switching gains K of paper eq. 15 in the model's units of generalized force.

    Args:
        dynamics: the controller's model (``terms(q, v) -> M, C, G``).
        reference: the trajectory to be tracked.
        times: s, where the maximum is taken; default :data:`SAMPLES` points over the reference's duration
            (its ``duration`` or a gait's ``step_time``).
        variation: the model error as a fraction of M, C and G (the paper: 0.1).
        eta_c: the regulated eta's ceiling added (the paper: 1), one for all coordinates or one each.

    Raises:
        InvalidArgumentError: no times and a reference that does not say how long it lasts, or bad numbers.

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> K = switching_gains(biped.dynamics_model("absolute"), optimize_gait(biped))  # N m: 10% model error + eta_c
        >>> K.shape, bool((K > 1.0).all())
        ((4,), True)
    """
    times = _reference_times(reference, times)
    ceiling = np.asarray(eta_c, dtype=float)
    if not (np.isfinite(variation) and variation >= 0 and np.isfinite(ceiling).all() and np.all(ceiling >= 0)):
        raise InvalidArgumentError(f"variation and eta_c must be finite and >= 0, got {variation!r}, {eta_c!r}")
    return variation * _along(dynamics, reference, times)[0] + eta_c


@dataclass(frozen=True)
class BoundaryLayer:
    """The sliding mode's switching gains and boundary layer for one robot, reference and control rate.

    Attributes:
        K: (nv,) switching gains (eq. 15), units of generalized force.
        epsilon: (nv,) boundary-layer thickness per coordinate, rad/s (or m/s).
        eta_c: (nv,) the regulated eta's ceiling, units of generalized force.
        inertia: (nv,) the smallest effective inertia ``1 / (M^-1)_ii`` along the reference (kg m^2 or kg), which
            scaled them.

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> layer = boundary_layer(biped.dynamics_model("absolute"), optimize_gait(biped), 1000.0, epsilon=0.5)
        >>> isinstance(layer, BoundaryLayer), layer.epsilon.tolist()  # a given epsilon is kept as given, rad/s
        (True, [0.5, 0.5, 0.5, 0.5])
    """

    K: np.ndarray
    epsilon: np.ndarray
    eta_c: np.ndarray
    inertia: np.ndarray


def boundary_layer(dynamics: DynamicsModel, reference: Reference, control_rate: float, *,
                   epsilon: float | None = None, eta_c: float | None = None, times: np.ndarray | None = None,
                   variation: float = PAPER_VARIATION) -> BoundaryLayer:
    """The defaults of the module docstring's rule; a given ``epsilon`` or ``eta_c`` is kept as given.

    Args:
        control_rate: Hz, the rate the controller runs at (its period dt = 1 / rate).
        epsilon, eta_c: the paper's 0.5 rad/s and 1 N m are the rule's ceilings; given, they are used as they are.
        times, variation: as :func:`switching_gains`.

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> layer = boundary_layer(biped.dynamics_model("absolute"), optimize_gait(biped), control_rate=1000.0)
        >>> layer.K.shape, bool((layer.epsilon <= 0.5).all()), bool((layer.eta_c <= 1.0).all())  # the paper's ceilings
        ((4,), True, True)
    """
    if isinstance(control_rate, bool) or not isinstance(control_rate, int | float | np.floating | np.integer) \
            or not (np.isfinite(control_rate) and control_rate > 0):
        raise InvalidArgumentError(f"control_rate must be a positive number of Hz, got {control_rate!r}")
    dt = 1.0 / float(control_rate)
    worst, inertia = _along(dynamics, reference, _reference_times(reference, times), inertia=True)
    layer = PAPER_EPSILON if epsilon is None else float(epsilon)
    ceiling = np.minimum(PAPER_ETA_C, LAYER_GAIN * layer * inertia / dt) if eta_c is None \
        else np.full(dynamics.nv, float(eta_c))
    K = variation * worst + ceiling
    widths = np.maximum(layer, K * dt / (LAYER_GAIN * inertia)) if epsilon is None else np.full(dynamics.nv, layer)
    return BoundaryLayer(K, widths, ceiling, inertia)
