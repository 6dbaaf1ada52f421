# %% [markdown]
# # Plan, simulate and watch a walk
#
# The default walker (an average adult from Winter's tables, in `urdf/kneewalker.urdf`), its periodic gait,
# one of the paper's controllers, and the walk in the Meshcat viewer.

# %%
import numpy as np

from kneewalker.control import SlidingMode
from kneewalker.planning import optimize_gait
from kneewalker.walker import Biped, Simulator

biped = Biped.default()
print(biped.body.name, f"{biped.total_mass:.1f} kg, leg {biped.body.leg_length:.3f} m, "
      f"foot radius {biped.foot_radius:.3f} m")

# %% [markdown]
# The gait: Hermite-Simpson collocation on the CasADi transcription of the Pinocchio model, solved by IPOPT,
# its mesh refined until every segment replays within 1e-5 rad, then fitted by 10th-order polynomials.

# %%
gait = optimize_gait(biped)
print(f"step {gait.step_length:.2f} m in {gait.step_time:.2f} s; {gait.segments} segments; "
      f"replay error {gait.checks.replay_error:.1e} rad; IPOPT {gait.solver.status}")

# %% [markdown]
# The integral sliding-mode controller of the paper tracks it for four steps. A walk that falls would be a
# result too: `result.failure` says why, when and in which step.

# %%
controller = SlidingMode(biped.dynamics_model(), gait)
result = Simulator(biped, controller).run(steps=4)
m = result.metrics()
print(result.steps_completed, "steps;", "failure:", result.failure, "; path:", result.info["backend"])
print("largest error per joint (rad):", np.round(m.max_abs_error, 4))
print("peak torque per joint (N m):", np.round(m.max_abs_torque, 1))

# %%
from kneewalker.viz.plots import simulation_figure

simulation_figure(result, "sliding mode, 4 steps")

# %% [markdown]
# The walk in Meshcat. In a live notebook, `viewer.jupyter_cell()` shows the viewer's own page (served from
# 127.0.0.1); `viewer.static_html(result)` is the same scene as one self-contained page, which works anywhere,
# this documentation included.

# %%
import html

from IPython.display import HTML

from kneewalker.viz import MeshcatViewer

with MeshcatViewer(biped) as viewer:
    live = viewer.jupyter_cell(height=360)  # the live viewer, for a notebook on this machine
    page = viewer.static_html(result)
HTML(f'<div><iframe srcdoc="{html.escape(page)}" width="100%" height="360" style="border:0"></iframe></div>')
