"""Matplotlib figures, headless-safe (Agg canvases, no pyplot state).

* :func:`plot_errors` / :func:`plot_torques`: one axis per joint vs time, impacts marked, limits drawn;
* :func:`plot_simulation`: both side by side;
* :func:`plot_gait_tile`: the gait as a stick-figure tile (paper Fig. 1); :func:`plot_two_domain_gait`: a step over
  double and single support;
* :func:`plot_heatmap`: a robustness map (steps walked over a grid);
* :func:`plot_verdict_matrix` / :func:`plot_figure_spread`: claims and figures over an ensemble of
  configurations.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from kneewalker.walker.files import replace_atomic
from kneewalker.walker.result import JOINTS, SimResult

DPI = 100


def _save(fig: Figure, path: str | Path) -> Path:
    """PNG written atomically (unique temporary name, removed on failure; mode from the umask)."""
    FigureCanvasAgg(fig)
    return replace_atomic(path, lambda tmp: fig.savefig(tmp, dpi=DPI, format="png"), suffix=".png")


def _joint_grid_layout(fig: Figure) -> None:
    """Fixed margins for the 4-row joint grids: as tight as tight_layout here, at a third of its cost."""
    fig.subplots_adjust(left=0.09, right=0.985, top=0.93, bottom=0.07, hspace=0.32, wspace=0.22)


def _mark_impacts(ax, result: SimResult) -> None:
    """The impacts as dashed vertical lines (one collection: a line per impact costs a 20-step figure a fifth of
    its drawing time), a failure as a red one."""
    if result.impacts:
        ax.vlines([e.time for e in result.impacts], 0.0, 1.0, transform=ax.get_xaxis_transform(), colors="0.6",
                  lw=0.8, linestyles="--")
    if result.failure is not None:
        ax.axvline(result.failure.time, color="tab:red", lw=1.0)


def _joint_axes(fig: Figure, column: int, columns: int) -> list:
    """A column of 4 axes, one per joint, on one time axis: its ticks on the bottom axis alone, horizontal grid
    lines only (the impacts' dashed lines mark the time). Ticks, their labels and their grid lines are most of a
    figure's drawing time."""
    top = fig.add_subplot(4, columns, 1 + column)
    axes = [top, *(fig.add_subplot(4, columns, 1 + columns * i + column, sharex=top) for i in range(1, 4))]
    for ax in axes[:-1]:
        ax.tick_params(axis="x", bottom=False, labelbottom=False)
    return axes


def _draw_errors(axes, result: SimResult, label: str | None = None) -> None:
    err = result.error
    for i, ax in enumerate(axes):
        ax.plot(result.t, err[:, i], lw=1.0, label=label)
        _mark_impacts(ax, result)
        ax.set_ylabel(f"{JOINTS[i]}\nerror (rad)", fontsize=8)
        ax.grid(axis="y", alpha=0.3)
    axes[-1].set_xlabel("time (s)")


def _draw_torques(axes, result: SimResult, limits: Sequence[float] | None) -> None:
    for i, ax in enumerate(axes):
        ax.plot(result.t, result.T[:, i], lw=1.0, color="tab:orange")
        _mark_impacts(ax, result)
        if limits is not None and limits[i] is not None and np.isfinite(limits[i]):
            for sign in (-1, 1):
                ax.axhline(sign * limits[i], color="tab:red", lw=0.8, ls=":")
        ax.set_ylabel(f"{JOINTS[i]}\ntorque (N m)", fontsize=8)
        ax.grid(axis="y", alpha=0.3)
    axes[-1].set_xlabel("time (s)")


def _limits(result: SimResult, limits: Sequence[float] | None) -> Sequence[float] | None:
    if limits is not None:
        return limits
    stored = result.info.torque_limits
    return [np.inf if x is None else x for x in stored] if stored else None


def errors_figure(result: SimResult, title: str = "") -> Figure:
    """Tracking error per joint vs time (impacts dashed, failure red): 4 axes, 800 x 800 px."""
    fig = Figure(figsize=(8, 8))
    _draw_errors(_joint_axes(fig, 0, 1), result)
    fig.suptitle(title or "tracking error")
    _joint_grid_layout(fig)
    return fig


def torques_figure(result: SimResult, limits: Sequence[float] | None = None, title: str = "") -> Figure:
    """Joint torques per joint vs time with the limits drawn: 4 axes, 800 x 800 px."""
    fig = Figure(figsize=(8, 8))
    _draw_torques(_joint_axes(fig, 0, 1), result, _limits(result, limits))
    fig.suptitle(title or "joint torques")
    _joint_grid_layout(fig)
    return fig


def simulation_figure(result: SimResult, title: str = "", limits: Sequence[float] | None = None) -> Figure:
    """Errors (left column) and torques (right column), one row per joint: 8 axes, 1200 x 800 px."""
    fig = Figure(figsize=(12, 8))
    _draw_errors(_joint_axes(fig, 0, 2), result)
    _draw_torques(_joint_axes(fig, 1, 2), result, _limits(result, limits))
    m = result.metrics()
    status = "walked" if result.failure is None else f"failed ({result.failure.reason})"
    fig.suptitle(title or f"{result.info.controller}: {status}, {m.steps_completed} steps")
    _joint_grid_layout(fig)
    return fig


def plot_errors(result: SimResult, path: str | Path, title: str = "") -> Path:
    """Save :func:`errors_figure` as PNG.

    Example:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from kneewalker.control import SlidingMode
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped, Simulator
        >>> biped = Biped.default()
        >>> result = Simulator(biped, SlidingMode(biped.dynamics_model(), optimize_gait(biped))).run(steps=1)
        >>> plot_errors(result, Path(tempfile.mkdtemp()) / "errors.png").stat().st_size > 10_000
        True
    """
    return _save(errors_figure(result, title), path)


def plot_torques(result: SimResult, path: str | Path, limits: Sequence[float] | None = None,
                 title: str = "") -> Path:
    """Save :func:`torques_figure` as PNG.

    Example:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from kneewalker.control import ComputedTorque
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped, Simulator
        >>> biped = Biped.default()
        >>> result = Simulator(biped, ComputedTorque(biped.dynamics_model(), optimize_gait(biped))).run(steps=1)
        >>> plot_torques(result, Path(tempfile.mkdtemp()) / "torques.png", limits=[40, 200, 200, 200]).suffix
        '.png'
    """
    return _save(torques_figure(result, limits, title), path)


def plot_simulation(result: SimResult, path: str | Path, title: str = "",
                    limits: Sequence[float] | None = None) -> Path:
    """Save :func:`simulation_figure` as PNG.

    Example:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from kneewalker.control import ComputedTorque
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped, Simulator
        >>> biped = Biped.default()
        >>> result = Simulator(biped, ComputedTorque(biped.dynamics_model(), optimize_gait(biped))).run(steps=1)
        >>> plot_simulation(result, Path(tempfile.mkdtemp()) / "walk.png", title="CTM, 1 step").name
        'walk.png'
    """
    return _save(simulation_figure(result, title, limits), path)


def plot_gait_tile(biped, gait, path: str | Path, frames: int = 12) -> Path:
    """The gait as a stick-figure tile, later moments further right (paper Fig. 1); 1200 x 400 px.

    Example:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> plot_gait_tile(biped, optimize_gait(biped), Path(tempfile.mkdtemp()) / "tile.png", frames=8).name
        'tile.png'
    """
    fig = Figure(figsize=(12, 4))
    ax = fig.add_subplot(1, 1, 1)
    spacing = 0.6
    for k, t in enumerate(np.linspace(0.0, gait.step_time, frames)):
        p = biped.points(gait.q(t), x0=0.0)
        dx = k * spacing - p["hip"][0]
        stance = np.array([p["stance_contact"], p["stance_foot_centre"], p["stance_knee"], p["hip"]])
        swing = np.array([p["hip"], p["swing_knee"], p["swing_foot_centre"], p["swing_foot_lowest"]])
        ax.plot(stance[:, 0] + dx, stance[:, 1], color="tab:blue", lw=2)
        ax.plot(swing[:, 0] + dx, swing[:, 1], color="tab:orange", lw=2)
        ax.plot(p["hip"][0] + dx, p["hip"][1], "o", color="0.2", ms=6)
    ax.axhline(0.0, color="0.3", lw=1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m), frames spread out in time")
    ax.set_ylabel("z (m)")
    ax.set_title(f"planned gait: step {gait.step_length:.2f} m in {gait.step_time:.2f} s "
                 "(stance leg blue, swing leg orange)")
    fig.tight_layout()
    return _save(fig, path)


def plot_two_domain_gait(biped, gait, path: str | Path, frames: int = 8) -> Path:
    """A two-domain step (:class:`kneewalker.planning.two_domain_gait.TwoDomainGait`): stick figures through the step
    with the feet on the ground marked, the torques (the push-off dashed) and both feet's normal forces, double
    support shaded; 1200 x 900 px."""
    ds, ss = gait.double_support, gait.single_support
    t = np.concatenate((ds.t, ss.t))
    q = np.vstack((ds.q, ss.q))
    fig = Figure(figsize=(12, 9))
    tile, torques, forces = (fig.add_subplot(3, 1, k) for k in (1, 2, 3))
    spacing = 1.0
    for k, time in enumerate(np.linspace(0.0, gait.step_time, frames)):
        p = biped.points(np.array([np.interp(time, t, q[:, j]) for j in range(4)]), "relative")
        dx = k * spacing - p["hip"][0]
        both = time <= ds.t[-1]
        stance = np.array([p["stance_contact"], p["stance_foot_centre"], p["stance_knee"], p["hip"]])
        swing = np.array([p["hip"], p["swing_knee"], p["swing_foot_centre"], p["swing_foot_lowest"]])
        tile.plot(stance[:, 0] + dx, stance[:, 1], color="tab:blue", lw=2)
        tile.plot(swing[:, 0] + dx, swing[:, 1], color="tab:orange", lw=2)
        tile.plot(p["stance_contact"][0] + dx, 0.0, "^", color="tab:blue", ms=8)
        if both:
            tile.plot(p["swing_foot_lowest"][0] + dx, 0.0, "^", color="tab:orange", ms=8)
    tile.axhline(0.0, color="0.3", lw=1)
    tile.set_aspect("equal")
    tile.set_title(f"two-domain step: {gait.step_length:.2f} m in {gait.step_time:.2f} s, "
                   f"{100 * gait.double_support_fraction:.0f}% in double support (feet on the ground marked; "
                   "leading leg blue, trailing orange)")
    for j, name in enumerate(JOINTS):
        torques.plot(t, np.concatenate((ds.torque[:, j], ss.torque[:, j])), label=name)
    torques.plot(ds.t, ds.torque[:, 4], "k--", label="push-off (trailing ankle)")
    torques.set_ylabel("torque (N m)")
    torques.legend(loc="best", fontsize=8, ncol=3)
    forces.plot(ds.t, ds.forces[:, 1], color="tab:blue", label="leading foot")
    forces.plot(ss.t, ss.forces[:, 1], color="tab:blue")
    forces.plot(ds.t, ds.forces[:, 3], color="tab:orange", label="trailing foot")
    forces.set_ylabel("normal force (N)")
    forces.set_xlabel("t (s) from the strike")
    forces.legend(loc="best", fontsize=8)
    for ax in (torques, forces):
        ax.axvspan(ds.t[0], ds.t[-1], color="0.9", zorder=0)
    fig.tight_layout()
    return _save(fig, path)


def plot_domain_graph(path: str | Path) -> Path:
    """The walk's hybrid system as drawn from the registered domains (:func:`kneewalker.walker.domains.edges`):
    each domain a box on a circle, "failure" below it, each transition an arrow labelled with its guard
    (kind, foot) and reset map; 1000 x 800 px."""
    from matplotlib.patches import FancyArrowPatch

    from kneewalker.walker.domains import DOMAINS, edges

    names = list(DOMAINS)
    angles = np.pi / 2 + 2 * np.pi * np.arange(len(names)) / len(names)
    place = {name: np.array([np.cos(a), np.sin(a)]) for name, a in zip(names, angles, strict=True)}
    place["failure"] = np.array([0.0, -1.35])  # below the circle: the arcs between domains keep its middle
    labels: dict[tuple[str, str], list[str]] = {}
    for edge in edges():
        reset = "" if edge.guard.reset == "none" else f" / {edge.guard.reset}"
        labels.setdefault((edge.source, edge.target), []).append(f"{edge.guard.kind} ({edge.guard.foot}){reset}")
    fig = Figure(figsize=(10, 8))
    ax = fig.add_subplot(1, 1, 1)
    for (source, target), text in labels.items():
        a, b = place[source], place[target]
        label = "\n".join(text)
        if source == target:  # a loop outside the circle
            across = 0.09 * np.array([-a[1], a[0]])
            ax.add_patch(FancyArrowPatch(a * 1.12 + across, a * 1.12 - across, connectionstyle="arc3,rad=-2.5",
                                         arrowstyle="-|>", mutation_scale=14, color="0.35"))
            ax.text(*(a * 1.62), label, ha="center", va="center", fontsize=8, color="0.15")
            continue
        bend = 0.0 if target == "failure" else 0.25
        ax.add_patch(FancyArrowPatch(a, b, connectionstyle=f"arc3,rad={bend}", arrowstyle="-|>", mutation_scale=14,
                                     color="0.35", shrinkA=28, shrinkB=28))
        control = 0.5 * (a + b) + bend * np.array([b[1] - a[1], a[0] - b[0]])  # matplotlib's arc3 control point
        t = 0.5 if target == "failure" else 0.35  # labels nearer their sources: the two arcs of a pair stay apart
        spot = (1 - t) ** 2 * a + 2 * t * (1 - t) * control + t**2 * b
        ax.text(*spot, label, ha="center", va="center", fontsize=8, color="0.15",
                bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 1})
    for name, where in place.items():
        ax.text(*where, name, ha="center", va="center", fontsize=11, weight="bold",
                bbox={"boxstyle": "round,pad=0.5", "facecolor": "mistyrose" if name == "failure" else "aliceblue",
                      "edgecolor": "0.3"})
    ax.set_xlim(-1.8, 1.8)
    ax.set_ylim(-1.6, 1.8)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title("the walk's contact domains: guards (kind, foot) / reset maps")
    fig.tight_layout()
    return _save(fig, path)


def plot_heatmap(values: np.ndarray, x_values: Sequence[float], y_values: Sequence[float], path: str | Path,
                 *, x_label: str, y_label: str, title: str, value_label: str = "steps walked") -> Path:
    """A grid of values (rows = y, columns = x) as an annotated heatmap; 800 x 600 px.

    Example:
        >>> import tempfile
        >>> from pathlib import Path
        >>> import numpy as np
        >>> steps = np.array([[0, 4, 4], [0, 2, 4]])  # rows: plants; columns: ankle limits
        >>> plot_heatmap(steps, [10.0, 30.0, 50.0], [1.0, 1.1], Path(tempfile.mkdtemp()) / "map.png",
        ...              x_label="ankle limit, N m", y_label="mass scale", title="steps walked").name
        'map.png'
    """
    values = np.asarray(values, dtype=float)
    fig = Figure(figsize=(8, 6))
    ax = fig.add_subplot(1, 1, 1)
    image = ax.imshow(values, origin="lower", aspect="auto", cmap="viridis")
    if values.size <= 400:  # numbers in the cells while they stay legible; the colour bar beyond
        for i in range(values.shape[0]):
            for j in range(values.shape[1]):
                if np.isfinite(values[i, j]):
                    ax.text(j, i, f"{values[i, j]:g}", ha="center", va="center", fontsize=7, color="w")
    stride = max(1, len(x_values) // 20), max(1, len(y_values) // 20)  # at most about 20 tick labels an axis
    ax.set_xticks(range(0, len(x_values), stride[0]), [f"{x:g}" for x in x_values][::stride[0]], rotation=45,
                  fontsize=8)
    ax.set_yticks(range(0, len(y_values), stride[1]), [f"{y:g}" for y in y_values][::stride[1]], fontsize=8)
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    ax.set_title(title)
    fig.colorbar(image, ax=ax, label=value_label)
    fig.tight_layout()
    return _save(fig, path)


def plot_comparison(results: dict[str, SimResult], path: str | Path, title: str = "") -> Path:
    """Tracking error per joint of several runs overlaid; 800 x 800 px.

    Example:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from kneewalker.control import ComputedTorque, SlidingMode
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped, Simulator
        >>> biped = Biped.default()
        >>> gait = optimize_gait(biped)
        >>> runs = {name: Simulator(biped, law(biped.dynamics_model(), gait)).run(steps=1)
        ...         for name, law in (("CTM", ComputedTorque), ("SMC", SlidingMode))}
        >>> plot_comparison(runs, Path(tempfile.mkdtemp()) / "compare.png").name
        'compare.png'
    """
    fig = Figure(figsize=(8, 8))
    axes = _joint_axes(fig, 0, 1)
    for label, result in results.items():
        _draw_errors(axes, result, label)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    _joint_grid_layout(fig)
    return _save(fig, path)


def plot_steps_vs_limit(curves: dict[str, tuple[Sequence[float], Sequence[int]]], peak: float, path: str | Path,
                        *, steps: int, x_label: str = "ankle torque limit (N m)") -> Path:
    """Steps completed vs ankle torque limit, one line per controller, the unlimited peak marked; 800 x 500 px.

    Example:
        >>> import tempfile
        >>> from pathlib import Path
        >>> curves = {"ctm": ([1.0, 0.5, 0.0], [4, 4, 0]), "smc": ([1.0, 0.5, 0.0], [4, 2, 0])}  # fraction, steps
        >>> plot_steps_vs_limit(curves, 1.0, Path(tempfile.mkdtemp()) / "sweep.png", steps=4).name
        'sweep.png'
    """
    fig = Figure(figsize=(8, 5))
    ax = fig.add_subplot(1, 1, 1)
    for label, (limits, walked) in curves.items():
        order = np.argsort(limits)
        ax.plot(np.asarray(limits)[order], np.asarray(walked)[order], "o-", label=label.upper())
    ax.axvline(peak, color="0.5", ls="--", lw=1, label="unlimited peak")
    ax.set_xlabel(x_label)
    ax.set_ylabel(f"steps completed (of {steps})")
    ax.set_ylim(-0.2, steps + 0.2)
    ax.set_yticks(range(0, steps + 1, max(1, steps // 10)))
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return _save(fig, path)


def plot_zero_dynamics_walk(result: SimResult, constraints, path: str | Path, title: str = "") -> Path:
    """A walk under virtual constraints: its phase portrait, the outputs and the torques; 1200 x 450 px.

    Args:
        result: the walk (absolute coordinates).
        constraints: the :class:`kneewalker.walker.virtual_constraints.VirtualConstraints` it enforces.
    """
    c, span = constraints.phase_weights, constraints.span
    theta = result.q @ c
    theta_dot = result.v @ c
    y = np.abs(constraints.output(result.q, result.v)[0]).max(axis=1)
    fig = Figure(figsize=(12, 4.5))
    ax = fig.add_subplot(1, 3, 1)
    steps = result.step_slices()
    for k, rows in enumerate(steps):
        late = k / max(1, len(steps) - 1)  # 0 for the first step, 1 for the last
        ax.plot(theta[rows], theta_dot[rows], lw=1.0, color=(0.9 * late, 0.2, 1.0 - 0.9 * late))
    ax.axvline(constraints.theta_start, color="0.6", ls="--", lw=0.8)
    ax.axvline(constraints.theta_end, color="0.6", ls="--", lw=0.8)
    ax.set_xlabel("phase theta = c . q (rad)")
    ax.set_ylabel("d theta / dt (rad/s)")
    ax.set_title(f"phase portrait, {result.steps_completed} steps (early blue to late red)", fontsize=9)
    ax.grid(alpha=0.3)
    ax = fig.add_subplot(1, 3, 2)
    ax.semilogy(result.t, np.maximum(y, 1e-12), lw=0.8)
    _mark_impacts(ax, result)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("max |y| (rad)")
    ax.set_title(f"virtual-constraint outputs (theta span {span:.3f} rad)", fontsize=9)
    ax.grid(alpha=0.3)
    ax = fig.add_subplot(1, 3, 3)
    for i in range(4):
        ax.plot(result.t, result.T[:, i], lw=0.8, label=JOINTS[i])
    ax.set_xlabel("time (s)")
    ax.set_ylabel("torque (N m)")
    ax.set_title("joint torques (the ankle's is 0)", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.subplots_adjust(left=0.06, right=0.99, top=0.86, bottom=0.12, wspace=0.3)
    return _save(fig, path)


#: Colours of the claim verdicts in :func:`plot_verdict_matrix`.
VERDICT_COLOURS = {"agrees": "#2e7d32", "differs": "#c62828", "not tested": "#9e9e9e"}


def plot_verdict_matrix(verdicts: Sequence[Sequence[str]], claims: Sequence[str], configurations: Sequence[str],
                        path: str | Path, title: str = "the paper's claims over the ensemble") -> Path:
    """Claims (rows) x configurations (columns), each cell coloured by its verdict (:data:`VERDICT_COLOURS`).

    Example:
        >>> import tempfile
        >>> from pathlib import Path
        >>> verdicts = [["agrees", "agrees"], ["differs", "not tested"]]  # claims x configurations
        >>> plot_verdict_matrix(verdicts, ["walks", "no step"], ["paper", "absolute"],
        ...                     Path(tempfile.mkdtemp()) / "verdicts.png").name
        'verdicts.png'
    """
    rows, cols = len(claims), len(configurations)
    fig = Figure(figsize=(4.5 + 0.42 * cols, 1.8 + 0.36 * rows))
    ax = fig.add_subplot(1, 1, 1)
    for i, row in enumerate(verdicts):
        for j, verdict in enumerate(row):
            ax.add_patch(_rectangle(j, i, VERDICT_COLOURS.get(verdict, "white")))
    ax.set_xlim(0, cols)
    ax.set_ylim(rows, 0)
    ax.set_xticks(np.arange(cols) + 0.5, [f"{j}: {c}" for j, c in enumerate(configurations)], rotation=60,
                  ha="right", fontsize=7)
    ax.set_yticks(np.arange(rows) + 0.5, [c if len(c) <= 70 else c[:67] + "..." for c in claims], fontsize=7)
    ax.set_title(title, fontsize=9)
    from matplotlib.patches import Patch

    ax.legend(handles=[Patch(color=c, label=v) for v, c in VERDICT_COLOURS.items()], fontsize=7, ncol=3,
              loc="lower left", bbox_to_anchor=(0.0, 1.04), frameon=False)
    fig.tight_layout()
    return _save(fig, path)


def _rectangle(x: float, y: float, colour: str):
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), 1, 1, facecolor=colour, edgecolor="white", linewidth=1.5)


def plot_figure_spread(figures: dict[str, Sequence[float]], configurations: Sequence[str], path: str | Path,
                       title: str = "headline figures over the ensemble") -> Path:
    """One small panel per figure: its value (x, in its own unit) in each configuration (y, by index), the first
    configuration drawn as a diamond and its value as a dashed line; non-finite values (a run that fell) left out.

    Example:
        >>> import tempfile
        >>> from pathlib import Path
        >>> figures = {"peak torque, N m": [102.0, 98.5, 110.2], "SMC / CTM error": [9.1, 8.7, 12.0]}
        >>> plot_figure_spread(figures, ["paper", "fit", "mesh"], Path(tempfile.mkdtemp()) / "spread.png").name
        'spread.png'
    """
    names = list(figures)
    columns = 2
    rows = int(np.ceil(len(names) / columns))
    n = len(configurations)
    fig = Figure(figsize=(10.0, 0.9 + rows * (0.5 + 0.12 * n) + 0.16 * n))
    colours = _colours(n)
    for k, name in enumerate(names):
        ax = fig.add_subplot(rows, columns, k + 1)
        values = np.asarray(figures[name], float)
        lo, hi = (np.nanmin(values), np.nanmax(values)) if np.isfinite(values).any() else (0.0, 1.0)
        ax.hlines(np.arange(n), lo, hi, color="0.9", lw=0.6, zorder=0)
        for j, value in enumerate(values):
            if np.isfinite(value):
                ax.scatter(value, j, color=colours[j], s=40 if j == 0 else 18, marker="D" if j == 0 else "o",
                           zorder=2)
        if np.isfinite(values[0]):
            ax.axvline(values[0], color="0.4", lw=0.8, ls="--", zorder=1)
        ax.set_ylim(n - 0.5, -0.5)
        ax.set_yticks(np.arange(n), [str(j) for j in range(n)], fontsize=6)
        ax.tick_params(axis="x", labelsize=7)
        ax.set_title(name, fontsize=8)
    key = "   ".join(f"{j}: {c}" for j, c in enumerate(configurations))
    fig.suptitle(title, fontsize=10)
    fig.text(0.01, 0.005, "\n".join(textwrap.wrap("configurations: " + key, 170)), fontsize=6.5, va="bottom")
    fig.tight_layout(rect=(0, 0.04, 1, 0.97))
    return _save(fig, path)


def _colours(n: int) -> list:
    from matplotlib import colormaps

    cmap = colormaps["tab20"]
    return [cmap(i % 20) for i in range(n)]


def plot_gait_profile(profiles: dict, path: str | Path, title: str = "") -> Path:
    """A gait's stride over the normative band: thigh angle, knee flexion (deg), hip and knee extensor moments
    (N m/kg) against % of the gait cycle, the class's mean +- 1 sd shaded, the walker in each mapping.

    Args:
        profiles: mapping name ("time", "phase") -> :class:`kneewalker.planning.human.GaitProfile`.
    """
    from kneewalker.planning.human import PERCENT

    fig = Figure(figsize=(11, 7))
    first = next(iter(profiles.values()))
    names = [c.name for c in (*first.angles, *first.moments)]
    styles = {"time": dict(color="tab:orange", ls="--", lw=1.3), "phase": dict(color="tab:blue", lw=1.8)}
    for k, name in enumerate(names):
        ax = fig.add_subplot(2, 2, k + 1)
        norm = (*first.angles, *first.moments)[k]
        ax.fill_between(PERCENT, norm.mean - norm.sd, norm.mean + norm.sd, color="0.85", label="human mean +- 1 sd")
        ax.plot(PERCENT, norm.mean, color="0.45", lw=1.0)
        for mapping, profile in profiles.items():
            curve = (*profile.angles, *profile.moments)[k]
            ax.plot(PERCENT, curve.walker, label=f"walker, {mapping}-normalised (RMS {curve.rms:.3g})",
                    **styles.get(mapping, {}))
        ax.set_title(name + (" (deg)" if k < 2 else " (N m/kg, + extensor)"), fontsize=9)
        ax.set_xlabel("% of the gait cycle (leg A touches down at 0)", fontsize=8)
        ax.legend(fontsize=7)
    fig.suptitle(title or f"the stride against the '{first.speed_class.replace('_', ' ')}' class: GPS "
                 + ", ".join(f"{p.gps:.1f} deg ({m})" for m, p in profiles.items()), fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return _save(fig, path)


def plot_human_tradeoff(points, path: str | Path, title: str = "what human-likeness costs") -> Path:
    """The gait profile score (deg, phase- and time-normalised) against the torque effort ((N m)^2) of gaits planned
    at rising weights of the human cost, and the peak stance-knee torque per kg; ``points``:
    :class:`kneewalker.planning.tradeoff.TradeoffPoint` s."""
    fig = Figure(figsize=(10, 4))
    effort = [p.torque_effort for p in points]
    ax = fig.add_subplot(1, 2, 1)
    ax.plot(effort, [p.gps_phase for p in points], "o-", label="phase-normalised")
    ax.plot(effort, [p.gps_time for p in points], "s--", label="time-normalised")
    for p in points:
        ax.annotate(f"w={p.weight:g}", (p.torque_effort, p.gps_phase), fontsize=7, textcoords="offset points",
                    xytext=(4, 4))
    ax.set_xlabel("torque effort: mean |T|^2 over the step, (N m)^2")
    ax.set_ylabel("gait profile score, deg (thigh, knee)")
    ax.legend(fontsize=8)
    ax = fig.add_subplot(1, 2, 2)
    ax.plot([p.gps_phase for p in points], [p.peak_knee_per_kg for p in points], "o-")
    ax.set_xlabel("gait profile score, phase-normalised, deg")
    ax.set_ylabel("peak stance-knee torque, N m/kg")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    return _save(fig, path)


def plot_friction_floors(section: dict, path: str | Path) -> Path:
    """Steps walked and slip against the floor's friction, per controller and gait (``results["future_work"]``).

    Left: steps walked of the section's steps on each floor, the bisection's smallest walking mu marked; right:
    the stance feet's total slip (mm, log scale) on the floors where it slid.
    """
    fig = Figure(figsize=(11, 4.2))
    steps_ax, slip_ax = fig.subplots(1, 2)
    curves: dict[tuple[str, str], list[dict]] = {}
    for run in section["floor_runs"]:
        curves.setdefault((run["controller"], run["gait"]), []).append(run)
    thresholds = {(t["controller"], t["gait"]): t for t in section["thresholds"]}
    palette = {"ctm": "tab:blue", "smc": "tab:red", "qp": "tab:orange", "hzd": "tab:green", "hzd-smc": "tab:purple"}
    for (controller, gait), runs in curves.items():
        colour = palette.get(controller, "0.3")
        runs = sorted(runs, key=lambda r: r["friction"])
        mu = [r["friction"] for r in runs]
        style = "--" if "planned" in gait else "-"
        label = f"{controller.upper()} ({gait})"
        steps_ax.plot(mu, [r["steps_completed"] for r in runs], style, marker="o", color=colour, label=label)
        t = thresholds.get((controller, gait))
        if t is not None and t["walks_at"] is not None:
            steps_ax.axvline(t["walks_at"], color=colour, linestyle=":", linewidth=1.0)
        slid = [(r["friction"], 1000.0 * r["slip_distance"]) for r in runs if r["slip_distance"] > 0]
        if slid:
            slip_ax.semilogy(*zip(*slid, strict=True), style, marker="o", color=colour, label=label)
    steps_ax.set_xlabel("floor friction mu (= mu_k)")
    steps_ax.set_ylabel(f"steps walked (of {section['steps']})")
    steps_ax.set_title("steps walked (QP = CTM: no limit binds); dotted: the bisection's smallest walking mu",
                       fontsize=9)
    slip_ax.set_xlabel("floor friction mu (= mu_k)")
    slip_ax.set_ylabel("total slip of the stance feet, mm")
    slip_ax.set_title("slip", fontsize=9)
    steps_ax.legend(fontsize=7, loc="lower right")
    fig.suptitle("feet that slip: the paper's controllers, the passive-ankle ones (solid), and a gait planned inside "
                 "the cone (dashed)")
    fig.tight_layout()
    return _save(fig, path)
