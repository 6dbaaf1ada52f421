"""Seeing the walk: matplotlib figures, and the Meshcat browser viewer (from Python, a notebook, or HTML).

The viewer (``MeshcatViewer``, ``write_animation_html``, ``gait_result``, ``ViewerError``) is imported on first
use, so the figures alone do not load Meshcat.
"""

from typing import TYPE_CHECKING

from kneewalker.viz.plots import (
    plot_comparison,
    plot_errors,
    plot_figure_spread,
    plot_gait_tile,
    plot_heatmap,
    plot_simulation,
    plot_steps_vs_limit,
    plot_torques,
    plot_verdict_matrix,
)

_VIEWER = ("MeshcatViewer", "ViewerError", "gait_result", "write_animation_html")

if TYPE_CHECKING:
    from kneewalker.viz.meshcat_viewer import MeshcatViewer, ViewerError, gait_result, write_animation_html


def __getattr__(name: str):
    if name in _VIEWER:
        from kneewalker.viz import meshcat_viewer

        return getattr(meshcat_viewer, name)
    raise AttributeError(f"module 'kneewalker.viz' has no attribute {name!r}")


__all__ = [
    "MeshcatViewer",
    "ViewerError",
    "gait_result",
    "write_animation_html",
    "plot_comparison",
    "plot_errors",
    "plot_figure_spread",
    "plot_gait_tile",
    "plot_heatmap",
    "plot_simulation",
    "plot_steps_vs_limit",
    "plot_torques",
    "plot_verdict_matrix",
]
