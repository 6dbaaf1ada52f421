"""kneewalker's walker model: URDF loading, Pinocchio dynamics, contact, impact.

``walker`` imports none of ``planning``, ``control`` or ``viz``.
"""

from walker.biped import Biped, BipedDynamics, ContactForce
from walker.body import BodyDescription, Segment
from walker.coordinates import A_MATRIX, OFFSET, PHI
from walker.errors import (
    DataFileError,
    InvalidArgumentError,
    SolverError,
    URDFError,
    WalkerError,
)
from walker.impact import ImpactResult, relabel_absolute, wrap_branch
from walker.result import FAILURE_REASONS, JOINTS, Failure, ImpactEvent, SimResult
from walker.simulator import Simulator
from walker.variants import urdf_variant

__all__ = [
    "A_MATRIX",
    "FAILURE_REASONS",
    "JOINTS",
    "Failure",
    "ImpactEvent",
    "SimResult",
    "Simulator",
    "urdf_variant",
    "OFFSET",
    "PHI",
    "Biped",
    "BipedDynamics",
    "BodyDescription",
    "ContactForce",
    "DataFileError",
    "ImpactResult",
    "InvalidArgumentError",
    "Segment",
    "SolverError",
    "URDFError",
    "WalkerError",
    "relabel_absolute",
    "wrap_branch",
]
