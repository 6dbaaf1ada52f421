"""The controllers the study knows: one registry, read by the CLI, the scenarios, the sweep and the ensemble.

A controller is its class (:mod:`kneewalker.control`'s ``reset()`` + ``torque(t, q, v)``) plus one
:func:`register_controller` call, which gives its name on the command line, its title, its default settings and
what it needs of a gait. The paper's three and the two passive-ankle controllers are registered here. A package
can register its own through the ``kneewalker.controllers`` entry-point group: each entry point names a
:class:`ControllerEntry`, loaded the first time the registry is read, so that ``kneewalker simulate --controller``
and ``kneewalker sweep --controllers`` offer it.

Example:
    >>> from kneewalker.study.controllers import controller_entry, controller_names
    >>> controller_names()[:3]
    ('ctm', 'smc', 'qp')
    >>> controller_entry("smc").settings["omega_n"]
    15.0
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from types import MappingProxyType
from typing import Any

import numpy as np

from kneewalker.control import ComputedTorque, SlidingMode, TorqueQP
from kneewalker.control.hybrid_zero_dynamics import HybridZeroDynamics
from kneewalker.control.super_twisting import SuperTwistingHZD
from kneewalker.study.records import PAPER_SMC_EPSILON
from kneewalker.walker.errors import InvalidArgumentError
from kneewalker.walker.virtual_constraints import VirtualConstraints

#: The entry-point group a package registers its controllers under (each entry point: a :class:`ControllerEntry`).
ENTRY_POINT_GROUP = "kneewalker.controllers"
#: N m: the largest ankle torque a gait's grid may hold and still count as a passive-ankle gait.
PASSIVE_ANKLE_TOLERANCE = 1e-9
_NAME = re.compile(r"[a-z][a-z0-9-]*")


def passive_ankle_constraints(gait) -> VirtualConstraints:
    """The virtual constraints of a passive-ankle gait, or InvalidArgumentError saying what is missing."""
    if getattr(gait, "double_support", None) is not None:
        raise InvalidArgumentError("hybrid zero dynamics is a single-support controller: its virtual constraints "
                                   "and zero dynamics are those of one foot on the ground, and this gait has double "
                                   "support (plan a one-domain gait with `kneewalker gait --hzd`)")
    constraints = getattr(gait, "virtual_constraints", None)
    if constraints is None:
        raise InvalidArgumentError("the hzd controller needs a gait with virtual constraints: plan one with "
                                   "`kneewalker gait --hzd` (this gait has none)")
    ankle = float(np.abs(gait.grid_T[:, 0]).max())
    if ankle > PASSIVE_ANKLE_TOLERANCE:
        raise InvalidArgumentError(f"the hzd controller needs a passive-ankle gait; this gait's ankle torque "
                                   f"reaches {ankle:.3g} N m")
    return constraints


@dataclass(frozen=True)
class ControllerEntry:
    """One registered controller.

    Attributes:
        name: its name on the command line and in results (lower case, digits and hyphens: "ctm", "hzd-smc").
        title: what it is, in words ("computed torque").
        factory: the class (or a function) that makes it: ``factory(dynamics, gait, **settings)``, or with
            ``passive_ankle``, ``factory(dynamics, constraints, reference=gait, **settings)``; ``dynamics`` is the
            walker's model in absolute coordinates (:meth:`kneewalker.walker.Biped.dynamics_model`).
        settings: its default keyword arguments (gains: ``omega_n`` in rad/s...), as the study sets them.
        passive_ankle: it tracks the virtual constraints of a passive-ankle gait (the ankle unpowered).
        takes_torque_limits: ``factory`` also takes ``torque_limits=`` ((4,) N m), as the torque QP does.

    Example:
        >>> from kneewalker.control import ComputedTorque
        >>> class SoftTorque(ComputedTorque):  # a user's controller: computed torque, softer by default
        ...     pass
        >>> entry = register_controller(ControllerEntry("soft-ctm", "soft computed torque", SoftTorque,
        ...                                             {"omega_n": 20.0}))
        >>> "soft-ctm" in controller_names()
        True
        >>> unregister_controller("soft-ctm")
    """

    name: str
    title: str
    factory: Callable[..., Any]
    settings: Mapping[str, Any] = field(default_factory=dict)
    passive_ankle: bool = False
    takes_torque_limits: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME.fullmatch(self.name):
            raise InvalidArgumentError(f"a controller's name must be lower case letters, digits and hyphens, "
                                       f"starting with a letter; got {self.name!r}")
        if not callable(self.factory):
            raise InvalidArgumentError(f"controller {self.name!r}: factory must be a class or a function, got "
                                       f"{type(self.factory).__name__}")
        object.__setattr__(self, "settings", MappingProxyType(dict(self.settings)))

    def build(self, dynamics, gait, settings: Mapping[str, Any], torque_limits: np.ndarray | None = None):
        """The controller of ``dynamics`` tracking ``gait`` with ``settings`` (these defaults, overridden)."""
        kwargs = dict(settings)
        if self.takes_torque_limits:
            kwargs["torque_limits"] = torque_limits
        if self.passive_ankle:
            return self.factory(dynamics, passive_ankle_constraints(gait), reference=gait, **kwargs)
        return self.factory(dynamics, gait, **kwargs)


_REGISTRY: dict[str, ControllerEntry] = {}
_entry_points_loaded = False


def register_controller(entry: ControllerEntry, *, replace: bool = False) -> ControllerEntry:
    """Add ``entry`` to the registry (``replace``: over an entry of the same name); returns it.

    Raises:
        InvalidArgumentError: not a :class:`ControllerEntry`, or its name is taken (and not ``replace``).

    Example:
        >>> from kneewalker.control import SlidingMode
        >>> from kneewalker.study.controllers import ControllerEntry, controller_entry, unregister_controller
        >>> entry = register_controller(ControllerEntry("smc-wide", "sliding mode, wider boundary layer", SlidingMode,
        ...                                             {**controller_entry("smc").settings, "epsilon": 2.0}))
        >>> controller_entry("smc-wide").settings["epsilon"]  # rad/s; the CLI, the study and the sweep see it now
        2.0
        >>> unregister_controller("smc-wide")
    """
    if not isinstance(entry, ControllerEntry):
        raise InvalidArgumentError(f"register_controller takes a ControllerEntry, got {type(entry).__name__}")
    if entry.name in _REGISTRY and not replace and _REGISTRY[entry.name] != entry:
        raise InvalidArgumentError(f"a controller named {entry.name!r} is registered already "
                                   f"({_REGISTRY[entry.name].title})")
    _REGISTRY[entry.name] = entry
    return entry


def unregister_controller(name: str) -> None:
    """Remove a controller registered by a user (the built-in ones stay).

    Example:
        >>> from kneewalker.control import ComputedTorque
        >>> _ = register_controller(ControllerEntry("stiff-ctm", "stiff computed torque", ComputedTorque,
        ...                                         {"omega_n": 80.0}))
        >>> unregister_controller("stiff-ctm")
        >>> "stiff-ctm" in controller_names()
        False
    """
    if name in BUILT_IN:
        raise InvalidArgumentError(f"{name!r} is one of the built-in controllers and stays registered")
    _REGISTRY.pop(name, None)


def _load_entry_points() -> None:
    """Register the controllers other packages declare (once; a broken one is an error naming it)."""
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    for point in entry_points(group=ENTRY_POINT_GROUP):
        try:
            entry = point.load()
        except Exception as exc:  # a plug-in's import error, whatever it is, named
            raise InvalidArgumentError(f"entry point {point.name!r} ({point.value}) of {ENTRY_POINT_GROUP} "
                                       f"failed to load: {exc}") from exc
        if not isinstance(entry, ControllerEntry):
            raise InvalidArgumentError(f"entry point {point.name!r} ({point.value}) of {ENTRY_POINT_GROUP} is a "
                                       f"{type(entry).__name__}, not a ControllerEntry")
        register_controller(entry)


def controller_names(*, passive_ankle: bool | None = None) -> tuple[str, ...]:
    """The registered controllers' names, in registration order (``passive_ankle``: only those that are, or
    only those that are not).

    Example:
        >>> controller_names()[:3], controller_names(passive_ankle=True)
        (('ctm', 'smc', 'qp'), ('hzd', 'hzd-smc'))
    """
    _load_entry_points()
    return tuple(name for name, e in _REGISTRY.items() if passive_ankle is None or e.passive_ankle == passive_ankle)


def controller_entry(name: str) -> ControllerEntry:
    """The registered controller ``name``.

    Raises:
        InvalidArgumentError: no controller of that name (the message lists the registered ones).

    Example:
        >>> entry = controller_entry("ctm")
        >>> entry.title, entry.settings["omega_n"], entry.passive_ankle  # the paper's gain, rad/s
        ('computed torque', 40.0, False)
    """
    _load_entry_points()
    entry = _REGISTRY.get(name)
    if entry is None:
        raise InvalidArgumentError(f"controller must be one of {', '.join(_REGISTRY)}; got {name!r}")
    return entry


def controller_settings() -> dict[str, dict[str, Any]]:
    """Every registered controller's default settings by name (plain dictionaries)."""
    _load_entry_points()
    return {name: dict(e.settings) for name, e in _REGISTRY.items()}


#: Hybrid zero dynamics: the passive-ankle controller (it needs a gait with virtual constraints).
HZD = "hzd"
#: The second-order (super-twisting) sliding mode on the same virtual constraints.
HZD_SMC = "hzd-smc"
#: The paper's study: the fully actuated controllers.
CONTROLLERS = ("ctm", "smc", "qp")

for _entry in (
    ControllerEntry("ctm", "computed torque", ComputedTorque, {"omega_n": 40.0}),
    ControllerEntry("smc", "sliding mode", SlidingMode,
                    {"omega_n": 15.0, "epsilon": PAPER_SMC_EPSILON, "eta_c": 1.0, "K": [21.0, 16.0, 5.0, 5.0]}),
    ControllerEntry("qp", "torque QP", TorqueQP, {"omega_n": 40.0}, takes_torque_limits=True),
    # HZD's output dynamics as fast as CTM's error dynamics.
    ControllerEntry(HZD, "hybrid zero dynamics", HybridZeroDynamics, {"omega_n": 40.0}, passive_ankle=True),
    # Levant's rule for a perturbation rate of 2000 1/s^3: k1 = 1.5 sqrt(L), k2 = 1.1 L; chosen by hand like the
    # paper's SMC gains, as the smallest decade that keeps the constraints within 1.2e-3 rad on plants at 80-120%.
    ControllerEntry(HZD_SMC, "second-order sliding mode on the virtual constraints", SuperTwistingHZD,
                    {"lam": 40.0, "L": 2000.0}, passive_ankle=True),
):
    register_controller(_entry)
#: The built-in controllers' names.
BUILT_IN = tuple(_REGISTRY)


__all__ = ["BUILT_IN", "CONTROLLERS", "ENTRY_POINT_GROUP", "HZD", "HZD_SMC", "PASSIVE_ANKLE_TOLERANCE",
           "ControllerEntry", "controller_entry", "controller_names", "controller_settings",
           "passive_ankle_constraints", "register_controller", "unregister_controller"]
