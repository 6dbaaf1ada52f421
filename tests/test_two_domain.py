"""The two-domain gait (double support, then single support): its physics checked by the numeric walker."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from conftest import KNEEWALKER

from kneewalker.planning import GaitOptions
from kneewalker.planning.two_domain_gait import TwoDomainGait
from kneewalker.planning.two_domain_nlp import TwoDomainOptions, optimize_two_domain_gait
from kneewalker.walker import DataFileError, InvalidArgumentError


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
    assert impulse[1] >= -1e-9 and impulse[3] >= -1e-9  # both feet pushed by the ground


def test_the_trailing_foot_rolls_then_lifts_off_unloaded(biped, two_domain):
    checks = two_domain.check(biped)
    assert checks.trailing_height < 1e-4 and checks.trailing_speed < 1e-2
    assert checks.min_trailing_force > -1e-6 and checks.min_stance_force > -1e-6
    assert two_domain.double_support.forces[-1, 3] == 0.0  # lift-off where its normal force reaches 0
    assert two_domain.double_support.forces[:, 3].max() > 100.0  # it carried weight before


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
    controller = ComputedTorque(biped.dynamics_model("absolute"), two_domain)
    with pytest.raises(InvalidArgumentError, match="simulator walks single support"):
        Simulator(biped, controller)
