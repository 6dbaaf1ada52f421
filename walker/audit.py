"""The audit of a walk: every recorded figure recomputed from what the result holds, by the other simulator path.

A :class:`~kneewalker.walker.SimResult` holds, per sample, the absolute state, the torque held over the control
period that starts there, the stance foot's mode and slip rate, and the contact force; and the impacts and the
slides as events. :func:`audit_walk` checks that these records are one consistent walk of the plant:

* **replay**: each recorded control period, replayed from its recorded state and torque by the *other* path (a
  compiled walk by the Pinocchio integrator, :class:`~kneewalker.walker.integrator.PlantIntegrator`; a Python
  walk by the CasADi transcription, :func:`~kneewalker.walker.compiled.plant_functions`), ends in the next
  sample's state;
* **touchdown**: the last period of each step, replayed to the recorded touchdown, ends in the recorded
  pre-impact state with the swing foot on the ground;
* **impact map**: the impact map (eq. 4, then the relabeling) of the pre-impact state gives the next step's first
  state (after the motors' hold to the tick on the fixed clock), the recorded impulse and energy loss;
* **energy**: in each step, the change in the plant's energy equals the actuators' work (``T . dq_rel`` per
  period: a torque held over a period does exactly that work) less the work friction took;
* **contact**: the recorded contact forces are the plant's at the recorded states and torques; in every control
  period the normal force is positive, and while the foot rolls, the reaction at both ends lies in the cone;
* **slides**: no slide takes no time or overlaps another; the samples inside a slide are sliding and those outside
  are rolling; each slide's distance and friction energy replayed; the x offset carries the slip;
* **metrics**: the figures a file recorded (its metrics and positive work) equal those recomputed from its arrays.

A walk with double support is checked the same way: its samples inside a recorded double support are replayed
in that domain under their five torques (the push-off among them, whose work is in the energy balance), both
feet's forces are checked, and a strike into double support is the impact map with both feet held.

What it proves: the file is one walk of the plant it names, under the torques it records, with the events it
lists. What it does not: that the controller commanded those torques (the controller is not replayed), that the
gait tracked is the one planned, or that RK4 at the recorded rate is accurate (both paths integrate the same RK4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import pinocchio as pin

from kneewalker.walker import coordinates
from kneewalker.walker.biped import Biped
from kneewalker.walker.domains import DOUBLE_SUPPORT
from kneewalker.walker.errors import BodyMismatchError, DataFileError, InvalidArgumentError
from kneewalker.walker.fingerprint import body_fingerprint
from kneewalker.walker.friction import FrictionCone
from kneewalker.walker.impact import relabel_torques
from kneewalker.walker.integrator import PlantIntegrator

if TYPE_CHECKING:
    from kneewalker.walker.result import SimResult

#: Which path replays the walk: "auto" (the other one than the walk ran on), "python" (Pinocchio) or
#: "symbolic" (the CasADi transcription, in its virtual machine).
ReplayPath = Literal["auto", "python", "symbolic"]
REPLAY_PATHS: tuple[str, ...] = ("auto", "python", "symbolic")

#: Tolerances of the checks (the two paths agree to about 1e-12 per period; RK4's energy error per step of this
#: walker at 1 kHz is below 1e-8 J).
STATE_TOLERANCE = 1e-8  # rad, rad/s, m/s
HEIGHT_TOLERANCE = 1e-9  # m
ENERGY_TOLERANCE = 1e-6  # J per step
FORCE_TOLERANCE = 1e-6  # N, relative to 1 + |F|
CONE_SLACK = 1e-9  # |F_t| <= mu F_n (1 + slack)
RELATIVE_TOLERANCE = 1e-9  # recorded against recomputed event figures and metrics


@dataclass(frozen=True)
class AuditCheck:
    """One check of an audit.

    Attributes:
        name: what is checked (``replay``, ``energy``, ...).
        measures: one line: what the worst figure is.
        worst: the worst figure found (0 when nothing was there to check).
        tolerance: the largest worst figure that passes.
        unit: of worst and tolerance.
        count: how many items (periods, steps, events, figures) were checked.
        where: where the worst figure is (time, step), or why nothing was checked.
    """

    name: str
    measures: str
    worst: float
    tolerance: float
    unit: str
    count: int
    where: str = ""

    @property
    def passed(self) -> bool:
        """Whether the worst figure is within the tolerance."""
        return bool(self.worst <= self.tolerance)


@dataclass(frozen=True)
class AuditReport:
    """The checks of one audited result (:func:`audit_walk`, :func:`kneewalker.planning.audit_gait`).

    Attributes:
        subject: what was audited and how (e.g. ``"walk (compiled path) replayed by Pinocchio"``).
        checks: the checks, in the order of the table.
    """

    subject: str
    checks: tuple[AuditCheck, ...]

    @property
    def passed(self) -> bool:
        """Whether every check passed."""
        return all(c.passed for c in self.checks)

    @property
    def failed(self) -> tuple[AuditCheck, ...]:
        """The checks that did not pass."""
        return tuple(c for c in self.checks if not c.passed)

    def check(self, name: str) -> AuditCheck:
        """The check called ``name`` (KeyError if there is none)."""
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(name)

    def table(self) -> str:
        """The checks as a plain-text table, a verdict per row and one at the end."""
        rows = [("check", "worst", "tolerance", "unit", "n", "result", "what it measures (where)")]
        for c in self.checks:
            rows.append((c.name, f"{c.worst:.3g}", f"{c.tolerance:.3g}", c.unit, str(c.count),
                         "ok" if c.passed else "FAILED", c.measures + (f" ({c.where})" if c.where else "")))
        widths = [max(len(r[i]) for r in rows) for i in range(6)]
        lines = [f"audit of {self.subject}"]
        for r in rows:
            lines.append("  ".join(r[i].ljust(widths[i]) for i in range(6)) + "  " + r[6])
        lines.append("all checks passed" if self.passed else
                     f"{len(self.failed)} check(s) failed: {', '.join(c.name for c in self.failed)}")
        return "\n".join(lines)


class _Worst:
    """The largest figure seen and where."""

    def __init__(self) -> None:
        self.value, self.where, self.count = 0.0, "", 0

    def see(self, value: float, where: str) -> None:
        self.count += 1
        if not value <= self.value:  # NaN is worst
            self.value, self.where = (math.inf if math.isnan(value) else float(value)), where

    def check(self, name: str, measures: str, tolerance: float, unit: str, empty: str = "nothing to check"
              ) -> AuditCheck:
        return AuditCheck(name, measures, self.value, tolerance, unit, self.count,
                          self.where if self.count else empty)


class _PinocchioReplay:
    """The Pinocchio path (numpy RK4)."""

    label = "Pinocchio"

    def __init__(self, plant: Biped, substeps: int):
        self.integrator = PlantIntegrator(plant, substeps)

    def advance(self, x: np.ndarray, T: np.ndarray, h: float, sigma: float | None) -> np.ndarray:
        return self.integrator.advance(x, T, h, sigma)

    def contact(self, x: np.ndarray, T: np.ndarray, sigma: float | None) -> np.ndarray:
        return np.asarray(self.integrator.contact(x, T, sigma), float)[:2]

    def advance_double(self, x: np.ndarray, T: np.ndarray, h: float) -> np.ndarray:
        return self.integrator.run(DOUBLE_SUPPORT, x, T, h)

    def contact_double(self, x: np.ndarray, T: np.ndarray) -> np.ndarray:
        return np.asarray(self.integrator.forces(DOUBLE_SUPPORT, x, T), float)


class _SymbolicReplay:
    """The CasADi transcription (RNEA in SX), evaluated in CasADi's virtual machine."""

    label = "the CasADi transcription"

    def __init__(self, plant: Biped, substeps: int):
        from kneewalker.walker.compiled import plant_functions  # CasADi only when it is used
        from kneewalker.walker.symbolic import inertia_vector

        self.f = plant_functions(plant, substeps)
        self.p = inertia_vector(plant.model)
        self.plant, self.substeps = plant, substeps
        self._double: dict | None = None  # double support's functions, built for a walk that has one

    def advance(self, x: np.ndarray, T: np.ndarray, h: float, sigma: float | None) -> np.ndarray:
        if sigma is None:
            return np.asarray(self.f["advance"](x[:8], T, h, self.p)).ravel()
        return np.asarray(self.f["slide_advance"](x, T, h, sigma, self.p)).ravel()

    def contact(self, x: np.ndarray, T: np.ndarray, sigma: float | None) -> np.ndarray:
        if sigma is None:
            return np.asarray(self.f["contact"](x[:8], T, self.p)).ravel()[:2]
        return np.asarray(self.f["slide_contact"](x, T, sigma, self.p)).ravel()[:2]

    def _double_support(self) -> dict:
        if self._double is None:
            from kneewalker.walker.compiled import double_support_plant_functions

            self._double = double_support_plant_functions(self.plant, self.substeps)
        return self._double

    def advance_double(self, x: np.ndarray, T: np.ndarray, h: float) -> np.ndarray:
        return np.asarray(self._double_support()["double_advance"](x[:8], T, h, self.p)).ravel()

    def contact_double(self, x: np.ndarray, T: np.ndarray) -> np.ndarray:
        return np.asarray(self._double_support()["double_contact"](x[:8], T, self.p)).ravel()


def plant_of(result: SimResult) -> Biped:
    """The plant a result names (``info.plant_urdf``), checked against the body it records.

    Raises:
        DataFileError: the result names no plant, or its file is gone.
        BodyMismatchError: the file now holds another body than the walk's.
    """
    path = result.info.plant_urdf or None
    if not path:
        raise DataFileError("the result names no plant URDF (info.plant_urdf): give the plant explicitly")
    try:
        plant = Biped.from_urdf(path)
    except DataFileError:
        raise
    except Exception as exc:  # the URDF's own errors name the file
        raise DataFileError(f"{path}: the walk's plant cannot be loaded ({exc}); give the plant explicitly") from exc
    recorded = result.info.plant_body
    if recorded and recorded != body_fingerprint(plant):
        raise BodyMismatchError(f"{path} now holds another body ({body_fingerprint(plant)[:12]}) than the walk's "
                                f"plant ({recorded[:12]}): give the walk's plant explicitly")
    return plant


def audit_walk(result: SimResult, plant: Biped | None = None, *, replay: ReplayPath = "auto",
               recorded_metrics: dict[str, Any] | None = None) -> AuditReport:
    """Check a walk's records against the plant (see the module docstring for the checks).

    Args:
        result: the walk.
        plant: the walker it simulated (default: the URDF its ``info`` names, checked by its body fingerprint).
        replay: the path that replays the periods; "auto" takes the other one than the walk ran on.
        recorded_metrics: the metrics a result file holds (``"metrics"``), compared with the recomputed ones.

    Returns:
        The :class:`AuditReport`; ``passed`` says whether every check holds.
    """
    if replay not in REPLAY_PATHS:
        raise InvalidArgumentError(f"replay must be one of {', '.join(REPLAY_PATHS)}, got {replay!r}")
    plant = plant_of(result) if plant is None else plant
    substeps = int(result.info.substeps)
    backend = str(result.info.backend)
    if replay == "auto":
        replay = "symbolic" if backend == "python" else "python"
    kind = _SymbolicReplay if replay == "symbolic" else _PinocchioReplay
    path = kind(plant, substeps)
    friction = result.info.friction
    cone = None if not friction else FrictionCone.of(friction["static"], friction["kinetic"])
    walk = _Walk(result, plant, path, cone, fine=kind(plant, 2 * substeps))
    checks = [walk.replay(), walk.touchdown(), walk.impact_map(), walk.energy(), walk.contact(), walk.slides()]
    if recorded_metrics is not None:
        checks.append(_metrics_check(result, recorded_metrics))
    return AuditReport(f"a walk of {len(result.t)} samples ({backend} path) replayed by {path.label}", tuple(checks))


class _Walk:
    """One result prepared for the checks: relative states, modes, and the replay path."""

    def __init__(self, result: SimResult, plant: Biped, path, cone: FrictionCone | None, fine):
        self.r, self.plant, self.path, self.cone = result, plant, path, cone
        self.fine = fine  # the same path with twice the RK4 steps per period (the energy check's error estimate)
        self.q_rel, self.v_rel = coordinates.to_relative(result.q, result.v)
        self.data = plant.model.createData()
        n = len(result.t)
        #: Sample i starts a period that ends at sample i + 1 (same step).
        self.inner = [i for i in range(n - 1) if result.step[i] == result.step[i + 1]]
        self.kinetic = 0.0 if cone is None else cone.kinetic
        #: Whether sample i is in double support (the trailing foot loaded, as the simulator records only there),
        #: and the strikes (times) into it: those whose next step begins there.
        self.double = (result.trailing_contact[:, 1] != 0.0) | (result.push_off != 0.0)
        self.double_strikes = {e.time for e in result.impacts
                               if np.any(result.step == e.step + 1)
                               and self.double[int(np.flatnonzero(result.step == e.step + 1)[0])]}
        #: s, when the walk ended: its failure, or the last impact of a completed walk.
        self.end_time = result.failure.time if result.failure is not None else \
            (result.impacts[-1].time if result.impacts else float(result.t[-1]) if n else 0.0)

    def sigma(self, i: int) -> float | None:
        mode = int(self.r.sliding[i])
        return None if mode == 0 else -self.kinetic * mode

    def state(self, i: int) -> np.ndarray:
        """Sample i's state in its stance mode (8 rolling, 11 sliding)."""
        x = np.concatenate((self.q_rel[i], self.v_rel[i]))
        return x if self.r.sliding[i] == 0 else np.concatenate((x, (0.0, float(self.r.slip_rate[i]), 0.0)))

    def torques(self, i: int) -> np.ndarray:
        """Sample i's torques: 4, or 5 in double support (the trailing ankle's last)."""
        return np.append(self.r.T[i], self.r.push_off[i]) if self.double[i] else self.r.T[i]

    def advance(self, path, i: int, h: float) -> np.ndarray:
        """Sample i's state after h s under its torques, in its domain, on ``path``."""
        if self.double[i]:
            return path.advance_double(self.state(i), self.torques(i), h)
        return path.advance(self.state(i), self.r.T[i], h, self.sigma(i))

    def work(self, i: int, q_rel_end: np.ndarray) -> float:
        """J, the work of sample i's torques held to the relative pose ``q_rel_end`` (the push-off's on the
        trailing shank, whose pitch is the sum of the relative angles)."""
        dq = q_rel_end - self.q_rel[i]
        return float(self.r.T[i] @ dq + (self.r.push_off[i] * dq.sum() if self.double[i] else 0.0))

    def where(self, i: int) -> str:
        return f"t = {self.r.t[i]:.6f} s, step {int(self.r.step[i])}"

    def impact_of(self, step: int):
        found = [e for e in self.r.impacts if e.step == step]
        return found[0] if found else None

    def last_of(self, step: int) -> int:
        return int(np.flatnonzero(self.r.step == step)[-1])

    # ------------------------------------------------------------------ checks
    def replay(self) -> AuditCheck:
        worst = _Worst()
        r = self.r
        for i in self.inner:
            x = self.advance(self.path, i, float(r.t[i + 1] - r.t[i]))
            q, v = coordinates.to_absolute(x[:4], x[4:8])
            slip = float(x[9]) if x.size > 8 else 0.0
            gap = max(np.abs(q - r.q[i + 1]).max(), np.abs(v - r.v[i + 1]).max(), abs(slip - r.slip_rate[i + 1]))
            worst.see(float(gap), self.where(i))
        return worst.check("replay", "largest gap of a replayed period's end to the next sample", STATE_TOLERANCE,
                           "rad, rad/s, m/s")

    def _pre_impact(self, e) -> tuple[np.ndarray, int]:
        """The replayed state at impact e's touchdown, and the sample its last period starts at."""
        i = self.last_of(e.step)
        return self.advance(self.path, i, float(e.time - self.r.t[i])), i

    def touchdown(self) -> AuditCheck:
        worst = _Worst()
        for e in self.r.impacts:
            x, i = self._pre_impact(e)
            q, v = coordinates.to_absolute(x[:4], x[4:8])
            slip = float(x[9]) if x.size > 8 else 0.0
            gap = max(np.abs(q - np.array(e.pre_q)).max(), np.abs(v - np.array(e.pre_v)).max(),
                      abs(slip - e.pre_slip_rate))
            height = abs(self.plant.swing_foot_height(q))
            worst.see(max(gap / STATE_TOLERANCE, height / HEIGHT_TOLERANCE), self.where(i))
        return worst.check("touchdown", "replayed pre-impact state against the record (and the swing foot's "
                           "height), in units of their tolerances", 1.0, "tolerances", "no impact")

    def impact_map(self) -> AuditCheck:
        worst = _Worst()
        r = self.r
        for e in r.impacts:
            if e.time in self.double_strikes:  # a strike into double support: both feet held
                after = self.plant.impact(np.array(e.pre_q), np.array(e.pre_v), "absolute", into="double")
            else:
                after = self.plant.impact(np.array(e.pre_q), np.array(e.pre_v), "absolute", friction=self.cone,
                                          slip_rate=e.pre_slip_rate)
            figures = [_relative(after.energy_lost, e.energy_lost)] + \
                [_relative(a, b) for a, b in zip(after.impulse, e.impulse, strict=True)]
            j = int(np.flatnonzero(r.step == e.step + 1)[0]) if np.any(r.step == e.step + 1) else None
            if j is not None:
                x = np.concatenate(coordinates.to_relative(after.q, after.v))
                sigma = None
                if after.sliding and after.slip_rate != 0.0:
                    sigma = self.kinetic * -math.copysign(1.0, after.slip_rate)
                    x = np.concatenate((x, (0.0, after.slip_rate, 0.0)))
                if r.t[j] > e.time:  # the fixed clock: the motors hold their last torques, relabeled, to the tick
                    x = self.path.advance(x, relabel_torques(r.T[self.last_of(e.step)]), float(r.t[j] - e.time),
                                          sigma)
                q, v = coordinates.to_absolute(x[:4], x[4:8])
                slip = float(x[9]) if x.size > 8 else 0.0
                gap = max(np.abs(q - r.q[j]).max(), np.abs(v - r.v[j]).max(), abs(slip - r.slip_rate[j]))
                figures.append(gap / STATE_TOLERANCE * RELATIVE_TOLERANCE)
            worst.see(max(figures), f"t = {e.time:.6f} s, step {e.step}")
        return worst.check("impact map", "post-impact state (in units of the state tolerance), impulse and energy "
                           "loss against the records, relative", RELATIVE_TOLERANCE, "relative", "no impact")

    def energy(self) -> AuditCheck:
        """Per step, the energy balance of the recorded states, against RK4's own error.

        The residual of a step, ``R(h) = dE - W + W_f`` from the records, is RK4's energy error over it. Each
        period is replayed from its recorded start with twice the RK4 steps (its friction work integrated by the
        replay), and the residual of those ends, R(h/2), is 16x smaller for a fourth-order method. The step passes
        when ``|R(h)| <= 1e-6 J + 32 |R(h/2)|`` (a factor 2 of margin): a residual that does not shrink so (work or
        energy missing from the records) is no integrator error.
        """
        worst = _Worst()
        r = self.r
        fine = self.fine
        for step in np.unique(r.step):
            rows = np.flatnonzero(r.step == step)
            e = self.impact_of(int(step))
            if e is None and step > 0 and len(rows) == 1:
                continue  # the record a completed walk ends with: the state after its last impact
            first, last = int(rows[0]), int(rows[-1])
            ends = [(i, i + 1, None) for i in rows[:-1]]
            if e is not None:  # the last period, to the touchdown
                ends.append((last, None, e))
            start = self._energy(r.q[first], r.v[first], float(r.slip_rate[first]))
            recorded = fine_residual = 0.0
            for i, j, event in ends:
                if event is None:
                    q_end, v_end, slip_end, h = r.q[j], r.v[j], float(r.slip_rate[j]), float(r.t[j] - r.t[i])
                else:
                    q_end, v_end, slip_end = np.array(event.pre_q), np.array(event.pre_v), event.pre_slip_rate
                    h = float(event.time - r.t[i])
                q_rel_end = coordinates.to_relative(q_end, v_end)[0]
                recorded += self.work(i, q_rel_end)
                x = self.advance(fine, i, h)
                q, v = coordinates.to_absolute(x[:4], x[4:8])
                slip, lost = (float(x[9]), float(x[10])) if x.size > 8 else (0.0, 0.0)
                begin = self._energy(r.q[i], r.v[i], float(r.slip_rate[i]))
                fine_residual += self._energy(q, v, slip) - begin - self.work(i, x[:4]) + lost
            end = self._energy(q_end, v_end, slip_end)
            friction = sum(s.energy_lost for s in r.slides if s.step == step)
            residual = end - start - recorded + friction
            worst.see(abs(residual) / (ENERGY_TOLERANCE + 2.0 * 16.0 * abs(fine_residual)),
                      f"step {int(step)}: {residual:.2e} J; with half the RK4 step {fine_residual:.2e} J")
        return worst.check("energy", "per step: |change in energy - actuator work + friction work| against "
                           f"{ENERGY_TOLERANCE:g} J + 32x its value at half the RK4 step", 1.0, "tolerances")

    def _energy(self, q_abs: np.ndarray, v_abs: np.ndarray, slip_rate: float) -> float:
        q, v = coordinates.to_relative(q_abs, v_abs)
        qf, vf = self.plant.to_floating(q, v)
        vf[0] += slip_rate
        model = self.plant.model
        return float(pin.computeKineticEnergy(model, self.data, qf, vf) + pin.computePotentialEnergy(model, self.data,
                                                                                                       qf))

    def contact(self) -> AuditCheck:
        record, normal, cone_gap = _Worst(), _Worst(), _Worst()
        r, mu = self.r, None if self.cone is None else self.cone.static
        # The periods' ends: the next sample, or the touchdown for a step's last period. A sample that starts no
        # period (a walk's last instant: after its last impact, or the state that shows its failure, a lift-off's
        # among them) is checked as a record only.
        ends: dict[int, np.ndarray | None] = {
            i: None if r.sliding[i + 1] or self.double[i] else np.concatenate((self.q_rel[i + 1], self.v_rel[i + 1]))
            for i in self.inner}
        for e in r.impacts:
            x, i = self._pre_impact(e)
            ends[i] = x[:8] if r.sliding[i] == 0 else None
        for i in range(len(r.t)):
            x, sigma = self.state(i), self.sigma(i)
            if self.double[i]:  # both feet: the stance foot's force, then the trailing foot's
                F = self.path.contact_double(x, self.torques(i))
                recorded = np.concatenate((r.contact[i], r.trailing_contact[i]))
                record.see(float(np.abs(F - recorded).max() / (1.0 + np.abs(F).max())), self.where(i))
                if i in ends:
                    normal.see(-float(min(r.contact[i, 1], r.trailing_contact[i, 1])), self.where(i))
                continue
            F = self.path.contact(x, r.T[i], sigma)
            record.see(float(np.abs(F - r.contact[i]).max() / (1.0 + np.abs(F).max())), self.where(i))
            if i not in ends:
                continue
            normal.see(-float(r.contact[i, 1]), self.where(i))
            if mu is None or sigma is not None:
                continue
            forces = [r.contact[i]]
            if ends[i] is not None:
                forces.append(self.path.contact(ends[i], r.T[i], None))
            for Ft, Fn in forces:
                cone_gap.see(float(abs(Ft) - mu * Fn * (1.0 + CONE_SLACK)), self.where(i))
        checks = [record.check("contact", "recorded contact force against the plant's at the sample, relative",
                               FORCE_TOLERANCE, "relative")]
        worst_normal = normal.check("normal force", "largest -F_n over the samples (the foot must press)", 0.0, "N")
        checks.append(worst_normal)
        if mu is not None:
            checks.append(cone_gap.check("cone", "rolling periods, both ends: largest |F_t| - mu F_n (1 + 1e-9)", 0.0,
                                         "N"))
        return _merge("contact", checks)

    def slides(self) -> AuditCheck:
        worst = _Worst()
        r = self.r
        inside = np.zeros(len(r.t), bool)
        previous_end = -math.inf
        for s in r.slides:
            where = f"slide at t = {s.start:.6f} s, step {s.step}"
            if not s.end > s.start:
                worst.see(math.inf, where + ": it takes no time")
                continue
            if s.start < previous_end:
                worst.see(math.inf, where + ": it overlaps the one before")
            previous_end = s.end
            rows = [i for i in range(len(r.t)) if s.start <= r.t[i] < s.end and r.step[i] == s.step]
            inside[rows] = True
            distance = energy = 0.0
            for i in rows:
                if r.sliding[i] == 0:
                    worst.see(math.inf, f"{where}: the sample at t = {r.t[i]:.6f} s rolls")
                    break
                until = min(float(r.t[i + 1]), s.end) if i + 1 < len(r.t) else s.end
                x = self.path.advance(self.state(i), r.T[i], until - float(r.t[i]), self.sigma(i))
                distance += float(x[8])
                energy += float(x[10])
                if i + 1 < len(r.t) and r.step[i + 1] == r.step[i] and r.t[i + 1] <= s.end:
                    offset = r.x_offset[i + 1] - r.x_offset[i]
                    worst.see(abs(offset - float(x[8])), where)  # m, against the slide's tolerance
            worst.see(max(abs(distance - s.distance), abs(energy - s.energy_lost)), where)
        stray = np.flatnonzero(~inside & (r.sliding != 0))
        if stray.size == 1 and stray[0] == len(r.t) - 1 and r.t[-1] == self.end_time:
            stray = stray[:0]  # a slide the walk's last instant began (its last strike's, or at the failure)
        if stray.size:
            worst.see(math.inf, f"the sample at t = {r.t[stray[0]]:.6f} s slides outside every recorded slide")
        return worst.check("slides", "per slide: replayed distance (m) and friction energy (J) against the record; "
                           "the x offset carries the slip", STATE_TOLERANCE, "m, J", "no slide")


def _merge(name: str, checks: list[AuditCheck]) -> AuditCheck:
    """Several sub-checks reported as one row: it passes if all do; the first failing one (or the first) speaks."""
    failing = [c for c in checks if not c.passed]
    lead = failing[0] if failing else checks[0]
    parts = "; ".join(f"{c.name} {c.worst:.3g} {c.unit} (<= {c.tolerance:.3g})" for c in checks)
    return AuditCheck(name, parts, lead.worst if failing else 0.0, lead.tolerance if failing else 0.0, lead.unit,
                      sum(c.count for c in checks), lead.where)


def _relative(a: float, b: float) -> float:
    return abs(float(a) - float(b)) / (1.0 + abs(float(b)))


def _metrics_check(result: SimResult, recorded: dict[str, Any]) -> AuditCheck:
    """The recorded metrics and positive work against those recomputed from the arrays."""
    worst = _Worst()
    fresh = result.metrics().to_dict()
    for key, value in recorded.items():
        if key not in fresh:
            worst.see(math.inf, f"the file records an unknown metric {key!r}")
            continue
        worst.see(_figure_gap(value, fresh[key]), key)
    from_arrays = positive_work(result.t, result.q, result.v, result.T, result.push_off)
    worst.see(_relative(from_arrays, result.info.positive_work), "positive_work")
    return worst.check("metrics", "recorded metrics against those recomputed from the arrays, relative",
                       RELATIVE_TOLERANCE, "relative", "no metrics recorded")


def _figure_gap(a: Any, b: Any) -> float:
    if isinstance(a, list | tuple):
        if not isinstance(b, list | tuple) or len(a) != len(b):
            return math.inf
        return max((_figure_gap(x, y) for x, y in zip(a, b, strict=True)), default=0.0)
    if a is None or b is None or isinstance(a, str | bool) or isinstance(b, str | bool):
        return 0.0 if a == b else math.inf
    if math.isinf(float(a)) or math.isinf(float(b)):
        return 0.0 if a == b else math.inf
    return _relative(a, b)


def positive_work(t: np.ndarray, q: np.ndarray, v: np.ndarray, T: np.ndarray, push_off: np.ndarray | None = None
                  ) -> float:
    """A walk's positive actuator work (J): the joint power ``|T_i qd_rel,i|`` of each sample held over its period.

    Args:
        t: (n,) s; q, v: (n, 4) absolute angles and rates (rad, rad/s); T: (n, 4) torques (N m).
        push_off: (n,) N m, the trailing foot's ankle torque in double support (0 in single support), whose power
            is the torque times the trailing shank's pitch rate (the sum of the relative rates); None: no double
            support.
    """
    if len(t) < 2:
        return 0.0
    v_rel = coordinates.relative_rates(v)
    power = np.abs(T[:-1] * v_rel[:-1]).sum(axis=1)
    if push_off is not None and np.any(push_off):
        power = power + np.abs(push_off[:-1] * v_rel[:-1].sum(axis=1))
    return float((power * np.diff(t)).sum())

