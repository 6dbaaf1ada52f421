# %% [markdown]
# # CTM, SMC and the QP on a robot from example-robot-data
#
# The controllers see a robot only through a dynamics interface: `PinocchioDynamics` serves any fixed-base
# Pinocchio model. Here example-robot-data's UR5 tracks sampled waypoints while the plant is 10% heavier
# than the controllers' model.

# %%
import importlib.metadata as md
from pathlib import Path

import numpy as np
import pinocchio as pin

from kneewalker.control import (
    ComputedTorque,
    FixedBaseSimulator,
    PinocchioDynamics,
    SampledTrajectory,
    SlidingMode,
    TorqueQP,
)

robots = Path(md.distribution("example-robot-data").locate_file("cmeel.prefix/share/example-robot-data/robots"))
arm = pin.buildModelFromUrdf(str(robots / "ur_description/urdf/ur5_robot.urdf"))
plant = arm.copy()
for i in range(1, plant.njoints):
    inertia = plant.inertias[i]
    plant.inertias[i] = pin.Inertia(1.1 * inertia.mass, inertia.lever, 1.1 * inertia.inertia)

t = np.linspace(0.0, 2.0, 41)
phase = 0.5 * (1.0 - np.cos(np.pi * t))
q = np.array([0.0, -1.2, 1.4, -1.6, -1.5, 0.0]) + phase[:, None] * np.array([0.8, -0.6, 0.9, 0.7, -0.8, 1.0])
reference = SampledTrajectory(t, q)
print(arm.nv, "joints;", len(t), "waypoints over", t[-1], "s")

# %%
dynamics = PinocchioDynamics(arm)
ctm = FixedBaseSimulator(plant, ComputedTorque(dynamics, reference)).run(2.0)
peak = np.abs(ctm.T).max(axis=0)
limits = np.full(arm.nv, np.inf)
limits[1] = 0.9 * peak[1]  # the shoulder below what computed torque asks for
controllers = {"SMC": SlidingMode(dynamics, reference), "QP": TorqueQP(dynamics, reference, torque_limits=limits)}
print(f"CTM: largest error {ctm.max_abs_error.max():.1e} rad, shoulder peak {peak[1]:.0f} N m")
for name, controller in controllers.items():
    run = FixedBaseSimulator(plant, controller, torque_limits=limits if name == "QP" else None).run(2.0)
    print(f"{name}: largest error {run.max_abs_error.max():.1e} rad, shoulder peak {np.abs(run.T[:, 1]).max():.0f} N m")

# %% [markdown]
# SMC's switching gains come from the paper's own rule (eq. 15, with M, C and G off by 10% along the
# reference), one per joint:

# %%
print(np.round(controllers["SMC"].K, 2))
