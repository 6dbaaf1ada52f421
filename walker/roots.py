"""The one bracketing root finder of the walker layer: where a guard's value crosses 0 inside a step."""

from __future__ import annotations

from collections.abc import Callable

#: s: how closely the walk's events (touchdowns, stick-slip switches) are located in time, on both paths.
EVENT_TOLERANCE = 1e-13


def illinois(f: Callable[[float], float], a: float, b: float, fa: float, fb: float, tol: float) -> float:
    """The root of f in [a, b] (fa > 0 >= fb) by the Illinois variant of regula falsi, to ``tol`` in the argument.

    Superlinear on a smooth f, and it never leaves the bracket: what locates touchdowns, stick-slip switches and
    lift-offs on the same RK4 map the walk runs on (the argument is the time into a step, s).
    """
    side = 0
    c = b
    for _ in range(100):
        c = (a * fb - b * fa) / (fb - fa)
        fc = f(c)
        if fc > 0:
            a, fa = c, fc
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            b, fb = c, fc
            if side == 1:
                fa *= 0.5
            side = 1
        if b - a < tol or fc == 0.0:
            break
    return c
