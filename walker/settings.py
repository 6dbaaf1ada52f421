"""How a walk is simulated: the simulator path, the control clock and rate, the floor and the RK4 substeps.

One record, :class:`WalkSettings`, held by :class:`kneewalker.walker.Simulator` and by the study's contexts and
payloads, so that these choices are listed, validated and fingerprinted in one place. It loads neither
Pinocchio nor CasADi.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

from kneewalker.walker import validate
from kneewalker.walker.defaults import DEFAULT_CONTROL_RATE
from kneewalker.walker.errors import InvalidArgumentError
from kneewalker.walker.friction import FrictionCone

#: Simulator paths: "auto" (the compiled closed loop when the controller has a symbolic law, else Python),
#: "compiled", "python" (Pinocchio in the loop) or "virtual-machine" (the compiled path without a C compiler).
Backend = Literal["auto", "compiled", "python", "virtual-machine"]
#: The simulator paths' names, in :data:`Backend`'s order.
BACKENDS: tuple[str, ...] = get_args(Backend)
#: Control clocks: "event" (the controller restarts at the located touchdown) or "fixed" (a digital controller on
#: its own clock, the last torques held from the touchdown to the next tick).
Clock = Literal["event", "fixed"]
#: The control clocks' names, in :data:`Clock`'s order.
CLOCKS: tuple[str, ...] = get_args(Clock)


@dataclass(frozen=True)
class WalkSettings:
    """How every walk of a simulator (or of a study) is run; checked when made.

    Attributes:
        backend: the simulator path (:data:`BACKENDS`).
        clock: the controllers' clock (:data:`CLOCKS`).
        control_rate: Hz, the controllers' update rate (the RK4 step is its period).
        friction: the floor's static Coulomb coefficient; None: the stance foot always rolls (no cone).
        kinetic_friction: the sliding coefficient (default: ``friction``); needs ``friction``.
        substeps: RK4 steps per control period.

    Example:
        >>> WalkSettings(friction=0.6).cone
        FrictionCone(static=0.6, kinetic=0.6)

    Raises:
        InvalidArgumentError: a field out of its range, naming it.
    """

    backend: Backend = "auto"
    clock: Clock = "event"
    control_rate: float = DEFAULT_CONTROL_RATE
    friction: float | None = None
    kinetic_friction: float | None = None
    substeps: int = 1

    def __post_init__(self) -> None:
        validate.choice("backend", self.backend, BACKENDS)
        validate.choice("clock", self.clock, CLOCKS)
        object.__setattr__(self, "control_rate", validate.positive("control_rate", self.control_rate))
        object.__setattr__(self, "substeps", validate.positive_int("substeps", self.substeps))
        if self.friction is None and self.kinetic_friction is not None:
            raise InvalidArgumentError("kinetic_friction needs friction (the static coefficient) as well")
        self.cone  # noqa: B018 - checks the coefficients

    @property
    def cone(self) -> FrictionCone | None:
        """The floor's friction cone (None: the foot always rolls)."""
        return None if self.friction is None else FrictionCone.of(self.friction, self.kinetic_friction)


__all__ = ["BACKENDS", "CLOCKS", "Backend", "Clock", "WalkSettings"]
