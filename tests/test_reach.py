"""The reach at touchdown (cross-checked with the numeric walker) and the continuation families built on it."""

from __future__ import annotations

import itertools
import math
import subprocess

import numpy as np
import pytest
from conftest import KNEEWALKER

from kneewalker.planning import GaitPlanner, JointRanges, optimize_gait, optimize_gaits
from kneewalker.planning.reach import pose_bounds, touchdown_reach
from kneewalker.walker import InvalidArgumentError

RANGES = JointRanges()


def _ground_poses(biped, stance_knee: float, hip: float, swing_knee: float) -> list[np.ndarray]:
    """Every pose with these three relative angles and the swing foot on the ground, by the numeric walker:
    the stance shank angle is scanned over (-pi/2, pi/2) and each sign change of the foot height bisected."""
    def height(shank: float) -> float:
        return biped.swing_foot_height(np.array([shank, stance_knee, hip, swing_knee]), coords="relative")

    grid = np.linspace(-math.pi / 2, math.pi / 2, 181)
    heights = [height(x) for x in grid]
    poses = []
    for k in range(len(grid) - 1):
        if heights[k] * heights[k + 1] > 0:
            continue
        lo, hi = grid[k], grid[k + 1]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if height(lo) * height(mid) > 0 else (lo, mid)
        poses.append(np.array([0.5 * (lo + hi), stance_knee, hip, swing_knee]))
    return poses


def test_the_reach_pose_lands_both_feet_inside_the_ranges_by_the_numeric_walker(biped):
    reach = touchdown_reach(biped, RANGES.knee_flexion, RANGES.thigh_angle)
    lo, hi = pose_bounds(RANGES.knee_flexion, RANGES.thigh_angle)
    assert np.all(reach.pose >= lo - 1e-7) and np.all(reach.pose <= hi + 1e-7)
    assert abs(biped.swing_foot_height(reach.pose, coords="relative")) < 1e-9
    assert biped.foot_distance(reach.pose, coords="relative") == pytest.approx(reach.step_length, abs=1e-9)
    # The longest step pins the trailing knee at its flexion limit and the thighs at their widest angle.
    assert math.degrees(-reach.pose[1]) == pytest.approx(65.0, abs=1e-4)
    assert abs(math.degrees(reach.pose[2])) == pytest.approx(45.0, abs=1e-4)


def test_no_pose_the_numeric_walker_finds_steps_further_than_the_reach(biped, rng):
    # Two implementations: IPOPT on the CasADi twin against an enumeration with Pinocchio's kinematics. The
    # maximum sits on a vertex of the three free angles' box, so the vertices and midpoints find it exactly;
    # random poses inside the ranges must all fall short.
    reach = touchdown_reach(biped, RANGES.knee_flexion, RANGES.thigh_angle).step_length
    lo, hi = pose_bounds(RANGES.knee_flexion, RANGES.thigh_angle)
    levels = [(lo[j], 0.5 * (lo[j] + hi[j]), hi[j]) for j in (1, 2, 3)]
    angles = list(itertools.product(*levels)) + [tuple(rng.uniform(lo[1:], hi[1:])) for _ in range(60)]
    # _ground_poses scans the stance shank over its whole range, so every pose it returns is inside the bounds.
    distances = [biped.foot_distance(pose, coords="relative")
                 for triple in angles for pose in _ground_poses(biped, *triple)]
    assert len(distances) > 40
    assert max(distances) == pytest.approx(reach, abs=1e-8)


def test_wider_ranges_reach_further_and_the_reach_is_kept_per_body(biped):
    default = touchdown_reach(biped, RANGES.knee_flexion, RANGES.thigh_angle)
    wider = touchdown_reach(biped, RANGES.knee_flexion, (-math.radians(50), math.radians(50)))
    assert wider.step_length > default.step_length + 0.02
    assert touchdown_reach(biped.copy(), RANGES.knee_flexion, RANGES.thigh_angle) is default
    with pytest.raises(ValueError):
        default.pose[0] = 0.0  # the cached pose is shared, so it is read-only


def test_a_step_beyond_the_reach_raises_before_any_solver_is_built(biped):
    planner = GaitPlanner(biped)
    reach = planner.require_reach(0.5, RANGES)
    with pytest.raises(InvalidArgumentError, match=r"beyond the reach of kneewalker\.urdf at touchdown, 0\.801"):
        optimize_gait(biped, step_length=reach + 1e-3, planner=planner)
    with pytest.raises(InvalidArgumentError, match="0.9 m is beyond the reach"):
        optimize_gaits(biped, [0.6, 0.9], planner=planner)  # every member is checked before the first solve
    assert not planner._solvers


@pytest.mark.parametrize("kwargs", [{}, {"step_lengths": [0.6], "speeds": [0.7]}, {"speeds": []},
                                    {"step_lengths": [0.6, 0.65], "step_time": -1.0},
                                    {"step_lengths": [0.6], "mesh": [0.5, 0.5]},
                                    {"speeds": [0.7], "step_time": 0.8}, {"speeds": [1e-5]}, {"speeds": [-1.0]}])
def test_a_bad_family_request_raises_before_solving(biped, kwargs):
    planner = GaitPlanner(biped)
    with pytest.raises(InvalidArgumentError):
        optimize_gaits(biped, planner=planner, **kwargs)
    assert not planner._solvers


def test_a_speed_family_sets_each_step_time_and_every_member_meets_the_checks(biped, planner):
    seen = []
    family = optimize_gaits(biped, speeds=[0.6, 0.7], step_length=0.55, planner=planner,
                            on_member=lambda k, length, step_time: seen.append((k, length, step_time)))
    assert [(k, length) for k, length, _ in seen] == [(0, 0.55), (1, 0.55)]
    for gait, speed, (_, _, step_time) in zip(family, [0.6, 0.7], seen, strict=True):
        assert gait.step_time == pytest.approx(0.55 / speed, rel=1e-12)
        assert step_time == gait.step_time
        assert biped.foot_distance(gait.grid_q[-1]) == pytest.approx(0.55, abs=1e-6)
        assert gait.checks.replay_error <= gait.solver.replay_tolerance
        assert gait.solver.touchdown_reach == pytest.approx(0.80101, abs=1e-4)
    # The second member warm-starts from the first: fewer iterations than the first's cold passes.
    assert family[1].solver.iterations_total < family[0].solver.iterations_total


def test_the_family_commands_print_a_row_per_member_and_flag_the_reach(tmp_path):
    speeds = subprocess.run([KNEEWALKER, "gait", "--speeds", "0.6,0.7", "-o", str(tmp_path / "s.json")],
                            capture_output=True, text=True, timeout=300)
    assert speeds.returncode == 0, speeds.stderr
    rows = [line.split() for line in speeds.stdout.splitlines() if line.startswith("  ")]
    assert [(float(r[0]), float(r[1]), float(r[2])) for r in rows] == [(0.55, 0.917, 0.6), (0.55, 0.786, 0.7)]
    assert "gait 2 of 2: step length 0.55 m, step time 0.786 s" in speeds.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s_0.600mps.json", "s_0.700mps.json"]
    assert "note:" not in speeds.stdout
    lengths = subprocess.run([KNEEWALKER, "gait", "--step-lengths", "0.75:0.8:0.05", "-o", str(tmp_path / "l.json")],
                             capture_output=True, text=True, timeout=300)
    assert lengths.returncode == 0, lengths.stderr
    reach = {float(r[0]): float(r[3]) for r in (line.split() for line in lengths.stdout.splitlines())
             if r and r[0].startswith("0.")}
    assert reach == {0.75: pytest.approx(93.6, abs=0.05), 0.8: pytest.approx(99.9, abs=0.05)}
    assert "note: 0.8 m within 3% of the reach at touchdown (0.801 m" in lengths.stdout
