"""Gait planning: CasADi transcription of Pinocchio models, direct collocation, the periodic gait."""

from kneewalker.planning.collocation import METHODS, Collocation, transcribe
from kneewalker.planning.continuation import optimize_gaits
from kneewalker.planning.gait import Gait, GaitChecks, GaitGrid, SolverReport
from kneewalker.planning.gait_audit import audit_gait
from kneewalker.planning.gait_nlp import (
    COSTS,
    DEFAULT_HZD_DEGREE,
    GaitNLP,
    GaitOptions,
    JointRanges,
    build_gait_nlp,
    hip_phase_weights,
    solve_gait_nlp,
)
from kneewalker.planning.human import GaitProfile, gait_profile
from kneewalker.planning.optimize import GaitOptimizationError, GaitPlanner, optimize_gait
from kneewalker.planning.reach import Reach, touchdown_reach
from kneewalker.planning.symbolic_walker import SymbolicWalker
from kneewalker.walker.symbolic import SymbolicModel

__all__ = [
    "COSTS",
    "DEFAULT_HZD_DEGREE",
    "METHODS",
    "Collocation",
    "Gait",
    "GaitChecks",
    "GaitGrid",
    "GaitNLP",
    "GaitOptimizationError",
    "GaitOptions",
    "GaitPlanner",
    "GaitProfile",
    "JointRanges",
    "Reach",
    "SolverReport",
    "SymbolicModel",
    "SymbolicWalker",
    "audit_gait",
    "build_gait_nlp",
    "gait_profile",
    "hip_phase_weights",
    "optimize_gait",
    "optimize_gaits",
    "solve_gait_nlp",
    "touchdown_reach",
    "transcribe",
]
