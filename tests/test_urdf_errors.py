"""A corpus of broken URDFs: each raises URDFError naming the file, element and value."""

from __future__ import annotations

import subprocess
import xml.etree.ElementTree as ET

import pytest
from conftest import KNEEWALKER, find, set_attribute, write_mutated_urdf

from kneewalker.walker import Biped, URDFError, WalkerError

_set = set_attribute


def _remove_foot(root):
    link = find(root, "link", "shank_b")
    link.remove(link.find("collision"))


def _extra_joint(root):
    ET.SubElement(root, "link", name="toe")
    j = ET.SubElement(root, "joint", name="toe_joint", type="revolute")
    ET.SubElement(j, "parent", link="shank_b")
    ET.SubElement(j, "child", link="toe")
    ET.SubElement(j, "axis", xyz="0 1 0")
    ET.SubElement(j, "limit", lower="-1", upper="1", effort="1", velocity="1")


def _branch(root):
    # Three revolute joints, but the swing knee hangs off the stance thigh.
    find(root, "joint", "knee_b").find("parent").set("link", "thigh_a")


def _fix_hip(root):
    find(root, "joint", "hip").set("type", "fixed")


def _missing_link(root):
    find(root, "joint", "knee_b").find("child").set("link", "ghost")


def _not_robot(root):
    root.tag = "model"


CASES = {
    "continuous_joint": (_set("joint", "knee_a", None, "type", "continuous"), ["knee_a", "continuous"]),
    "prismatic_joint": (_set("joint", "hip", None, "type", "prismatic"), ["hip", "prismatic"]),
    "wrong_axis": (_set("joint", "knee_b", "axis", "xyz", "1 0 0"), ["knee_b", "<axis>", "1.0, 0.0, 0.0"]),
    "negative_mass": (_set("link", "thigh_b", "inertial/mass", "value", "-7.5"), ["thigh_b", "mass", "-7.5"]),
    "zero_mass": (_set("link", "shank_a", "inertial/mass", "value", "0"), ["shank_a", "mass", "0"]),
    "inertia_not_pd": (_set("link", "thigh_a", "inertial/inertia", "iyy", "-0.144"), ["thigh_a", "inertia",
                                                                                       "positive-definite"]),
    "inertia_triangle": (_set("link", "shank_b", "inertial/inertia", "izz", "5.0"), ["shank_b", "inertia"]),
    "missing_foot": (_remove_foot, ["shank_b", "cylinder", "found 0"]),
    "foot_axis": (_set("link", "shank_a", "collision/origin", "rpy", "0 0 0"), ["shank_a", "axis"]),
    "foot_radius_negative": (_set("link", "shank_a", "collision/geometry/cylinder", "radius", "-0.1"),
                             ["shank_a", "radius", "-0.1"]),
    "feet_differ": (_set("link", "shank_b", "collision/geometry/cylinder", "radius", "0.15"),
                    ["shank_b", "same radius", "0.15"]),
    "four_revolute": (_extra_joint, ["toe_joint", "three revolute joints", "found 4"]),
    "two_revolute": (_fix_hip, ["found 2"]),
    "branch": (_branch, ["thigh_a", "serial chain", "'hip', 'knee_b'"]),
    "missing_link": (_missing_link, ["knee_b", "ghost"]),
    "legs_differ": (_set("link", "shank_b", "inertial/mass", "value", "5.0"), ["shank_b", "identical", "mass"]),
    "not_standing_straight": (_set("joint", "hip", "origin", "xyz", "0.05 0 0.429"), ["hip", "<origin>",
                                                                                     "straight"]),
    "not_robot": (_not_robot, ["<model>", "<robot>"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_broken_urdf_raises_urdf_error(tmp_path, case):
    mutate, words = CASES[case]
    path = write_mutated_urdf(tmp_path, case, mutate)
    with pytest.raises(URDFError) as info:
        Biped.from_urdf(path)
    message = str(info.value)
    assert str(path) in message
    for word in words:
        assert word in message, (word, message)
    assert isinstance(info.value, WalkerError) and isinstance(info.value, ValueError)


def test_missing_file_and_bad_xml(tmp_path):
    with pytest.raises(URDFError, match="file not found"):
        Biped.from_urdf(tmp_path / "nope.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(URDFError, match="not well-formed XML.*line 1"):
        Biped.from_urdf(bad)


@pytest.mark.parametrize("case", ["negative_mass", "wrong_axis"])
def test_cli_bad_urdf_exits_2_with_one_line(tmp_path, case):
    path = write_mutated_urdf(tmp_path, case, CASES[case][0])
    proc = subprocess.run([KNEEWALKER, "info", "--urdf", str(path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert str(path) in lines[0]
    assert proc.stdout == ""


def test_cli_info_prints_the_model():
    proc = subprocess.run([KNEEWALKER, "info"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    assert "75.000 kg" in proc.stdout and "0.186" in proc.stdout and "thigh" in proc.stdout


def test_cli_help_lists_every_command():
    proc = subprocess.run([KNEEWALKER, "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    for command in ("info", "gait", "simulate", "reproduce", "sweep", "view"):
        assert command in proc.stdout
    gait_help = subprocess.run([KNEEWALKER, "gait", "--help"], capture_output=True,
                               text=True, timeout=60).stdout
    assert "default ./gait.json" in gait_help
    reproduce_help = subprocess.run([KNEEWALKER, "reproduce", "--help"], capture_output=True, text=True,
                                    timeout=60).stdout
    assert "90% / 110% plants" in reproduce_help and "%%" not in reproduce_help
