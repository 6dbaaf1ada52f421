"""The audit of a gait file: its recorded checks recomputed with the numeric walker, and each against its bound.

A gait file holds its collocation grid (t, q, v, T), its polynomial fit and the checks computed when it was
planned. :func:`audit_gait` recomputes those checks from the grid and the polynomials with Pinocchio (not the
NLP's own claims) and holds each to its bound:

* **body**: the gait was planned for the walker it is audited with (body fingerprints);
* **recorded checks**: every figure of the file's ``checks`` equals the one recomputed, to 1e-9 relative;
* **replay**: each collocation segment, replayed open loop by RK4 on Pinocchio's rolling dynamics under the
  collocation's torque, lands on the next knot within the planner's tolerance;
* **defect**: the transcription's defects with Pinocchio's accelerations;
* **periodicity**: the impact map of the grid's end state gives its start state;
* **fit**: the polynomials' impact mismatch (what each tracked step starts with) against the planner's bound;
* **constraints**: the polynomial gait's knee flexion against the joint range, and the friction ratio it needs.

What it proves: the grid is a periodic step of this walker under its torques, to the stated tolerances, and the
file's figures are those of that grid. What it does not: that the gait is the optimum of its cost (IPOPT finds a
local optimum, and which one can hang on its start), or that a controller tracks it.
"""

from __future__ import annotations

import math
from dataclasses import fields, replace

import numpy as np

from kneewalker.planning.gait import Gait
from kneewalker.planning.gait_nlp import REPLAY_TOLERANCE, JointRanges
from kneewalker.planning.optimize import KNEE_DIP, MAX_FIT_MISMATCH
from kneewalker.walker import Biped
from kneewalker.walker.audit import RELATIVE_TOLERANCE, AuditCheck, AuditReport
from kneewalker.walker.fingerprint import body_fingerprint

#: rad, rad/s: the largest periodicity error of a gait (IPOPT meets the periodicity constraints to ~1e-10).
PERIODICITY_TOLERANCE = 1e-6
#: rad or rad/s: the largest collocation defect with Pinocchio's accelerations.
DEFECT_TOLERANCE = 1e-6


def audit_gait(gait: Gait, biped: Biped | None = None, *, friction: float | None = None) -> AuditReport:
    """Recompute a gait's checks with ``biped`` (default: the walker it names) and hold each to its bound.

    Args:
        gait: the gait (e.g. :meth:`Gait.load`).
        biped: the walker; default the gait's own URDF (``gait.urdf``), else the default walker.
        friction: the floor's coefficient the gait must fit (default 1: only an implausible ratio fails).

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> report = audit_gait(optimize_gait(Biped.default()))  # each recorded check recomputed by the walker
        >>> report.passed, len(report.checks) > 3
        (True, True)
    """
    biped = biped or (Biped.from_urdf(gait.urdf) if gait.urdf else Biped.default())
    rows: list[AuditCheck] = []
    same = not gait.body or gait.body == body_fingerprint(biped)
    rows.append(AuditCheck("body", f"the gait's body against {biped.urdf_path.name}'s", 0.0 if same else math.inf,
                           0.0, "", 1, "" if same else f"planned for another body ({gait.body[:12]})"))
    recorded = gait.checks
    fresh = replace(gait, checks=None).check(biped)
    if recorded is not None:
        worst, where = 0.0, ""
        for f in fields(fresh):
            a, b = np.atleast_1d(getattr(recorded, f.name)), np.atleast_1d(getattr(fresh, f.name))
            gap = math.inf if a.shape != b.shape else float(np.max(np.abs(a - b) / (1.0 + np.abs(b)), initial=0.0))
            if not gap <= worst:
                worst, where = (math.inf if math.isnan(gap) else gap), f.name
        rows.append(AuditCheck("recorded checks", "the file's checks against those recomputed, relative", worst,
                               RELATIVE_TOLERANCE, "relative", len(fields(fresh)), where))
    else:
        rows.append(AuditCheck("recorded checks", "the file's checks against those recomputed", 0.0,
                               RELATIVE_TOLERANCE, "relative", 0, "the file records no checks"))
    tolerance = gait.solver.replay_tolerance or REPLAY_TOLERANCE
    rows.append(AuditCheck("replay", "largest open-loop replay error of a collocation segment", fresh.replay_error,
                           tolerance, "rad", gait.segments, f"segment {fresh.replay_worst_segment + 1}"))
    rows.append(AuditCheck("defect", "largest collocation defect with Pinocchio's accelerations", fresh.max_defect,
                           DEFECT_TOLERANCE, "rad, rad/s", gait.segments))
    rows.append(AuditCheck("periodicity", "|impact(end state) - start state| on the grid", fresh.periodicity_error,
                           PERIODICITY_TOLERANCE, "rad, rad/s", 1))
    rows.append(AuditCheck("fit", f"the polynomials' impact mismatch (their fit error is {fresh.fit_error:.2g} rad)",
                           fresh.fit_impact_mismatch, MAX_FIT_MISMATCH, "rad, rad/s", 1))
    knee_low = JointRanges().knee_flexion[0] - KNEE_DIP
    mu = 1.0 if friction is None else friction
    rows.append(AuditCheck("constraints", f"knee flexion below {math.degrees(knee_low):.1f} deg (rad), and the "
                           f"friction ratio needed above {mu:g}", max(knee_low - fresh.min_knee_flexion,
                                                                      fresh.max_friction_ratio - mu, 0.0),
                           0.0, "rad, 1", 2, f"knee {math.degrees(fresh.min_knee_flexion):.2f} deg, friction ratio "
                                             f"{fresh.max_friction_ratio:.2f}"))
    return AuditReport(f"a gait of {gait.segments} segments ({gait.method}, cost {gait.cost}) with "
                       f"{biped.urdf_path.name}", tuple(rows))
