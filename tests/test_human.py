"""The gait against normative human data: the score's definition, the stride mapping, the default gait's figures."""

from __future__ import annotations

import numpy as np
import pytest

from kneewalker.planning.human import (
    PERCENT,
    SPEED_CLASSES,
    compare_curves,
    gait_profile,
    gait_profile_score,
    normative_class,
    speed_class_of,
    stride_times,
)


def test_the_shipped_data_has_every_class_and_curve():
    for name in SPEED_CLASSES:
        norm = normative_class(name)
        for quantity in ("hip_flexion", "knee_flexion", "pelvic_anterior_tilt"):
            mean, sd = norm.angles[quantity]
            assert mean.shape == sd.shape == PERCENT.shape and np.all(sd > 0)
        for quantity in ("hip_extensor_moment", "knee_extensor_moment"):
            assert norm.moments[quantity][0].shape == PERCENT.shape
        assert 0.5 < norm.foot_off < 0.75
    speeds = [normative_class(c).speed[0] for c in SPEED_CLASSES]
    assert speeds == sorted(speeds)


def test_the_norm_scores_zero_against_itself_and_an_offset_scores_the_offset():
    norm = normative_class("free")
    mean, sd = norm.angles["knee_flexion"]
    itself = compare_curves("knee", mean, mean, sd)
    assert itself.rms == 0.0 and itself.within_sd == 1.0
    thigh = compare_curves("thigh", norm.angles["hip_flexion"][0] + 5.0, *norm.angles["hip_flexion"])
    knee = compare_curves("knee", mean - 5.0, mean, sd)
    assert gait_profile_score((thigh, knee)) == pytest.approx(5.0, abs=1e-12)
    assert knee.within_sd == pytest.approx(np.mean(sd >= 5.0))
    assert gait_profile_score((itself, compare_curves("knee", mean + 3.0, mean, sd))) == pytest.approx(3 / np.sqrt(2))


@pytest.mark.parametrize(("mapping", "split"), [("time", 50.0), ("phase", 68.0)])
def test_the_stride_puts_leg_a_touchdowns_at_zero_and_at_the_switch(mapping, split):
    stance, t = stride_times(0.88, np.array([0.0, split - 1e-9, split, 100.0]), mapping, 0.68)
    assert stance.tolist() == [True, True, False, False]
    assert t[0] == 0.0 and t[1] == pytest.approx(0.88) and t[2] == 0.0 and t[3] == pytest.approx(0.88)


def test_the_default_gait_scores_as_measured_from_outside(biped, default_gait):
    """The issue's outside computation on thigh and knee against the very slow class: 12.0 deg time-normalised,
    9.3 deg phase-normalised."""
    time, phase = (gait_profile(default_gait, biped, m) for m in ("time", "phase"))
    assert time.speed_class == phase.speed_class == "very_slow" == speed_class_of(time.speed)
    assert time.gps == pytest.approx(12.0, abs=0.1) and phase.gps == pytest.approx(9.3, abs=0.1)
    # The stance knee carries about twice a person's: its moment peaks above 0.75 N m/kg, the class's below 0.1.
    knee = phase.moments[1]
    assert knee.walker.max() > 0.75 and knee.mean.max() < 0.1


@pytest.mark.slow
def test_the_human_cost_lowers_the_score_with_its_weight_and_keeps_the_walk(biped, planner):
    """On the default body the score falls with the weight; at the default weight the gait is within the 8 deg
    target, meets the replay tolerance, and CTM and SMC walk it."""
    from kneewalker.planning import optimize_gait
    from kneewalker.planning.tradeoff import human_tradeoff
    from kneewalker.study.scenarios import make_controller
    from kneewalker.walker import Simulator

    points = human_tradeoff(biped, [0.0, 0.01, 0.03, 0.1], planner=planner)
    scores = [p.gps_phase for p in points]
    assert all(a > b for a, b in zip(scores, scores[1:], strict=False)), scores
    efforts = [p.torque_effort for p in points]
    assert all(a < b for a, b in zip(efforts, efforts[1:], strict=False)), efforts  # it costs torque
    human = optimize_gait(biped, cost="human", planner=planner)
    profile = gait_profile(human, biped, "phase")
    assert profile.gps <= 8.0 and human.checks.replay_error <= 1e-5 and human.cost == "human"
    for controller in ("ctm", "smc"):
        walk = Simulator(biped, make_controller(controller, biped, human)).run(4)
        assert walk.steps_completed == 4, (controller, walk.failure)


def test_the_planners_moment_term_reads_torques_as_the_profile_does(biped, default_gait):
    """The human cost's moment deviation (the planner's, CasADi) against the profile's curves (numpy): at a step
    fraction s, time-normalised, the stance leg is at s/2 of the cycle and the other leg at 1/2 + s/2; the walker's
    hip and knee moments there are stride_curves' at those points, the class's their Fourier fits, which follow
    the class's mean curves."""
    import casadi as ca

    from kneewalker.planning.gait_stages import MOMENT_SCALE, HumanCost
    from kneewalker.planning.human import HumanTargets, human_targets, stride_curves

    targets = human_targets("very_slow")
    norm = normative_class("very_slow")
    c = PERCENT / 100.0
    for fit, quantity in ((targets.hip_moment, "hip_extensor_moment"), (targets.knee_moment, "knee_extensor_moment")):
        error = HumanTargets.value(fit, c, np.cos, np.sin) - norm.moments[quantity][0]
        # N m/kg, against curves of +-0.2 to 0.6; the hip's jumps at the heel strike (0 to 2%), where a series of
        # 10 harmonics rings
        assert np.sqrt(np.mean(error**2)) < 0.03 and np.abs(error[2:-1]).max() < 0.05
    cost = HumanCost(targets, 1.0, "time", 1.0, biped.total_mass)
    u = ca.SX.sym("u", 4)
    s = ca.SX.sym("s")
    deviation = ca.Function("moments", [u, s], [cost.moment_deviation(u, s)])
    for fraction in (0.05, 0.3, 0.55, 0.9):
        t = fraction * default_gait.step_time
        torques = default_gait.interpolate(np.array([t]))[2][0]
        percent = np.array([50.0 * fraction, 50.0 + 50.0 * fraction])
        curves = stride_curves(default_gait, biped, percent, "time", norm.foot_off)
        walker = [curves["hip moment"][0], curves["knee moment"][0], curves["hip moment"][1], curves["knee moment"][1]]
        wanted = [HumanTargets.value(fit, p / 100.0, np.cos, np.sin) for p in percent
                  for fit in (targets.hip_moment, targets.knee_moment)]
        expected = sum((a - b) ** 2 for a, b in zip(walker, wanted, strict=True)) / (4 * MOMENT_SCALE**2)
        assert float(deviation(torques, fraction)) == pytest.approx(expected, rel=1e-12)
