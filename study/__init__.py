"""The paper's study as a Python API, and the command line: kneewalker's composition root.

The top layer: it may import every other part of kneewalker (the walker
model, the planner, the controllers and the plots); none of them imports it.

* :mod:`kneewalker.study.scenarios`: controllers with the paper's gains, one scenario
  run, torque-threshold bisection, Floquet multipliers of the step-to-step map;
* :mod:`kneewalker.study.robustness`: robustness maps over a grid, on local processes or Dask;
* :mod:`kneewalker.study.ensemble`: every headline figure and claim over an ensemble of admissible numerical
  choices (robust or fragile);
* :mod:`kneewalker.study.paper`: the whole paper study and its report;
* :mod:`kneewalker.study.result`: the study's result as one typed record (``results.json``);
* :mod:`kneewalker.study.cli`: the ``kneewalker`` command.
"""

from kneewalker.study.claims import Claim, ClaimEvidence, evaluate_claims
from kneewalker.study.controllers import (
    CONTROLLERS,
    ControllerEntry,
    controller_entry,
    controller_names,
    register_controller,
    unregister_controller,
)
from kneewalker.study.ensemble import EnsembleResult, StudyChoices, ensemble_design, run_ensemble
from kneewalker.study.paper import render_report, reproduce
from kneewalker.study.parallel import Job, Payload, Workers, run_jobs
from kneewalker.study.result import StudyResult
from kneewalker.study.robustness import SweepGrid, SweepResult, parse_range, sweep
from kneewalker.study.scenarios import (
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
    "Claim",
    "ClaimEvidence",
    "StudyResult",
    "EnsembleResult",
    "StudyChoices",
    "ensemble_design",
    "run_ensemble",
    "CONTROLLERS",
    "Job",
    "Payload",
    "SweepGrid",
    "SweepResult",
    "Workers",
    "evaluate_claims",
    "parse_range",
    "render_report",
    "reproduce",
    "run_jobs",
    "sweep",
    "ControllerEntry",
    "controller_entry",
    "controller_names",
    "register_controller",
    "unregister_controller",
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
