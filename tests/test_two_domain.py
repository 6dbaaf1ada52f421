"""The two-domain gait (double support, then single support): its physics checked by the numeric walker."""

from __future__ import annotations

import json
import subprocess
from dataclasses import replace

import numpy as np
import pytest
from conftest import KNEEWALKER

from kneewalker.planning import GaitOptions
from kneewalker.planning.two_domain_gait import TwoDomainGait
from kneewalker.planning.two_domain_nlp import TwoDomainOptions, optimize_two_domain_gait
from kneewalker.walker import DataFileError, InvalidArgumentError, WalkSettings
from kneewalker.walker.domains import SEPARATION_SPEED


@pytest.fixture(scope="module")
def two_domain(biped, default_gait) -> TwoDomainGait:
    return optimize_two_domain_gait(biped, TwoDomainOptions(double_support=0.2), initial_guess=default_gait)


def test_the_step_spends_its_share_in_double_support(two_domain):
    assert two_domain.double_support_fraction == pytest.approx(0.2, abs=1e-12)
    assert two_domain.double_support.t[0] == 0.0
    assert two_domain.single_support.t[-1] == pytest.approx(two_domain.step_time, abs=1e-12)
    assert two_domain.single_support.t[0] == pytest.approx(two_domain.double_support.t[-1], abs=1e-12)


def test_double_support_nodes_obey_pinocchio(biped, two_domain):
    """At every double-support node the NLP's accelerations and both feet's forces are what Pinocchio's
    constrained dynamics give under the node's five torques."""
    data, ds = biped.create_data(), two_domain.double_support
    for q, v, a, T, forces in zip(ds.q, ds.v, ds.a, ds.torque, ds.forces, strict=True):
        out = biped.double_support_dynamics(data, *biped.to_floating(q, v), T)
        assert np.abs(out.acceleration[2:] - a).max() < 1e-6 * (1 + np.abs(a).max())
        assert np.abs(out.contact_force - forces).max() < 1e-6 * (1 + np.abs(forces).max())
    assert np.abs(ds.torque[:, 4]).max() > 1.0  # the trailing ankle pushes


def test_the_step_closes_through_the_numeric_strike(biped, two_domain):
    ss, ds = two_domain.single_support, two_domain.double_support
    strike = biped.impact(ss.q[-1], ss.v[-1], "relative", into="double")
    assert np.abs(strike.q - ds.q[0]).max() < 1e-9 and np.abs(strike.v - ds.v[0]).max() < 1e-9
    impulse = np.concatenate((strike.impulse, strike.trailing_impulse))
    assert np.abs(impulse - two_domain.impulse).max() < 1e-6 * (1 + np.abs(impulse).max())
    assert impulse[1] > 0.0  # the new stance foot is pushed by the ground
    # The swing foot arrives moving down, and the rigid strike pulls the trailing foot a little: a single-support
    # strike would lift it at no more than a quarter of the separation threshold, and it stays.
    assert biped.swing_foot_velocity(ss.q[-1], ss.v[-1], "relative")[1] <= -0.03 + 1e-9
    single = biped.impact(ss.q[-1], ss.v[-1], "relative")
    separation = float(np.hypot(*single.liftoff_velocity))
    assert 0.0 < separation <= 0.25 * SEPARATION_SPEED + 1e-6  # (IPOPT holds the squared bound to ~1e-9 m^2/s^2)
    assert two_domain.check(biped).strike_separation == pytest.approx(separation, rel=1e-12)


def test_the_trailing_foot_rolls_then_lifts_off_unloaded(biped, two_domain):
    checks = two_domain.check(biped)
    assert checks.trailing_height < 1e-4 and checks.trailing_speed < 1e-2
    assert checks.min_trailing_force > -1e-6 and checks.min_stance_force > -1e-6
    assert two_domain.double_support.forces[-1, 3] == 0.0  # lift-off where its normal force reaches 0
    assert two_domain.double_support.forces[:, 3].max() > 100.0  # it carried weight before
    # and with no tangential force there (planned without a cone): a finite floor friction holds the whole step
    assert two_domain.double_support.forces[-1, 2] == 0.0
    assert 0.0 < checks.max_friction_ratio < 10.0


@pytest.mark.slow
def test_the_replay_converges_with_the_mesh(biped, default_gait):
    """The transcription's accuracy: the single support's segments, replayed by Pinocchio in their domain, land
    closer to their knots on a finer mesh (Hermite-Simpson's error falls as h^4)."""
    errors = []
    for segments in (24, 48):
        gait = optimize_two_domain_gait(biped, TwoDomainOptions(GaitOptions(segments=segments), 0.1),
                                        initial_guess=default_gait)
        errors.append(gait.check(biped).replay_error_single)
    assert errors[1] < errors[0] / 8.0


def test_files_round_trip(two_domain, tmp_path):
    path = two_domain.save(tmp_path / "two.json")
    again = TwoDomainGait.load(path)
    assert np.array_equal(again.double_support.torque, two_domain.double_support.torque)
    assert np.array_equal(again.single_support.forces, two_domain.single_support.forces)
    assert again.torque_cost() == two_domain.torque_cost()
    data = json.loads(path.read_text())
    data["double_support"]["torque"] = [row[:4] for row in data["double_support"]["torque"]]
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps(data))
    with pytest.raises(DataFileError, match=r"broken\.json.*double support 'torque'"):
        TwoDomainGait.load(broken)


def test_options_are_checked():
    with pytest.raises(InvalidArgumentError, match="double_support must be a fraction"):
        TwoDomainOptions(double_support=0.9).validated()
    with pytest.raises(InvalidArgumentError, match="torque cost or the human cost"):
        TwoDomainOptions(GaitOptions(cost="lagrangian")).validated()
    with pytest.raises(InvalidArgumentError, match="passive_ankle"):
        TwoDomainOptions(GaitOptions(passive_ankle=True)).validated()


@pytest.mark.parametrize(("args", "message"), [
    (["--double-support", "0.9"], "argument --double-support: must be from 0.02 to 0.6"),
    (["--double-support", "0.2", "--cost", "lagrangian"], "--double-support plans with the torque or the human"),
])
def test_cli_refuses_bad_double_support(tmp_path, args, message):
    out = subprocess.run([KNEEWALKER, "gait", *args, "-o", str(tmp_path / "g.json")], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 2
    assert message in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "g.json").exists()


def test_the_human_cost_follows_the_class_in_time(biped, default_gait):
    """With the class's double support (36% of the cycle in the very slow class) the time-normalised human cost
    brings the stride's angles toward the class's curves in time: a step is half the cycle."""
    from kneewalker.planning import gait_profile
    from kneewalker.planning.human import normative_class

    share = normative_class("very_slow").double_support_fraction
    profiles = {}
    for cost, weight in (("torque", 0.03), ("human", 1.0)):
        options = TwoDomainOptions(GaitOptions(cost=cost, human_weight=weight), share)
        gait = optimize_two_domain_gait(biped, options, initial_guess=default_gait)
        assert gait.double_support_fraction == pytest.approx(share, abs=1e-12)
        profiles[cost] = gait_profile(gait, biped, "time", speed_class="very_slow")
    assert profiles["human"].gps < profiles["torque"].gps - 5.0


def test_the_friction_cone_holds_at_both_feet_and_in_the_strike(biped, default_gait, two_domain):
    mu = 0.8
    assert two_domain.check(biped).max_friction_ratio > mu  # without the cone the plan needs more
    gait = optimize_two_domain_gait(biped, TwoDomainOptions(GaitOptions(friction=mu), 0.2),
                                    initial_guess=default_gait)
    assert gait.check(biped).max_friction_ratio <= mu + 1e-6


def test_the_replay_lists_its_double_supports_and_files_keep_them(biped, two_domain, tmp_path):
    from kneewalker.planning.two_domain_gait import load_gait_file
    from kneewalker.viz.meshcat_viewer import gait_result
    from kneewalker.walker import SimResult

    replay = gait_result(biped, two_domain, steps=2)
    spans = np.array([(e.start, e.end) for e in replay.double_supports])
    duration, step = two_domain.double_support.duration, two_domain.step_time
    assert np.allclose(spans, [(0.0, duration), (step, step + duration)], atol=1e-12)
    again = SimResult.from_dict(json.loads(json.dumps(replay.to_dict())))
    assert again.double_supports == replay.double_supports
    assert isinstance(load_gait_file(two_domain.save(tmp_path / "two.json")), TwoDomainGait)
    # the replay starts where the plan does: its first pose is the double support's first node
    q_abs, _ = two_domain.interpolate(np.array([0.0]))[:2]
    assert np.allclose(replay.q[0], q_abs[0], atol=1e-12)


def test_single_support_controllers_and_the_simulator_say_so(biped, two_domain):
    from kneewalker.control import ComputedTorque
    from kneewalker.study.scenarios import make_controller
    from kneewalker.walker import Simulator

    for kind in ("hzd", "hzd-smc"):
        with pytest.raises(InvalidArgumentError, match="single-support controller"):
            make_controller(kind, biped, two_domain)

    class SingleSupportOnly:  # a controller without double_support_torque
        reference = two_domain

        def reset(self, t, q, v):
            pass

        def torque(self, t, q, v):
            return np.zeros(4)

    with pytest.raises(InvalidArgumentError, match="single-support controller"):
        Simulator(biped, SingleSupportOnly())
    controller = ComputedTorque(biped.dynamics_model("absolute"), two_domain)
    for kwargs, message in (({"backend": "compiled"}, "Python path"), ({"friction": 0.8}, "without friction"),
                            ({"clock": "fixed"}, "event clock")):
        with pytest.raises(InvalidArgumentError, match=message):
            Simulator(biped, controller, WalkSettings(**kwargs))


# ---------------------------------------------------------------------- walking double support in closed loop
def test_the_controllers_double_support_terms_are_pinocchios_kkt(biped, two_domain):
    """``double_support_terms`` (the model left unsolved, in absolute coordinates) against Pinocchio's KKT solve:
    the KKT's accelerations and forces satisfy its equations, and its stance force map gives the KKT's."""
    from kneewalker.walker import coordinates

    dynamics, data, ds = biped.dynamics_model("absolute"), biped.create_data(), two_domain.double_support
    for q, v, T in zip(ds.q, ds.v, ds.torque, strict=True):
        out = biped.double_support_dynamics(data, *biped.to_floating(q, v), T)
        a = coordinates.A_MATRIX @ out.acceleration[2:]
        f = out.contact_force
        terms = dynamics.double_support_terms(*coordinates.to_absolute(q, v))
        scale = 1.0 + np.abs(terms.bias).max()
        assert np.abs(terms.mass @ a + terms.bias - terms.actuation @ T - terms.jacobian.T @ f[2:]).max() < 1e-9 * scale
        assert np.abs(terms.jacobian @ a + terms.drift).max() < 1e-9 * (1.0 + np.abs(a).max())
        stance = terms.stance_force_matrix @ np.concatenate((a, T, f[2:])) + terms.stance_force_offset
        assert np.abs(stance - f[:2]).max() < 1e-9 * (1.0 + np.abs(f).max())


def test_on_the_plan_the_constrained_laws_give_the_plans_torques(biped, two_domain):
    """At the plan's own state the feedback is zero: CTM's and SMC's constrained forms, and the QP (where no cone
    binds: the plan needs no friction limit here), return the plan's five torques."""
    from kneewalker.control import ComputedTorque, SlidingMode, TorqueQP
    from kneewalker.walker import coordinates

    dynamics, ds = biped.dynamics_model("absolute"), two_domain.double_support
    controllers = [ComputedTorque(dynamics, two_domain), SlidingMode(dynamics, two_domain),
                   TorqueQP(dynamics, two_domain, friction=100.0)]
    for t, q, v, T in zip(ds.t[1:-1], ds.q[1:-1], ds.v[1:-1], ds.torque[1:-1], strict=True):
        qa, va = coordinates.to_absolute(q, v)
        for controller in controllers:
            controller.reset(0.0, qa, va)
            tolerance = 1e-6 if isinstance(controller, TorqueQP) else 1e-9
            assert np.abs(controller.double_support_torque(t, qa, va) - T).max() < tolerance * (1 + np.abs(T).max())


def test_the_qp_keeps_both_feet_inside_a_tight_cone(biped, two_domain):
    """With a friction coefficient the plan violates, the QP's five torques load both feet of its model (Pinocchio's
    KKT at the plan's states) within that cone."""
    from kneewalker.control import TorqueQP
    from kneewalker.walker import coordinates

    mu = 0.6
    data, ds = biped.create_data(), two_domain.double_support
    assert max(abs(f[0]) / f[1] for f in ds.forces[:, 2:] if f[1] > 1.0) > mu  # the plan needs more friction
    qp = TorqueQP(biped.dynamics_model("absolute"), two_domain, friction=mu)
    for t, q, v in zip(ds.t[1:-2], ds.q[1:-2], ds.v[1:-2], strict=True):
        T = qp.double_support_torque(t, *coordinates.to_absolute(q, v))
        forces = biped.double_support_dynamics(data, *biped.to_floating(q, v), T).contact_force
        for tangential, normal in forces.reshape(2, 2):
            assert normal >= -1e-6 and abs(tangential) <= mu * normal + 1e-6


def test_the_qp_torques_do_not_depend_on_the_solvers_tolerance(biped, two_domain):
    """The double-support QP is solved again on the active set proxsuite finds: its torques are the problem's, not
    where the iterative solver stopped (at the default tolerance they were about 1e-3 N m from the tight one's, and
    moved from run to run with its arguments' memory addresses), and the cone it binds holds exactly."""
    from kneewalker.control import TorqueQP
    from kneewalker.walker import coordinates

    ds = two_domain.double_support
    loose, tight = (TorqueQP(biped.dynamics_model("absolute"), two_domain, friction=0.6) for _ in range(2))
    tight.double_support_torque(ds.t[1], *coordinates.to_absolute(ds.q[1], ds.v[1]))  # its QP made at a solve
    tight._double_qp.settings.eps_abs, tight._double_qp.settings.max_iter = 1e-13, 100_000
    data, bound = biped.create_data(), 0
    for k, (t, q, v) in enumerate(zip(ds.t[1:-2], ds.q[1:-2], ds.v[1:-2], strict=True)):
        qa, va = coordinates.to_absolute(q, v)
        T = loose.double_support_torque(t, qa, va)
        assert np.array_equal(T, tight.double_support_torque(t, qa, va)), k
        forces = biped.double_support_dynamics(data, *biped.to_floating(q, v), T).contact_force.reshape(2, 2)
        ratios = np.abs(forces[:, 0]) / forces[:, 1]
        bound += int(np.isclose(ratios.max(), 0.6, rtol=0.0, atol=1e-9))
        assert ratios.max() <= 0.6 + 1e-9
    assert bound > 0  # the cone binds at some of the states


def test_the_constrained_form_keeps_the_stance_foot_loaded(biped, two_domain):
    """Asked for a trailing reaction that would pull the landing foot off the ground, the constrained form gives the
    same acceleration with the reaction nearest the one asked that leaves the stance foot its floor share of the
    feet's load; where the floor holds already, it gives the torques for the reaction asked. Checked by Pinocchio's
    KKT of the walker at the torques returned."""
    from kneewalker.control.double_support import STANCE_LOAD_FLOOR, constrained_acceleration, projected_torques
    from kneewalker.walker import coordinates

    dynamics, data, ds = biped.dynamics_model("absolute"), biped.create_data(), two_domain.double_support
    bound = 0
    for t, q, v in zip(ds.t[1:-2], ds.q[1:-2], ds.v[1:-2], strict=True):
        terms = dynamics.double_support_terms(*coordinates.to_absolute(q, v))
        T_plan, f_plan = two_domain.double_support_torque(t), two_domain.double_support_force(t)
        a_r = np.linalg.solve(terms.mass, terms.actuation @ T_plan + terms.jacobian.T @ f_plan - terms.bias)
        a = constrained_acceleration(terms, a_r)
        for extra, binds in ((0.0, False), (2000.0, True)):  # N more on the trailing foot than it can carry
            f_asked = f_plan + np.array([0.0, extra])
            T = projected_torques(terms, a, T_plan, f_asked)
            kkt = biped.double_support_dynamics(data, *biped.to_floating(q, v), T)
            (stance_t, stance_n), trailing = kkt.contact_force.reshape(2, 2)
            share = stance_n / (stance_n + trailing[1])
            if binds:
                bound += 1
                assert share == pytest.approx(STANCE_LOAD_FLOOR, abs=1e-9)
                assert trailing[1] < f_asked[1]  # the weight passed forward, the acceleration kept
            else:
                assert share >= STANCE_LOAD_FLOOR - 1e-9 and np.allclose(trailing, f_asked, atol=1e-6)
            assert np.allclose(coordinates.to_absolute(q, kkt.acceleration[-4:])[1], a, atol=1e-6)
    assert bound == len(ds.t[1:-2])


@pytest.fixture(scope="module")
def ctm_walk(biped, two_domain):
    from kneewalker.control import ComputedTorque
    from kneewalker.walker import Simulator

    return Simulator(biped, ComputedTorque(biped.dynamics_model("absolute"), two_domain)).run(4)


def test_ctm_walks_the_two_domain_gait_with_its_double_supports(two_domain, ctm_walk):
    result = ctm_walk
    assert result.succeeded, result.failure
    assert len(result.double_supports) == 4 and len(result.impacts) == 4
    planned = two_domain.liftoff_time
    for event, impact in zip(result.double_supports[1:], result.impacts[:3], strict=True):
        assert event.start == impact.time  # each strike goes into double support
        assert event.trailing_impulse[1] < 0.0 < event.separation_speed < SEPARATION_SPEED  # a held pull
        assert abs(event.liftoff_delay) < 0.01
        assert event.end == pytest.approx(event.start + planned + event.liftoff_delay)
    # On its own plant the walk lifts off when the plan does, the first step's too (the lift-off instant once took
    # the double support's acceleration, a rounding away from the boundary, and lifted off 0.19 ms late).
    assert all(abs(event.liftoff_delay) < 1e-9 for event in result.double_supports)
    inside = result.push_off != 0.0
    assert inside.any() and np.all(result.trailing_contact[inside, 1] > 0.0)
    assert np.abs(result.error).max() < 0.02


def test_the_lift_off_instant_is_single_supports(two_domain):
    """At the plan's lift-off time, and a rounding either side of it, the reference is the single support's: the
    angles and rates are the same on both sides of the boundary, the accelerations jump there."""
    from kneewalker.walker.domains import LIFTOFF_MARGIN

    t_end = two_domain.liftoff_time
    ds, ss = two_domain.double_support, two_domain.single_support
    assert np.array_equal(ds.q[-1], ss.q[0]) and np.abs(ds.a[-1] - ss.a[0]).max() > 1.0
    single = two_domain.sample(np.array([t_end]))
    for t in (np.nextafter(t_end, 0.0), t_end, np.nextafter(t_end, 1.0), t_end - 0.5 * LIFTOFF_MARGIN):
        for got, want in zip(two_domain.sample(np.array([t])), single, strict=True):
            assert np.allclose(got, want, rtol=0.0, atol=1e-9), t
    a_ss = coordinates_a(ss.a[0])
    assert np.allclose(single[2][0], a_ss, rtol=0.0, atol=1e-9)
    before = two_domain.sample(np.array([t_end - 1e-6]))[2][0]  # inside double support: its acceleration
    assert np.allclose(before, coordinates_a(ds.a[-1]), rtol=0.0, atol=1e-3 * (1.0 + np.abs(before).max()))


def coordinates_a(a_rel: np.ndarray) -> np.ndarray:
    """Relative accelerations as absolute ones."""
    from kneewalker.walker import coordinates

    return coordinates.to_absolute(np.zeros(4), a_rel)[1]


def test_lift_off_is_located_where_the_trailing_force_reaches_zero(biped, ctm_walk):
    """Each double support ends where the trailing foot's normal force reaches 0: inside a period (its last sample's
    torques held to the located lift-off give 0 there, and a positive force a microsecond before), or at a tick
    where the torques change (positive under the last ones, not under the new ones at that instant)."""
    from kneewalker.walker import coordinates
    from kneewalker.walker.domains import DOUBLE_SUPPORT
    from kneewalker.walker.integrator import PlantIntegrator

    integrator, result = PlantIntegrator(biped), ctm_walk
    located = 0
    for event in result.double_supports:
        last = np.flatnonzero((result.t >= event.start) & (result.t < event.end))[-1]
        x = np.concatenate(coordinates.to_relative(result.q[last], result.v[last]))
        T = np.append(result.T[last], result.push_off[last])
        h = event.end - result.t[last]
        at = integrator.forces(DOUBLE_SUPPORT, integrator.run(DOUBLE_SUPPORT, x, T, h), T)[3]
        if abs(at) < 1e-6:  # inside the period
            located += 1
            assert integrator.forces(DOUBLE_SUPPORT, integrator.run(DOUBLE_SUPPORT, x, T, h - 1e-6), T)[3] > 0.0
        else:  # at the tick: the next sample starts single support there, under torques that unload the foot
            after = last + 1
            assert at > 0.0 and result.t[after] == event.end and result.push_off[after] == 0.0
            x_after = np.concatenate(coordinates.to_relative(result.q[after], result.v[after]))
            assert integrator.forces(DOUBLE_SUPPORT, x_after, np.append(result.T[after], 0.0))[3] <= 0.0
    assert len(result.double_supports) == 4  # every lift-off of the walk was checked, one way or the other


def test_a_two_domain_walk_is_audited_and_its_file_keeps_both_feet(biped, ctm_walk, tmp_path):
    from kneewalker.walker import SimResult
    from kneewalker.walker.audit import positive_work

    result = ctm_walk
    with_push_off = positive_work(result.t, result.q, result.v, result.T, result.push_off)
    assert with_push_off == result.info.positive_work
    assert with_push_off > positive_work(result.t, result.q, result.v, result.T)  # the push-off works too
    again = SimResult.load(result.save(tmp_path / "walk.json"))
    assert np.array_equal(again.push_off, result.push_off)
    assert np.array_equal(again.trailing_contact, result.trailing_contact)
    assert again.double_supports == result.double_supports
    report = again.audit(biped)
    assert report.passed, report.table()
    assert report.check("energy").count == 4 and report.check("impact map").count == 4
    # Half the push-off: the periods no longer replay into the next samples, nor does the energy balance.
    again.push_off = 0.5 * again.push_off
    tampered = again.audit(biped, replay="python")
    assert {c.name for c in tampered.failed} >= {"replay", "energy"}


@pytest.mark.parametrize("kind", ["smc", "qp"])
def test_smc_and_the_qp_walk_it_too(biped, two_domain, kind):
    from kneewalker.study.scenarios import make_controller
    from kneewalker.walker import Simulator

    result = Simulator(biped, make_controller(kind, biped, two_domain)).run(2)
    assert result.succeeded, result.failure
    assert len(result.double_supports) == 2 and np.abs(result.error).max() < 0.02


def test_a_long_solve_reports_its_progress_and_is_the_same_solve(biped, default_gait, monkeypatch):
    from kneewalker.planning import two_domain_nlp
    from kneewalker.planning.two_domain_nlp import build_two_domain_nlp, solve_two_domain_nlp

    nlp = build_two_domain_nlp(biped, TwoDomainOptions(double_support=0.2).validated(), default_gait)
    monkeypatch.setattr(two_domain_nlp, "PROGRESS_EVERY", 20)
    seen: list[tuple[int, float]] = []
    reported = solve_two_domain_nlp(nlp, progress=lambda iteration, objective: seen.append((iteration, objective)))
    quiet = solve_two_domain_nlp(nlp)
    assert reported.success and np.array_equal(reported.x, quiet.x) and reported.iterations == quiet.iterations
    assert [i for i, _ in seen] == list(range(20, reported.iterations + 1, 20)) and len(seen) >= 3
    assert all(np.isfinite(f) for _, f in seen)


def test_free_durations_make_the_share_a_variable_with_exact_derivatives(biped, default_gait):
    """With free durations the double support's share is the NLP's last variable: at the set share the free NLP is
    the set one (cost and rows equal), and its derivatives in the share (the widths, the rate penalty and the human
    cost's starts, the moments' term included) match central differences."""
    import casadi as ca

    from kneewalker.planning.two_domain_nlp import build_two_domain_nlp

    options = TwoDomainOptions(GaitOptions(cost="human", human_weight=1.0), 0.2, moment_weight=1.0,
                               free_duration=True)
    free = build_two_domain_nlp(biped, options, default_gait)
    fixed = build_two_domain_nlp(biped, replace(options, free_duration=False), default_gait)
    assert free.share_index == free.x0.size - 1 == fixed.x0.size
    assert free.x0[-1] == 0.2 and np.array_equal(free.x0[:-1], fixed.x0)
    assert (free.lbx[-1], free.ubx[-1]) == (0.02, 0.6)

    def evaluate(nlp, x):
        f, g = ca.Function("fg", [nlp.problem["x"], nlp.problem["p"]], [nlp.problem["f"], nlp.problem["g"]])(
            x, nlp.parameters)
        return float(f), np.array(g).ravel()

    x = free.x0
    (f_free, g_free), (f_fixed, g_fixed) = evaluate(free, x), evaluate(fixed, fixed.x0)
    assert f_free == pytest.approx(f_fixed, rel=1e-14) and np.allclose(g_free, g_fixed, rtol=1e-14, atol=1e-12)
    step = 1e-6
    up, down = x.copy(), x.copy()
    up[-1] += step
    down[-1] -= step
    (f_up, g_up), (f_down, g_down) = evaluate(free, up), evaluate(free, down)
    gradient = np.array(free.derivatives["grad_f"](x, free.parameters)[1]).ravel()
    jacobian = np.array(ca.densify(free.derivatives["jac_g"](x, free.parameters)[1]))[:, -1]
    assert gradient[-1] == pytest.approx((f_up - f_down) / (2 * step), rel=1e-6)
    assert abs(gradient[-1]) > 1e-3  # the share moves the cost
    central = (g_up - g_down) / (2 * step)
    assert np.abs(jacobian - central).max() < 1e-6 * max(1.0, np.abs(central).max())
    assert np.abs(central).max() > 1.0  # the share moves the collocation rows
