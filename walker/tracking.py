"""The figures every closed loop reports, a walker's or a fixed-base robot's: one record, free of any model."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TrackingMetrics:
    """How a controller tracked its reference: the figures every closed loop reports, the walker's
    (:class:`kneewalker.walker.Metrics`, which adds its own) and a fixed-base robot's
    (:meth:`kneewalker.control.FixedBaseResult.metrics`). Per-joint tuples are in the robot's joint order.

    Attributes:
        max_abs_error, rms_error: rad (m for a prismatic joint), the tracking error's largest magnitude and RMS.
        max_abs_torque: N m (N), the largest |T| per joint.
        chatter: N m/s, the torque's total variation per second per joint.
        wall_time: s. real_time_factor: simulated s per wall s.

    Example:
        >>> from kneewalker.control import ComputedTorque
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped, Simulator
        >>> biped = Biped.default()
        >>> result = Simulator(biped, ComputedTorque(biped.dynamics_model(), optimize_gait(biped))).run(steps=1)
        >>> metrics = result.metrics()
        >>> isinstance(metrics, TrackingMetrics), len(metrics.rms_error)  # a walk's metrics are tracking metrics too
        (True, 4)
    """

    max_abs_error: tuple[float, ...]
    rms_error: tuple[float, ...]
    max_abs_torque: tuple[float, ...]
    chatter: tuple[float, ...]
    wall_time: float
    real_time_factor: float
