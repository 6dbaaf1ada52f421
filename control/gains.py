"""Gains from the paper's own rules, for any dynamics model: the sliding mode's switching gains (eq. 15).

The paper chose K "by varying M, C, and G in simulation by 10% in either direction and approximately finding
the maximum of the expression in (15)", ``K_i >= |M~ qdd_r + C~ qd_r + G~|_i + eta_i``. Along the reference
(no tracking error, so ``qd_r = qd_d`` and ``qdd_r = qdd_d``) the worst of the eight sign combinations of
M, C and G each off by ``variation`` is ``variation (|M qdd_d|_i + |C qd_d|_i + |G|_i)``; :func:`switching_gains`
takes its maximum over the reference and adds eta_c.

On the default walker's gait this gives K = (31.3, 26.4, 8.3, 4.0) in the paper's absolute coordinates against
the paper's (21, 16, 5, 5): its body and gait differ (its peak torque was at the ankle, ours is at the stance
knee), and the study keeps the paper's numbers (:data:`kneewalker.study.scenarios.CONTROLLER_SETTINGS`), a test
holds the rule to these figures.
"""

from __future__ import annotations

import numpy as np

from kneewalker.control.base import DynamicsModel, Reference, desired_state, reference_span
from kneewalker.walker.errors import InvalidArgumentError

#: The paper's model variation (10% in either direction) and its eta_c.
PAPER_VARIATION, PAPER_ETA_C = 0.1, 1.0
#: Samples of the reference the maximum is taken over.
SAMPLES = 201


def switching_gains(dynamics: DynamicsModel, reference: Reference, times: np.ndarray | None = None, *,
                    variation: float = PAPER_VARIATION, eta_c: float = PAPER_ETA_C) -> np.ndarray:
    """(nv,) switching gains K of paper eq. 15 in the model's units of generalized force.

    Args:
        dynamics: the controller's model (``terms(q, v) -> M, C, G``).
        reference: the trajectory to be tracked.
        times: s, where the maximum is taken; default :data:`SAMPLES` points over the reference's duration
            (its ``duration`` or a gait's ``step_time``).
        variation: the model error as a fraction of M, C and G (the paper: 0.1).
        eta_c: the regulated eta's ceiling added (the paper: 1).

    Raises:
        InvalidArgumentError: no times and a reference that does not say how long it lasts, or bad numbers.
    """
    if times is None:
        span = reference_span(reference)
        if span is None:
            raise InvalidArgumentError("switching_gains needs times, or a reference with a duration (a "
                                       "SampledTrajectory or a Gait)")
        times = np.linspace(0.0, span, SAMPLES)
    times = np.asarray(times, dtype=float).reshape(-1)
    if times.size == 0 or not np.isfinite(times).all():
        raise InvalidArgumentError("switching_gains: times must be finite and not empty")
    if not (np.isfinite(variation) and variation >= 0 and np.isfinite(eta_c) and eta_c >= 0):
        raise InvalidArgumentError(f"variation and eta_c must be finite and >= 0, got {variation!r}, {eta_c!r}")
    worst = np.zeros(dynamics.nv)
    for t in times:
        q, v, a = desired_state(reference, float(t))
        M, C, G = dynamics.terms(q, v)
        worst = np.maximum(worst, np.abs(M @ a) + np.abs(C @ v) + np.abs(G))
    return variation * worst + eta_c
