"""kneewalker's controllers on a robot of your own: a UR5 arm (example-robot-data) tracking a joint trajectory.

The controllers see the arm only through :class:`kneewalker.control.PinocchioDynamics` (the nominal model);
the plant is the same arm with every link 10% heavier, simulated by
:class:`kneewalker.control.FixedBaseSimulator` (RK4 on Pinocchio's ABA, 1 kHz zero-order hold). The
reference is sampled data, 41 waypoints made smooth by :class:`kneewalker.control.SampledTrajectory`.
Computed torque, sliding mode (its switching gains by the paper's rule, eq. 15) and the torque QP (with the
shoulder limited below what computed torque asks for) are compared.

Run: ``python examples/ur5_tracking.py [--duration 2.0] [--mass-scale 1.1]``.
"""

from __future__ import annotations

import argparse

import numpy as np
import pinocchio as pin

from kneewalker.control import (
    ComputedTorque,
    FixedBaseResult,
    FixedBaseSimulator,
    PinocchioDynamics,
    SampledTrajectory,
    SlidingMode,
    TorqueQP,
    load_robot,
    scaled_inertias,
)


def ur5() -> pin.Model:
    """example-robot-data's UR5 (six revolute joints)."""
    return load_robot("ur5")


#: A copy of a model with every link's mass and rotational inertia scaled: the perturbed plant.
heavier = scaled_inertias


def waypoints(model: pin.Model, duration: float, count: int = 41) -> SampledTrajectory:
    """A smooth out-and-back motion of every joint (rad), as sampled data."""
    t = np.linspace(0.0, duration, count)
    amplitude = np.array([0.8, -0.6, 0.9, 0.7, -0.8, 1.0])[: model.nv]
    phase = 0.5 * (1.0 - np.cos(2.0 * np.pi * t / duration))  # 0 -> 1 -> 0, at rest at both ends
    q0 = np.array([0.0, -1.2, 1.4, -1.6, -1.5, 0.0])[: model.nv]
    return SampledTrajectory(t, q0 + phase[:, None] * amplitude)


def compare(duration: float = 2.0, mass_scale: float = 1.1, control_rate: float = 1000.0
            ) -> dict[str, FixedBaseResult]:
    """Track the waypoints on the heavier plant with CTM, SMC and the torque QP; results by controller name."""
    model = ur5()
    plant = heavier(model, mass_scale)
    reference = waypoints(model, duration)
    dynamics = PinocchioDynamics(model)
    ctm = ComputedTorque(dynamics, reference)
    free = FixedBaseSimulator(plant, ctm, control_rate=control_rate).run(duration)
    limits = np.full(model.nv, np.inf)
    limits[1] = 0.97 * free.max_abs_torque[1]  # the shoulder lift just below computed torque's peak
    controllers = {"CTM": (ctm, None), "SMC": (SlidingMode(dynamics, reference), None),
                   "QP": (TorqueQP(dynamics, reference, torque_limits=limits), limits)}
    return {name: FixedBaseSimulator(plant, controller, torque_limits=lim, control_rate=control_rate).run(duration)
            for name, (controller, lim) in controllers.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="s (default 2)")
    parser.add_argument("--mass-scale", type=float, default=1.1, help="the plant's masses over the model's")
    args = parser.parse_args()
    results = compare(args.duration, args.mass_scale)
    print(f"UR5, plant masses x{args.mass_scale:g}; errors in rad, torques in N m")
    print(f"{'controller':<10} {'max error':>10} {'RMS error':>10} {'peak torque':>12} {'chatter N m/s':>14} "
          f"{'clipped':>8}")
    for name, r in results.items():
        print(f"{name:<10} {r.max_abs_error.max():10.2e} {r.rms_error.max():10.2e} {r.max_abs_torque.max():12.1f} "
              f"{r.chatter.max():14.1f} {r.saturated_samples:8d}")


if __name__ == "__main__":
    main()
