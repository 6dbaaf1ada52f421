"""Humanoid and human URDFs reduced to the planar walker: the segments against Pinocchio's own inertias, the walker
URDF, the limits, the refusals; each reduced body planned and walked."""

from __future__ import annotations

import subprocess

import numpy as np
import pinocchio as pin
import pytest
from conftest import KNEEWALKER

from kneewalker.control.robots import robot_urdf
from kneewalker.study.humanoids import humanoid_walk
from kneewalker.walker import Biped
from kneewalker.walker.errors import URDFError
from kneewalker.walker.humanoid import reduce_humanoid

EXPECTED = {
    "talos": ("leg_left_3_joint", "leg_left_4_joint", "leg_left_5_joint"),
    "g1": ("left_hip_pitch_joint", "left_knee_joint", "left_ankle_pitch_joint"),
    "human": ("left_hip_Z", "left_knee_Z", "left_ankle_Z"),
    "romeo": ("LHipPitch", "LKneePitch", "LAnklePitch"),
    "icub": ("l_hip_pitch", "l_knee", "l_ankle_pitch"),
}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_the_reduction_keeps_the_legs_inertia_about_their_joints(name):
    """CRBA's diagonal at the hip and knee pitch joints (the inertia of what they move, about their axes) equals
    the reduced segments' by the parallel-axis theorem; the masses add up to the humanoid's."""
    urdf = robot_urdf(name)
    body = reduce_humanoid(urdf)
    assert body.joints == EXPECTED[name]
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    q = pin.neutral(model)
    M = pin.crba(model, data, q)
    pin.computeJointJacobians(model, data, q)
    hip, knee = (model.idx_vs[model.getJointId(n)] for n in body.joints[:2])
    axes = [pin.getJointJacobian(model, data, model.getJointId(n), pin.WORLD)[3:6, v]
            for n, v in zip(body.joints[:2], (hip, knee), strict=True)]
    tilt = float(np.arccos(min(1.0, abs(axes[0] @ axes[1]) / np.linalg.norm(axes[0]) / np.linalg.norm(axes[1]))))
    t, s = body.thigh, body.shank
    about_hip = t.inertia + t.mass * t.com**2 + s.inertia + s.mass * (t.length + s.com) ** 2
    about_knee = s.inertia + s.mass * s.com**2
    assert about_hip == pytest.approx(M[hip, hip], rel=1e-9)
    # The walker's knee turns about the hip's axis; a URDF whose knee axis is tilted from it (iCub's, by 6e-6 rad)
    # puts M's knee entry about its own: the two agree to that tilt.
    assert about_knee == pytest.approx(M[knee, knee], rel=1e-9 + 2.0 * tilt)
    assert 2 * (t.mass + s.mass) + body.hip_mass == pytest.approx(sum(i.mass for i in model.inertias), rel=1e-12)
    assert 0 < t.com < t.length and 0 < s.com < s.length and 0 < body.foot_radius < s.length
    efforts = model.effortLimit
    ankle_v = model.idx_vs[model.getJointId(body.joints[2])]
    assert body.torque_limits == (efforts[ankle_v], efforts[knee], efforts[hip], efforts[knee])


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_the_walker_urdf_is_the_reduced_body(name, tmp_path):
    body = reduce_humanoid(robot_urdf(name))
    biped = Biped.from_urdf(body.write_urdf(tmp_path / f"{name}.urdf"))
    loaded = biped.body
    for a, b in ((loaded.thigh, body.thigh), (loaded.shank, body.shank)):
        assert (a.mass, a.length, a.com, a.inertia) == pytest.approx((b.mass, b.length, b.com, b.inertia), rel=1e-5)
    assert loaded.foot_radius == pytest.approx(body.foot_radius, rel=1e-5)
    assert biped.total_mass == pytest.approx(body.total_mass, rel=1e-5)
    assert Biped.from_humanoid(robot_urdf(name), output=tmp_path / "again.urdf").total_mass == biped.total_mass


def test_robots_without_legs_and_bad_names_are_one_line_errors(tmp_path):
    with pytest.raises(URDFError, match="no two legs"):
        reduce_humanoid(robot_urdf("ur5"))
    with pytest.raises(URDFError, match="no joint 'left_hip'"):
        reduce_humanoid(robot_urdf("g1"), joints=("left_hip", "left_knee_joint", "left_ankle_pitch_joint"))
    with pytest.raises(URDFError, match="no such URDF file"):
        reduce_humanoid(tmp_path / "none.urdf")
    with pytest.raises(URDFError, match="foot_radius"):
        reduce_humanoid(robot_urdf("g1"), foot_radius=2.0)
    named = reduce_humanoid(robot_urdf("talos"), joints=EXPECTED["talos"], foot_radius=0.1)
    assert named.foot_radius == 0.1 and named.foot_radius_from == "given"


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_each_reduced_body_plans_and_walks(name, tmp_path):
    """The scaled default gait, 4 steps with CTM and SMC, and the QP within the robot's effort limits."""
    walk = humanoid_walk(robot_urdf(name), tmp_path / f"{name}.urdf", name=name)
    by = {w.controller: w for w in walk.walks}
    for kind in ("ctm", "smc", "qp"):
        assert by[kind].steps == 4 and by[kind].failure is None, (name, kind, by[kind])
    assert by["qp"].within_limits
    assert np.all(np.asarray(by["qp"].peak_torques) <= np.asarray(walk.body.torque_limits) * (1 + 1e-9))


def test_the_reduce_command(tmp_path):
    proc = subprocess.run([KNEEWALKER, "reduce", "g1", "-o", "g1.urdf"], capture_output=True, text=True,
                          cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "left_knee_joint" in proc.stdout and "torque limits" in proc.stdout and (tmp_path / "g1.urdf").is_file()
    proc = subprocess.run([KNEEWALKER, "reduce", "ur5", "-o", "ur5.urdf"], capture_output=True, text=True,
                          cwd=tmp_path, timeout=120)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and "no two legs" in proc.stderr
    assert not (tmp_path / "ur5.urdf").exists()
