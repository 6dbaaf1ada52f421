"""One gait, whatever the mesh: the canonical mesh, the multi-start and the distinct optima it reports."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest

from kneewalker.planning import optimize_gait
from kneewalker.planning.optimize import CANONICAL_TOLERANCE, distinct_optima, gait_distance


@pytest.fixture(scope="module")
def plans(biped, planner):
    """The default gait planned from first meshes of 16, 24 and 40 segments to tolerances of 2e-5 to 2e-6 rad."""
    return {(segments, tolerance): optimize_gait(biped, planner=planner, segments=segments, tolerance=tolerance)
            for segments, tolerance in itertools.product((16, 24, 40), (2e-5, 1e-5, 2e-6))}


def test_the_default_gait_does_not_hang_on_the_first_mesh_or_the_tolerance(plans, default_gait):
    gaits = list(plans.values())
    worst = max(gait_distance(a, b) for a in gaits for b in gaits)
    assert worst < 1e-4  # the target; measured about 1e-11
    assert worst < 1e-9
    assert max(gait_distance(g, default_gait) for g in gaits) < 1e-9
    coefficients = np.array([g.coefficients for g in gaits])
    assert np.abs(coefficients - coefficients[0]).max() < 1e-8
    for g in gaits:
        assert g.checks.replay_error <= CANONICAL_TOLERANCE and g.solver.replay_tolerance == CANONICAL_TOLERANCE


def test_the_canonical_mesh_is_where_the_starts_meet(biped, planner, default_gait):
    """Four starts (perturbed guesses on first meshes of 24, 16, 40 and 20 segments) reach one optimum there."""
    gait = optimize_gait(biped, planner=planner, starts=4)
    assert gait.solver.starts == 4
    (optimum,) = gait.solver.optima
    assert optimum["starts"] == 4 and optimum["distance"] == 0.0
    assert gait_distance(gait, default_gait) < 1e-9
    assert gait.solver.iterations_total > default_gait.solver.iterations_total


def test_a_tighter_tolerance_is_kept_and_a_warm_start_keeps_its_branch(biped, planner, default_gait):
    tight = optimize_gait(biped, planner=planner, tolerance=1e-6)
    assert tight.checks.replay_error <= 1e-6 and tight.solver.replay_tolerance == 1e-6
    assert gait_distance(tight, default_gait) < 5e-3  # a finer mesh: its own discrete optimum, near
    warm = optimize_gait(biped, planner=planner, initial_guess=default_gait, step_length=0.56)
    assert warm.solver.optima is None and warm.solver.starts is None


def test_distinct_optima_groups_by_distance(default_gait, plans):
    far = plans[(16, 2e-5)]
    moved = replace(far, grid_q=far.grid_q + 1e-3)
    groups = distinct_optima([default_gait, far, moved])
    assert groups == [[0, 1], [2]]
    assert gait_distance(default_gait, moved) == pytest.approx(1e-3, rel=1e-6)


def test_the_starts_run_on_a_pool_alike(biped, planner, default_gait):
    """Starts 1 and on in worker processes: the same optima, the same gait."""
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=2) as pool:
        gait = optimize_gait(biped, planner=planner, starts=3, pool=pool)
    assert gait.solver.starts == 3 and gait.solver.optima[0]["starts"] == 3
    assert gait_distance(gait, default_gait) < 1e-9
