"""What every contact domain of the walk is: its state, its dynamics in numpy and CasADi, its forces and guards.

A *domain* is one continuous phase of the hybrid system (FROST's word): which feet are on the ground and how
(rolling, sliding). The walk is a directed graph of domains (:mod:`kneewalker.walker.domains.graph`): a guard
ends a domain, and a reset map (an impact, a relabeling, or nothing at all) carries the state into the domain that
follows. Each domain is one class, as a contact is one class in Crocoddyl; adding one means that class and its
registration in :data:`kneewalker.walker.domains.graph.DOMAINS`.

States are relative coordinates (:mod:`kneewalker.walker.biped`), with what the domain adds after them. Numerically a
domain may integrate another form of its state (its ``lift``: the rolling domains integrate the floating
model's state, on which their constraint is linear), and RK4 (:func:`kneewalker.walker.rk4.rk4_step`) runs on
that form; symbolically the rates are on the relative state itself.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

from kneewalker.walker.biped import Biped, BipedData
from kneewalker.walker.errors import InvalidArgumentError

#: What ends a domain: the swing foot reaching the ground, a foot's normal force reaching 0, the reaction leaving
#: the friction cone, a sliding foot's slip rate crossing 0.
GuardKind = Literal["touchdown", "liftoff", "cone exit", "stick"]


@dataclass(frozen=True)
class Guard:
    """One way a domain ends.

    Attributes:
        kind: what is watched (:data:`GuardKind`).
        foot: which foot it is about: "stance" or "swing" (the chain's labels in this domain).
        target: the domain entered (its registered name), or "failure" when the walk ends there.
        reset: the map that carries the state across: "impact" (a strike, then the legs relabeled), "none" (the
            state is continuous), "slide" (the slip coordinates start at 0) or "stick" (they are dropped).
    """

    kind: GuardKind
    foot: Literal["stance", "swing"]
    target: str
    reset: Literal["impact", "none", "slide", "stick"]


class ContactDomain(ABC):
    """One continuous phase of the walk: the feet on the ground and how they move there.

    Attributes:
        name: the registered name ("rolling", "sliding", "double support").
        feet: the feet on the ground, in the order of :meth:`forces` ("stance", then "swing").
        torque_size: the torques the domain takes, N m (4: ankle, stance knee, hip, swing knee; 5 in double
            support, the swing foot's ankle last).
        state_size: the relative state's size (8: q, v; more where the domain adds coordinates).
        degrees_of_freedom: of the constrained motion.
        guards: how the domain ends (:class:`Guard`).
    """

    name: ClassVar[str]
    feet: ClassVar[tuple[str, ...]]
    torque_size: ClassVar[int] = 4
    state_size: ClassVar[int] = 8
    degrees_of_freedom: ClassVar[int]
    guards: ClassVar[tuple[Guard, ...]]

    # ------------------------------------------------------------------ numpy (Pinocchio)
    def lift(self, plant: Biped, x: np.ndarray) -> np.ndarray:
        """The form of the relative state ``x`` that RK4 integrates (default: ``x`` itself)."""
        return x

    def lower(self, plant: Biped, y: np.ndarray) -> np.ndarray:
        """The relative state of an integrated ``y`` (the inverse of :meth:`lift`)."""
        return y

    @abstractmethod
    def rates(self, plant: Biped, data: BipedData, y: np.ndarray, T: np.ndarray) -> np.ndarray:
        """The time derivative of the integrated state ``y`` under the torques T held (N m)."""

    def rate_function(self, plant: Biped, data: BipedData, T: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        """:meth:`rates` as a function of ``y`` alone, T held: what RK4 calls at each stage (a domain on the hot
        path binds what it needs once here)."""
        return lambda y: self.rates(plant, data, y, T)

    def rates_and_forces(self, plant: Biped, data: BipedData, y: np.ndarray, T: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`rates` and the contact forces at ``y`` (a domain that has both from one solve overrides it)."""
        return self.rates(plant, data, y, T), self.forces(plant, data, self.lower(plant, y), T)

    @abstractmethod
    def forces(self, plant: Biped, data: BipedData, x: np.ndarray, T: np.ndarray) -> np.ndarray:
        """(F_t, F_n) in N of each foot in :attr:`feet`, at the relative state x under T, one after the other."""

    def normal_force(self, forces: np.ndarray, foot: str) -> float:
        """The normal force (N) on ``foot`` ("stance" or "swing") out of :meth:`forces`' vector: a lift-off guard's
        value (InvalidArgumentError for a foot not on the ground in this domain)."""
        if foot not in self.feet:
            raise InvalidArgumentError(f"the {self.name} domain has no {foot!r} foot on the ground "
                                       f"(it has {', '.join(self.feet)})")
        return float(forces[2 * self.feet.index(foot) + 1])

    # ------------------------------------------------------------------ CasADi
    @abstractmethod
    def symbolic_rates(self, symbolic: Any, x, T, inertias):
        """The relative state's time derivative as CasADi expressions (``symbolic``: the plant's
        :class:`kneewalker.walker.rolling.RollingSymbolic`; ``inertias`` its inertial parameters)."""

    @abstractmethod
    def symbolic_forces(self, symbolic: Any, x, T, inertias):
        """:meth:`forces` as CasADi expressions."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class FloatingStateDomain(ContactDomain):
    """A domain that integrates the floating model's state ``(q_f, v_f) = (E q + c, E v)`` (12,) instead of the
    relative one: the stance disc's rolling is linear in it with a constant Jacobian, so RK4's linear combinations
    of constrained accelerations keep it exactly, and each stage is one Pinocchio call without conversions."""

    def lift(self, plant: Biped, x: np.ndarray) -> np.ndarray:
        return self.lift_parts(plant, x[:4], x[4:8])

    def lower(self, plant: Biped, y: np.ndarray) -> np.ndarray:
        return np.concatenate(self.parts(y))

    @staticmethod
    def lift_parts(plant: Biped, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The integrated state of relative q (rad) and v (rad/s) given apart."""
        qf, vf = plant.to_floating(q, v)
        return np.concatenate((qf, vf))

    @staticmethod
    def parts(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Relative (q, v) of an integrated state, as views (no copy)."""
        return y[2:6], y[8:12]
