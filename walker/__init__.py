"""kneewalker's walker model: URDF loading, Pinocchio dynamics, contact, impact, the hybrid simulator.

The bottom layer: ``kneewalker.walker`` imports none of ``planning``,
``control``, ``viz`` or ``study``. Names are loaded on first use, so the error
hierarchy (:mod:`kneewalker.walker.errors`) and the argument checks can be
imported without loading Pinocchio or the URDF parser.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: Public name -> submodule that defines it.
_EXPORTS = {
    "Biped": "biped", "BipedData": "biped", "BipedDynamics": "biped", "ContactForce": "biped",
    "DEFAULT_URDF": "defaults", "StanceDynamics": "biped", "StepKinematics": "biped", "DoubleSupportTerms": "biped",
    "BodyDescription": "body", "Segment": "body",
    "A_MATRIX": "coordinates", "OFFSET": "coordinates", "PHI": "coordinates",
    "BodyMismatchError": "errors", "DataFileError": "errors", "InvalidArgumentError": "errors",
    "SolverError": "errors", "URDFError": "errors",
    "WalkerError": "errors",
    "ImpactResult": "impact", "relabel_absolute": "impact", "wrap_branch": "impact",
    "DEFAULT_CONTROL_RATE": "defaults", "DEFAULT_STEP_LENGTH": "defaults", "DEFAULT_STEP_TIME": "defaults",
    "FAILURE_REASONS": "failures", "IMPACT_WINDOW": "result", "JOINTS": "result", "Failure": "result",
    "ImpactEvent": "result", "Metrics": "result", "WalkInfo": "result", "PeakTorques": "result", "SimResult": "result",
    "TrackingMetrics": "tracking",
    "SlideEvent": "result", "DoubleSupportEvent": "result", "FrictionCone": "friction",
    "LRUCache": "fingerprint", "body_fingerprint": "fingerprint",
    "Simulator": "simulator", "WalkSettings": "settings", "BACKENDS": "settings", "CLOCKS": "settings",
    "SymbolicModel": "symbolic", "inertia_vector": "symbolic",
    "urdf_variant": "variants",
}

__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:
    from .biped import Biped, BipedData, BipedDynamics, ContactForce, DoubleSupportTerms, StanceDynamics, StepKinematics
    from .body import BodyDescription, Segment
    from .coordinates import A_MATRIX, OFFSET, PHI
    from .defaults import DEFAULT_CONTROL_RATE, DEFAULT_STEP_LENGTH, DEFAULT_STEP_TIME, DEFAULT_URDF
    from .errors import BodyMismatchError, DataFileError, InvalidArgumentError, SolverError, URDFError, WalkerError
    from .failures import FAILURE_REASONS
    from .fingerprint import LRUCache, body_fingerprint
    from .friction import FrictionCone
    from .impact import ImpactResult, relabel_absolute, wrap_branch
    from .result import (
        IMPACT_WINDOW,
        JOINTS,
        DoubleSupportEvent,
        Failure,
        ImpactEvent,
        Metrics,
        PeakTorques,
        SimResult,
        SlideEvent,
        WalkInfo,
    )
    from .settings import BACKENDS, CLOCKS, WalkSettings
    from .simulator import Simulator
    from .symbolic import SymbolicModel, inertia_vector
    from .tracking import TrackingMetrics
    from .variants import urdf_variant


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value  # later lookups skip this hook
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
