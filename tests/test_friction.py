"""Feet that can slip: the sliding stance, the impact in the cone, stick-slip events on both simulator paths."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from kneewalker.control import ComputedTorque, SlidingMode
from kneewalker.walker import FrictionCone, InvalidArgumentError, Simulator, WalkSettings, coordinates
from kneewalker.walker.impact import solve_impact, solve_impact_in_cone
from kneewalker.walker.rolling import RollingSymbolic
from kneewalker.walker.symbolic import inertia_vector


class HeldTorque:
    """A controller that holds one torque (N m) and tracks nothing."""

    reference = None

    def __init__(self, T: np.ndarray):
        self.T = np.asarray(T, float)

    def reset(self, t, q, v):
        pass

    def torque(self, t, q, v):
        return self.T


def total_energy(biped, q_abs, v_abs, slip_rate=0.0) -> float:
    """Kinetic + potential energy (J) with the stance foot sliding at slip_rate (m/s), by Pinocchio."""
    q, v = coordinates.to_relative(q_abs, v_abs)
    qf, vf = biped.to_floating(q, v)
    vf[0] += slip_rate
    data = biped.model.createData()
    kinetic = pin.computeKineticEnergy(biped.model, data, qf, vf)
    return float(kinetic + pin.computePotentialEnergy(biped.model, data, qf))


def test_sliding_dynamics_pinocchio_and_casadi_agree(biped, rng):
    """Biped.sliding_dynamics (CRBA + NLE) and RollingSymbolic.sliding_dynamics (the RNEA transcription)."""
    rolling = RollingSymbolic(biped)
    x, y, s, t, g = (ca.SX.sym(n, k) for n, k in (("q", 4), ("v", 4), ("s", 1), ("T", 4), ("g", 1)))
    p = ca.SX.sym("p", rolling.n_inertia)
    f = ca.Function("f", [x, y, s, t, g, p], list(rolling.sliding_dynamics(x, y, s, t, g, p)))
    data = biped.create_data()
    for _ in range(5):
        q = rng.normal(scale=0.3, size=4)
        v, T = rng.normal(size=4), rng.normal(scale=20.0, size=4)
        slip, sigma = float(rng.normal()), float(rng.uniform(-0.8, 0.8))
        a, slip_accel, contact = biped.sliding_dynamics(data, q, v, slip, T, sigma)
        out = f(q, v, slip, T, sigma, inertia_vector(biped.model))
        scale = 1.0 + np.abs(a).max()
        assert np.abs(np.asarray(out[0]).ravel() - a).max() < 1e-9 * scale
        assert abs(float(out[1]) - slip_accel) < 1e-9 * scale
        assert abs(float(out[2]) - contact[1]) < 1e-9 * (1.0 + abs(contact[1]))
        assert contact[0] == pytest.approx(sigma * contact[1])


def test_sliding_at_the_rolling_ratio_is_rolling(biped, rng):
    """With F_t / F_n set to what the rolling foot needs, the slide does not slide."""
    data = biped.create_data()
    q, v, T = rng.normal(scale=0.3, size=4), rng.normal(size=4), rng.normal(scale=10.0, size=4)
    rolling = biped.stance_dynamics(data, *biped.to_floating(q, v), T)
    ratio = rolling.contact_force[0] / rolling.contact_force[1]
    a, slip_accel, contact = biped.sliding_dynamics(data, q, v, 0.0, T, ratio)
    assert np.allclose(a, rolling.acceleration[2:], atol=1e-9)
    assert abs(slip_accel) < 1e-9
    assert np.allclose(contact, rolling.contact_force, rtol=1e-10)


def test_impact_in_the_cone(biped, default_gait):
    """The strike sticks inside the cone (the no-slip KKT); outside, its impulse lies on the cone's edge."""
    q, v = default_gait.q(default_gait.step_time), default_gait.v(default_gait.step_time)  # the orbit's strike
    qr, vr = coordinates.to_relative(q, v)
    qf, vf = biped.to_floating(qr, vr)
    J = biped.foot_point_jacobian(qf, swing=True)
    stick = solve_impact(biped.model, biped.model.createData(), qf, vf, J)
    ratio = abs(stick.impulse[0]) / stick.impulse[1]
    wide = solve_impact_in_cone(biped.model, biped.model.createData(), qf, vf, J, 2.0 * ratio, 2.0 * ratio)
    assert not wide.sliding and np.array_equal(wide.v_after, stick.v_after)
    mu = 0.5 * ratio
    slid = solve_impact_in_cone(biped.model, biped.model.createData(), qf, vf, J, mu, mu)
    assert slid.sliding
    assert abs(J[1] @ slid.v_after) < 1e-12  # the foot stops descending
    assert slid.impulse[0] == pytest.approx(np.sign(stick.impulse[0]) * mu * slid.impulse[1])
    M = pin.crba(biped.model, biped.model.createData(), qf)
    M = np.triu(M) + np.triu(M, 1).T
    assert np.allclose(M @ (slid.v_after - vf), J.T @ slid.impulse, atol=1e-9)  # the impulse's momentum
    assert slid.energy_lost > 0.0
    # Friction takes the sliding foot's tangential velocity toward zero, not past it.
    assert np.sign(J[0] @ slid.v_after) == np.sign(J[0] @ vf) or abs(J[0] @ slid.v_after) < 1e-12


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_a_wide_cone_is_the_rolling_walk(biped, default_gait, backend):
    dyn = biped.dynamics_model()
    rolling = Simulator(biped, SlidingMode(dyn, default_gait), WalkSettings(backend=backend)).run(4)
    cone = Simulator(biped, SlidingMode(dyn, default_gait), WalkSettings(backend=backend, friction=5.0)).run(4)
    assert rolling.succeeded and cone.succeeded and not cone.slides
    assert rolling.t.shape == cone.t.shape
    assert np.abs(rolling.q - cone.q).max() <= 1e-10
    assert np.abs(rolling.contact - cone.contact).max() <= 1e-8
    assert [e.time for e in rolling.impacts] == pytest.approx([e.time for e in cone.impacts], abs=1e-12)


def test_a_slide_stops_at_the_predicted_time(biped):
    """A held posture decelerates uniformly: it sticks at |s'0| / (mu_k g) after |s'0|^2 / (2 mu_k g), all its
    kinetic energy taken by friction."""
    q_abs, v_abs = np.array([0.05, -0.05, np.pi - 0.4, np.pi - 0.1]), np.zeros(4)
    mu_k, slip0, g = 0.5, 0.6, biped.gravity
    q, v = coordinates.to_relative(q_abs, v_abs)
    qf, vf = biped.to_floating(q, v)
    vf[0] = slip0
    a = np.zeros(6)
    a[0] = -mu_k * g  # the whole body translating, decelerated by friction
    tau = pin.rnea(biped.model, biped.model.createData(), qf, vf, a)
    normal = tau[1]
    assert normal == pytest.approx(biped.total_mass * g)
    T = tau[2:].copy()
    T[0] -= biped.foot_radius * mu_k * normal  # the friction's moment about the disc centre, taken by the ankle
    result = Simulator(biped, HeldTorque(T), WalkSettings(friction=0.8, kinetic_friction=mu_k)).run(1, q_abs, v_abs,
                                                                                       slip_rate=slip0)
    slide = result.slides[0]
    assert slide.start == 0.0
    assert slide.end == pytest.approx(slip0 / (mu_k * g), abs=1e-12)
    assert slide.distance == pytest.approx(slip0**2 / (2.0 * mu_k * g), abs=1e-12)
    assert slide.energy_lost == pytest.approx(0.5 * biped.total_mass * slip0**2, rel=1e-12)
    at_stick = np.flatnonzero(result.t == slide.end)[0]
    assert np.abs(result.q[at_stick] - q_abs).max() < 1e-12
    assert result.x_offset[at_stick] == pytest.approx(slide.distance)


def test_energy_falls_by_the_friction_work(biped, default_gait):
    """Unpowered and sliding: the walker's energy falls by the work friction did, up to RK4's own error, which
    falls 16-fold per halved step (4th order)."""
    q0, v0 = default_gait.start_state()
    slip0 = -0.3
    start = total_energy(biped, q0, v0, slip0)
    residuals = []
    for substeps in (1, 2, 4):
        result = Simulator(biped, HeldTorque(np.zeros(4)), WalkSettings(friction=0.9, substeps=substeps)).run(
            1, q0, v0, slip_rate=slip0)
        slide = result.slides[0]
        assert 0.0 < slide.end < 0.1 and slide.distance < 0.0
        assert slide.energy_lost > 0.05  # a slide that matters
        at_stick = np.flatnonzero(result.t == slide.end)[0]
        residuals.append(start - total_energy(biped, result.q[at_stick], result.v[at_stick]) - slide.energy_lost)
    assert abs(residuals[2]) < 1e-9 * slide.energy_lost
    assert abs(residuals[0]) > 10.0 * abs(residuals[1]) > 100.0 * abs(residuals[2])


def test_a_frictionless_floor_keeps_the_horizontal_momentum(biped, default_gait):
    """mu = 0: no horizontal force on the walker, so its centre of mass moves at a constant speed in a stance."""
    result = Simulator(biped, SlidingMode(biped.dynamics_model(), default_gait), WalkSettings(friction=0.0)).run(1)
    assert result.slides
    first = result.step_slices()[0]
    com = []
    data = biped.model.createData()
    for q_abs, x0 in zip(result.q[first], result.x_offset[first], strict=True):
        q, _ = coordinates.to_relative(q_abs, np.zeros(4))
        com.append(pin.centerOfMass(biped.model, data, biped.to_floating(q)[0])[0] + x0)
    t = result.t[first]
    line = np.polyfit(t, com, 1)
    assert np.abs(np.polyval(line, t) - com).max() < 1e-9


def test_a_frictionless_floor_fails_cleanly_for_ctm(biped, default_gait):
    result = Simulator(biped, ComputedTorque(biped.dynamics_model(), default_gait), WalkSettings(friction=0.0)).run(4)
    assert result.failure is not None and result.steps_completed == 0
    assert result.failure.reason in ("lift-off", "fall", "friction paradox", "knee hyperextension")


def test_python_and_compiled_paths_slip_alike(biped, default_gait):
    dyn = biped.dynamics_model()
    runs = [Simulator(biped, SlidingMode(dyn, default_gait), WalkSettings(friction=0.35, backend=backend)).run(4)
            for backend in ("python", "compiled")]
    python, compiled = runs
    assert compiled.info.backend == "compiled" and python.succeeded and compiled.succeeded
    assert len(python.slides) == len(compiled.slides) >= 4
    assert python.t.shape == compiled.t.shape
    assert np.abs(python.q - compiled.q).max() < 1e-8
    assert np.abs(python.x_offset - compiled.x_offset).max() < 1e-8
    for a, b in zip(python.slides, compiled.slides, strict=True):
        assert a.end == pytest.approx(b.end, abs=1e-9)
        assert a.energy_lost == pytest.approx(b.energy_lost, rel=1e-6, abs=1e-9)


def test_switches_located_in_the_compiled_chunk_are_the_event_loops(biped, default_gait, monkeypatch):
    """SMC chatters on mu 0.3 (a slide every other period): the compiled chunk that locates and settles the
    stick-slip switches itself gives the walk the event loop gives from the same compiled periods, number for
    number (the recorded absolute angles and rates to the rounding of converting them in batches of another size),
    with a fraction of the loop's events."""
    from kneewalker.walker import simulator

    def walk():
        events = []
        at_event = simulator.Simulator._at_event

        def counted(self, *args, **kwargs):
            events.append(1)
            return at_event(self, *args, **kwargs)

        with monkeypatch.context() as patch:
            patch.setattr(simulator.Simulator, "_at_event", counted)
            sim = Simulator(biped, SlidingMode(biped.dynamics_model(), default_gait),
                            WalkSettings(friction=0.3, backend="compiled"))
            return sim.run(6), len(events)

    inside, inside_events = walk()
    monkeypatch.setattr(simulator._CompiledPeriods, "takes_switches", False)
    monkeypatch.setattr(simulator._CompiledPeriods, "switches", lambda self, run, t: False)
    loop, loop_events = walk()
    assert inside.succeeded and len(inside.slides) == len(loop.slides) >= 40
    assert inside_events < loop_events / 4
    for name in ("t", "T", "contact", "x_offset", "sliding", "slip_rate"):
        assert np.array_equal(getattr(inside, name), getattr(loop, name)), name
    assert [s.__dict__ for s in inside.slides] == [s.__dict__ for s in loop.slides]
    assert np.abs(inside.q - loop.q).max() < 1e-14 and np.abs(inside.v - loop.v).max() < 1e-13
    assert [e.time for e in inside.impacts] == [e.time for e in loop.impacts]


@pytest.mark.parametrize("mu", [0.4, 0.45])
def test_a_walk_on_a_floor_does_not_depend_on_the_chunk_sizes(biped, default_gait, monkeypatch, mu):
    """The compiled periods are the same whatever the chunk; so must a walk be. A slide that begins at a tick just
    before the touchdown locates the touchdown from the swing foot's height at that tick (it used the height at
    the chunk's start, so a longer chunk near the touchdown moved the strike by a rounding)."""
    from kneewalker.walker import simulator

    init = simulator._CompiledPeriods.__init__
    walks = []
    for reaches in (False, True):
        def sized(self, sim, loop, reaches=reaches):
            init(self, sim, loop)
            self.reaches = reaches  # the long last chunk of a step, or tails

        monkeypatch.setattr(simulator._CompiledPeriods, "__init__", sized)
        walks.append(Simulator(biped, ComputedTorque(biped.dynamics_model(), default_gait),
                               WalkSettings(friction=mu, backend="compiled")).run(3))
    tails, reach = walks
    assert tails.succeeded and len(tails.slides) >= 3
    assert [e.time for e in tails.impacts] == [e.time for e in reach.impacts]
    assert np.array_equal(tails.T, reach.T) and np.array_equal(tails.contact, reach.contact)


@pytest.mark.parametrize("kwargs, message", [
    ({"friction": -0.1}, "friction"),
    ({"friction": float("inf")}, "friction"),
    ({"friction": 0.3, "kinetic_friction": 0.5}, "kinetic_friction"),
    ({"kinetic_friction": 0.5}, "kinetic_friction needs friction"),
])
def test_friction_arguments_are_checked(biped, default_gait, kwargs, message):
    with pytest.raises(InvalidArgumentError, match=message):
        Simulator(biped, SlidingMode(biped.dynamics_model(), default_gait), WalkSettings(**kwargs))


def test_a_slip_rate_needs_a_floor_with_friction(biped, default_gait):
    with pytest.raises(InvalidArgumentError, match="slip_rate"):
        Simulator(biped, SlidingMode(biped.dynamics_model(), default_gait)).run(1, slip_rate=0.1)


def test_the_cone(biped):
    cone = FrictionCone.of(0.5, 0.4)
    assert cone.holds(4.9, 10.0) and not cone.holds(5.1, 10.0) and not cone.holds(0.0, -1.0)
    assert FrictionCone.of(0.5).kinetic == 0.5


def test_slides_survive_the_result_file(biped, default_gait, tmp_path):
    from kneewalker.walker import SimResult

    result = Simulator(biped, SlidingMode(biped.dynamics_model(), default_gait), WalkSettings(friction=0.35)).run(1)
    assert result.slides
    back = SimResult.load(result.save(tmp_path / "r.json"))
    assert back.slides == result.slides
    assert back.metrics().slip_distance == pytest.approx(result.metrics().slip_distance)


def test_cli_simulates_on_a_floor_and_plans_inside_a_cone(default_gait, tmp_path):
    import json
    import subprocess

    from conftest import KNEEWALKER

    default_gait.save(tmp_path / "gait.json")
    proc = subprocess.run([KNEEWALKER, "simulate", "--controller", "smc", "--gait", str(tmp_path / "gait.json"),
                           "--friction", "0.35", "--steps", "2", "-o", str(tmp_path / "r.json")],
                          capture_output=True, text=True, timeout=300, check=True)
    assert "floor: mu 0.35, mu_k 0.35" in proc.stdout and "slides:" in proc.stdout
    saved = json.loads((tmp_path / "r.json").read_text())
    assert saved["slides"] and saved["info"]["friction"] == {"static": 0.35, "kinetic": 0.35}
    proc = subprocess.run([KNEEWALKER, "gait", "--friction", "0.3", "--segments", "16", "--no-refine", "-o",
                           str(tmp_path / "g.json")], capture_output=True, text=True, timeout=300, check=True)
    assert "friction ratio needed 0.30" in proc.stdout
