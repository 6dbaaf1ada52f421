"""The paper's study as a Python API; with :mod:`walker.cli`, kneewalker's composition root.

This package, like the command line, may import every part of kneewalker:
the walker model, the planner, the controllers and the plots. Nothing else
in ``walker`` imports it.

* :mod:`walker.study.scenarios`: controllers with the paper's gains, one scenario
  run, torque-threshold bisection, Floquet multipliers of the step-to-step map;
* :mod:`walker.study.robustness`: robustness maps over a grid, on local processes or Dask;
* :mod:`walker.study.paper`: the whole paper study and its report.
"""

from walker.study.paper import evaluate_claims, render_report, reproduce
from walker.study.parallel import Job, Payload, run_jobs
from walker.study.robustness import SweepResult, parse_range, sweep
from walker.study.scenarios import (
    CONTROLLER_NAMES,
    CONTROLLERS,
    Floquet,
    StudyContext,
    Threshold,
    ankle_limits,
    floquet_multipliers,
    make_controller,
    run_scenario,
    torque_threshold,
    walker_floquet,
    walker_step_map,
)

__all__ = [
    "CONTROLLERS",
    "Job",
    "Payload",
    "SweepResult",
    "evaluate_claims",
    "parse_range",
    "render_report",
    "reproduce",
    "run_jobs",
    "sweep",
    "CONTROLLER_NAMES",
    "Floquet",
    "StudyContext",
    "Threshold",
    "ankle_limits",
    "floquet_multipliers",
    "make_controller",
    "run_scenario",
    "torque_threshold",
    "walker_floquet",
    "walker_step_map",
]
