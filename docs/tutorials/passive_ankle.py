# %% [markdown]
# # A passive-ankle walk with hybrid zero dynamics
#
# The paper's controllers need the ankle. With virtual constraints (Bézier polynomials of a phase) planned
# into the gait and a hybrid-zero-dynamics controller, the walker walks with the ankle torque exactly 0.

# %%
import numpy as np

from kneewalker.control import HybridZeroDynamics, SuperTwistingHZD, zero_dynamics_orbit
from kneewalker.planning import optimize_gait
from kneewalker.walker import Biped, Simulator

biped = Biped.default()
gait = optimize_gait(biped, passive_ankle=True, virtual_constraint_degree=6)
vc = gait.virtual_constraints
print(f"{gait.segments} segments; largest planned ankle torque {np.abs(gait.grid_T[:, 0]).max():.1e} N m")

# %%
controller = HybridZeroDynamics(biped.dynamics_model(), vc, reference=gait)
result = Simulator(biped, controller, torque_limits=(0, np.inf, np.inf, np.inf)).run(steps=20)
y = np.abs(vc.output(result.q, result.v)[0]).max()
print(result.steps_completed, "steps; largest |ankle torque|", np.abs(result.T[:, 0]).max(),
      f"N m; largest |y| {y:.1e} rad")

# %% [markdown]
# On the constraints, what remains is one degree of freedom in the phase; its restricted Poincaré map is
# affine, and a multiplier below 1 means the periodic walk attracts.

# %%
def impact(q, v):
    after = biped.impact(q, v)
    return after.q, after.v


orbit = zero_dynamics_orbit(biped.dynamics_model(), vc, impact)
print(f"zero-dynamics multiplier {orbit.multiplier:.3f}")

# %% [markdown]
# The paper's future work: a second-order (super-twisting) sliding mode on the same outputs, here on a plant
# 20% heavier than the controller's model.

# %%
from kneewalker.walker import urdf_variant

heavy = Biped.from_urdf(urdf_variant(biped.urdf_path, mass_scale=1.2))
for law in (HybridZeroDynamics, SuperTwistingHZD):
    run = Simulator(biped, law(biped.dynamics_model(), vc, reference=gait), plant=heavy,
                    torque_limits=(0, np.inf, np.inf, np.inf)).run(steps=20)
    print(f"{law.__name__}: {run.steps_completed} steps, largest |y| "
          f"{np.abs(vc.output(run.q, run.v)[0]).max():.1e} rad")
