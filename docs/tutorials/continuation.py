# %% [markdown]
# # A family of gaits by continuation
#
# Each member starts from a prediction made from the ones before it (a secant in the step's phase, on a mesh
# refined for the errors it predicts).

# %%
from kneewalker.planning import optimize_gaits
from kneewalker.walker import Biped

biped = Biped.default()
family = optimize_gaits(biped, [0.50, 0.55, 0.60, 0.65, 0.70])
for g in family:
    peak = abs(g.grid_T).max()
    print(f"step {g.step_length:.2f} m: {g.segments} segments, peak torque {peak:.0f} N m, "
          f"{100 * g.step_length / g.solver.touchdown_reach:.0f}% of the reach at touchdown")

# %% [markdown]
# The torques grow as the step nears the walker's reach: no step lands further within the joint ranges.

# %%
from matplotlib.figure import Figure

fig = Figure(figsize=(5, 3))
ax = fig.add_subplot()
ax.plot([g.step_length for g in family], [abs(g.grid_T).max() for g in family], "o-")
ax.set_xlabel("step length (m)")
ax.set_ylabel("peak planned torque (N m)")
fig.tight_layout()
fig
