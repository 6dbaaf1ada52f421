"""Continuation families: the predictors of the next member's errors, mesh and gait, and a family that uses them."""

from __future__ import annotations

import numpy as np
import pytest

from kneewalker.planning import optimize_gaits
from kneewalker.planning.collocation import uniform_mesh
from kneewalker.planning.continuation import MAX_GROWTH, predicted_errors, predicted_guess

ERROR = 1e-6


def test_unchanged_errors_predict_unchanged_errors_whatever_the_earlier_mesh():
    mesh = uniform_mesh(24)
    errors = np.full(24, ERROR)
    assert np.array_equal(predicted_errors(mesh, errors, mesh, errors, 1.0), errors)
    # The member before on a mesh twice as fine: the same error constants, 32x smaller errors (5th order).
    fine = uniform_mesh(48)
    assert np.allclose(predicted_errors(fine, np.full(48, ERROR / 32), mesh, errors, 1.0), errors, rtol=1e-12)


def test_a_growing_error_is_extrapolated_where_it_grows_and_by_the_step_ratio():
    mesh = uniform_mesh(24)
    before = np.full(24, ERROR)
    last = before.copy()
    last[10:13] *= 8.0
    grown = np.zeros(24, bool)
    grown[9:14] = True  # the error constants take the largest of each segment's neighbours
    for ratio, factor in ((1.0, 8.0), (0.5, np.sqrt(8.0)), (2.0, 64.0), (0.0, 1.0)):
        predicted = predicted_errors(mesh, before, mesh, last, ratio)
        assert np.allclose(predicted[grown] / last[grown], factor, rtol=1e-12)
        assert np.array_equal(predicted[~grown], last[~grown])


def test_the_growth_is_capped_and_never_predicts_a_fall():
    mesh = uniform_mesh(24)
    before = np.full(24, ERROR)
    last = before.copy()
    last[5] *= 1e4
    last[18] /= 100.0  # small by chance here: not taken as a trend
    predicted = predicted_errors(mesh, before, mesh, last, 1.0)
    assert predicted[5] == pytest.approx(last[5] * MAX_GROWTH, rel=1e-12)
    assert np.all(predicted >= last)


@pytest.fixture(scope="module")
def family(biped):
    from kneewalker.planning import GaitPlanner

    return optimize_gaits(biped, [0.55, 0.60, 0.65, 0.70], planner=GaitPlanner(biped))


def test_the_predictions_start_once_two_members_continued_one_branch(family):
    assert [g.solver.continued for g in family] == [False, True, True, True]  # the first is a cold solve
    assert [g.solver.predicted for g in family] == [False, False, False, True]


def test_the_secant_prediction_is_closer_to_the_next_gait_than_the_last_gait_is(family):
    _, first, second, third = family
    guess = predicted_guess(first, second, 1.0, third.step_length, third.step_time)
    times = np.linspace(0.0, third.step_time, 201)
    actual = third.interpolate(times)
    # The secant errs by the second difference (O(step^2)), the last member by the first (O(step)).
    for k, name in enumerate(("q", "v", "T")):
        secant = np.abs(guess.interpolate(times)[k] - actual[k]).max()
        naive = np.abs(second.interpolate(times)[k] - actual[k]).max()
        assert secant < 0.7 * naive, name
    same = predicted_guess(first, second, 0.0, second.step_length, second.step_time)
    assert np.array_equal(same.grid_q, second.grid_q) and np.allclose(same.grid_v, second.grid_v, atol=1e-12)


def test_a_member_started_from_the_predictions_meets_the_tolerance_in_one_warm_pass(biped, family):
    first, predicted = family[0], family[-1]
    assert predicted.checks.replay_error <= predicted.solver.replay_tolerance
    assert predicted.solver.refinements == 0 and predicted.solver.start == "continuation"
    assert predicted.solver.iterations_total < first.solver.iterations_total / 2
    assert biped.foot_distance(predicted.grid_q[-1]) == pytest.approx(0.70, abs=1e-6)
