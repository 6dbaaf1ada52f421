"""The one classical Runge-Kutta step of the walker layer, for numpy arrays and CasADi expressions alike.

Every stepper of a contact domain is this step on the domain's rates (:mod:`kneewalker.walker.domains`): the
numpy integrator (:class:`kneewalker.walker.integrator.PlantIntegrator`) and the compiled closed loop
(:mod:`kneewalker.walker.compiled`) call the same function, so the two paths take the same stages in the same
order. It uses only ``+`` and ``*`` on the state, which numpy arrays and CasADi ``SX`` share.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

State = TypeVar("State")


def rk4_step(rate: Callable[[State], State], x: State, h, k1: State | None = None) -> State:
    """One classical RK4 step of ``x' = rate(x)`` over ``h`` (s), the rates held autonomous (a torque held).

    Args:
        rate: the state's time derivative at a state (same type and size as ``x``).
        x: the state at the step's start.
        h: the step, s (a number, or a CasADi symbol).
        k1: ``rate(x)`` when the caller has it already (it also wanted what came with it, e.g. a contact force).
    """
    if k1 is None:
        k1 = rate(x)
    k2 = rate(x + (0.5 * h) * k1)
    k3 = rate(x + (0.5 * h) * k2)
    k4 = rate(x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


def rk4_step_in_time(rate: Callable[[float, State], State], t: float, x: State, h: float) -> State:
    """One classical RK4 step of ``x' = rate(t, x)`` from time t (s) over h (s): rates that vary within the step
    (a torque interpolated in time). Same stages as :func:`rk4_step`, at t, t + h/2, t + h/2 and t + h."""
    k1 = rate(t, x)
    k2 = rate(t + 0.5 * h, x + (0.5 * h) * k1)
    k3 = rate(t + 0.5 * h, x + (0.5 * h) * k2)
    k4 = rate(t + h, x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
