# %% [markdown]
# # A body of your own from a URDF
#
# Any URDF with the walker's chain is a walker (see [Bodies](../bodies.md)). Here a child: masses x0.31 and
# lengths x0.70 of the default adult, written by `urdf_variant`; the gait's defaults scale with the body by
# dynamic similarity.

# %%
import tempfile
from pathlib import Path

from kneewalker.control import ComputedTorque
from kneewalker.planning import GaitOptions, optimize_gait
from kneewalker.walker import Biped, Simulator, urdf_variant

adult = Biped.default()
path = urdf_variant(adult.urdf_path, mass_scale=0.31, length_scale=0.70,
                    output=Path(tempfile.mkdtemp()) / "child.urdf")
child = Biped.from_urdf(path)
print(f"{child.total_mass:.1f} kg, leg {child.body.leg_length:.3f} m")

# %%
options = GaitOptions.similar(child)
print(f"Froude-similar step: {options.step_length:.3f} m in {options.step_time:.3f} s")
gait = optimize_gait(child, options)
result = Simulator(child, ComputedTorque(child.dynamics_model(), gait)).run(steps=4)
print(result.steps_completed, "steps; failure:", result.failure)

# %% [markdown]
# A gait file knows the body it was planned for: the adult's gait on the child is refused in one line.

# %%
from kneewalker.walker import BodyMismatchError

adult_gait = optimize_gait(adult)
try:
    Simulator(child, ComputedTorque(child.dynamics_model(), adult_gait))
except BodyMismatchError as error:
    print("refused:", error)
