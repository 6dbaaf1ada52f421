"""The bounds of the command line's own arguments, and the table of every argument bound the docs site shows.

The walker's bounds live in :mod:`kneewalker.walker.validate`; the two below are the command line's alone.
"""

from __future__ import annotations

from kneewalker.walker import validate

#: The largest TCP port the viewer may be asked to listen on.
MAX_PORT = 65535
#: The largest plant mass scale ``--mass-scale`` takes.
MAX_MASS_SCALE = 10.0


def limits_table() -> str:
    """The argument bounds every command and function checks before any work (markdown), from the one place that
    holds them, :mod:`kneewalker.walker.validate`."""
    v = validate
    rows = [
        ("steps of a walk (`simulate --steps`, `Simulator.run`, sweep cells)", f"1 to {v.MAX_STEPS:,}"),
        ("steps of a gait replay (`view --steps`)", f"1 to {v.MAX_VIEW_STEPS:,}"),
        ("collocation segments (`gait --segments`)", f"4 to {v.MAX_SEGMENTS:,}"),
        ("cells of a robustness map (controllers x limits x scales)", f"{v.MAX_CELLS:,}"),
        ("local workers (`--workers`)", f"1 to {v.MAX_WORKERS:,}"),
        ("controller natural frequency (`--omega-n`, `omega_n=`)", f"(0, {v.MAX_OMEGA_N:,.0f}] rad/s"),
        ("gait step time / step length", f"[{v.MIN_STEP_TIME:g}, {v.MAX_STEP_TIME:g}] s as options, "
                                         f"(0, {v.MAX_STEP_TIME:g}] s in files / (0, {v.MAX_STEP_LENGTH:g}] m"),
        ("mass scale (`--mass-scale`)", f"(0, {MAX_MASS_SCALE:g}]"),
        ("floor friction (`--friction`, `--kinetic-friction`, `friction=`)", "finite, >= 0; kinetic <= static"),
        ("human cost weights (`gait --human-weight(s)`, `--moment-weight`, `human_weight=`, `moment_weight=`)",
         f"0 to {v.MAX_HUMAN_WEIGHT:g}"),
        ("double support's share of a step (`gait --double-support`, free with `--free-duration`)",
         f"{v.MIN_DOUBLE_SUPPORT:g} to {v.MAX_DOUBLE_SUPPORT:g}"),
        ("viewer port (`--port`)", f"1 to {MAX_PORT}"),
        ("input file (gait, result, sweep cells)", f"{v.MAX_INPUT_BYTES // 2**20} MiB, UTF-8 JSON"),
        ("URDF file", f"{v.MAX_URDF_BYTES // 2**20} MiB, UTF-8; numbers finite; names unique; meshes local files"),
    ]
    return "\n".join(["| what | bound |", "|---|---|", *(f"| {what} | {bound} |" for what, bound in rows)])


__all__ = ["MAX_MASS_SCALE", "MAX_PORT", "limits_table"]
