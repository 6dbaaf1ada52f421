"""Seeing the walk: matplotlib figures, and the Meshcat browser viewer."""

from kneewalker.viz.plots import (
    plot_comparison,
    plot_errors,
    plot_gait_tile,
    plot_heatmap,
    plot_simulation,
    plot_steps_vs_limit,
    plot_torques,
)

__all__ = [
    "plot_comparison",
    "plot_errors",
    "plot_gait_tile",
    "plot_heatmap",
    "plot_simulation",
    "plot_steps_vs_limit",
    "plot_torques",
]
