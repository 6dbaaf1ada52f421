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
