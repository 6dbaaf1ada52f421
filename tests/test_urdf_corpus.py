"""A URDF corpus built from the shipped walker by mutations: one clean error naming the element, or acceptance.

Together with ``test_urdf_errors.py`` (18 kinds) this covers well over 40 kinds of mutation. The
cases that once leaked urdfdom's multi-line C++ messages are also run through the command line:
exactly one line on stderr.
"""

from __future__ import annotations

import subprocess
import xml.etree.ElementTree as ET

import pytest
from conftest import KNEEWALKER, find, set_attribute, write_mutated_urdf

from kneewalker.walker import Biped, URDFError
from kneewalker.walker.biped import DEFAULT_URDF

_set = set_attribute


def _duplicate(tag, name):
    def mutate(root):
        clone = ET.fromstring(ET.tostring(find(root, tag, name)))
        root.append(clone)
    return mutate


def _mesh(filename):
    def mutate(root):
        geometry = find(root, "link", "thigh_a").find("visual/geometry")
        for child in list(geometry):
            geometry.remove(child)
        ET.SubElement(geometry, "mesh", filename=filename)
    return mutate


def _remove(tag, name, path):
    def mutate(root):
        el = find(root, tag, name)
        el.remove(el.find(path))
    return mutate


def _two_cylinders(root):
    link = find(root, "link", "shank_b")
    link.append(ET.fromstring(ET.tostring(link.find("collision"))))


def _orphan_link(root):
    ET.SubElement(root, "link", name="floating_box")


def _two_parents(root):
    j = ET.SubElement(root, "joint", name="second_parent", type="fixed")
    ET.SubElement(j, "parent", link="thigh_a")
    ET.SubElement(j, "child", link="shank_b")


def _mimic(root):
    ET.SubElement(find(root, "joint", "knee_b"), "mimic", joint="knee_a")


def _unnamed_link(root):
    find(root, "link", "hat").attrib.pop("name")


def _rename(root):
    # Renaming links and joints consistently keeps a valid walker.
    for old, new in (("shank_a", "left_shin"), ("thigh_a", "left_thigh")):
        find(root, "link", old).set("name", new)
        for joint in root.iter("joint"):
            for role in ("parent", "child"):
                el = joint.find(role)
                if el is not None and el.get("link") == old:
                    el.set("link", new)


def _extra_fixed_link(root):
    # A massless marker hung on the HAT by a fixed joint: drawn, but no change to the dynamics.
    link = ET.SubElement(root, "link", name="backpack")
    visual = ET.SubElement(link, "visual")
    ET.SubElement(ET.SubElement(visual, "geometry"), "box", size="0.2 0.1 0.3")
    joint = ET.SubElement(root, "joint", name="backpack_mount", type="fixed")
    ET.SubElement(joint, "parent", link="hat")
    ET.SubElement(joint, "child", link="backpack")


def _both_feet(radius):
    def mutate(root):
        for shank in ("shank_a", "shank_b"):
            find(root, "link", shank).find("collision/geometry/cylinder").set("radius", radius)
    return mutate


def _local_mesh(tmp_path):
    (tmp_path / "thigh.stl").write_text("solid thigh\nendsolid thigh\n")
    return _mesh("thigh.stl")


#: name -> (mutation, words every message must hold). Valid mutations hold None.
CASES = {
    "foot_origin_nan": (_set("link", "shank_a", "collision/origin", "xyz", "0 0 nan"),
                        ["shank_a", "<collision><origin> xyz", "nan"]),
    "origin_inf": (_set("joint", "hip", "origin", "xyz", "0 0 inf"), ["joint 'hip'", "<origin> xyz", "inf"]),
    "rpy_words": (_set("joint", "knee_a", "origin", "rpy", "zero zero zero"), ["knee_a", "rpy"]),
    "axis_nan": (_set("joint", "knee_b", "axis", "xyz", "0 nan 0"), ["knee_b", "<axis> xyz", "nan"]),
    "axis_two_numbers": (_set("joint", "knee_b", "axis", "xyz", "0 1"), ["knee_b", "<axis> xyz", "3 finite"]),
    "mass_nan": (_set("link", "thigh_b", "inertial/mass", "value", "nan"), ["thigh_b", "<mass> value", "nan"]),
    "mass_word": (_set("link", "thigh_b", "inertial/mass", "value", "heavy"), ["thigh_b", "<mass> value"]),
    "inertia_inf": (_set("link", "shank_b", "inertial/inertia", "iyy", "inf"), ["shank_b", "<inertia> iyy"]),
    "radius_nan": (_set("link", "shank_a", "collision/geometry/cylinder", "radius", "nan"),
                   ["shank_a", "<cylinder> radius", "nan"]),
    "box_two_numbers": (_set("link", "hat", "visual/geometry/sphere", "radius", "1 2"), ["hat", "<sphere> radius"]),
    "limit_effort_nan": (_set("joint", "hip", "limit", "effort", "nan"), ["hip", "<limit> effort"]),
    "duplicate_link": (_duplicate("link", "hat"), ["link 'hat'", "two <link>"]),
    "duplicate_joint": (_duplicate("joint", "hat_mount"), ["joint 'hat_mount'", "two <joint>"]),
    "unnamed_link": (_unnamed_link, ["<link>", "no name"]),
    "mesh_etc_passwd": (_mesh("/etc/passwd"), ["thigh_a", "<mesh> filename", "not a mesh"]),
    "mesh_file_url_missing": (_mesh("file:///nowhere/thigh.stl"), ["thigh_a", "<mesh> filename", "not found"]),
    "mesh_http": (_mesh("http://example.org/thigh.stl"), ["thigh_a", "<mesh> filename", "only local meshes"]),
    "mesh_package_missing": (_mesh("package://walker/meshes/thigh.stl"), ["thigh_a", "<mesh> filename",
                                                                          "package folders"]),
    "mesh_relative_missing": (_mesh("meshes/thigh.stl"), ["thigh_a", "<mesh> filename", "not found"]),
    "foot_radius_huge": (_both_feet("50"), ["shank_a", "radius", "50", "exceeds the leg"]),
    "two_foot_cylinders": (_two_cylinders, ["shank_b", "found 2"]),
    "orphan_link": (_orphan_link, ["single root", "floating_box"]),
    "two_parents": (_two_parents, ["second_parent", "two parents"]),
    "mimic": (_mimic, ["knee_b", "<mimic>"]),
    "missing_inertial": (_remove("link", "thigh_a", "inertial"), ["thigh_a", "<inertial>"]),
    "knee_above_hip": (_set("joint", "hip", "origin", "xyz", "0 0 -0.429"), ["hip", "straight"]),
    "valid_renamed": (_rename, None),
    "valid_extra_fixed_link": (_extra_fixed_link, None),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_corpus_case_is_rejected_with_one_clean_error_or_accepted(tmp_path, case):
    mutate, words = CASES[case]
    path = write_mutated_urdf(tmp_path, case, mutate)
    if words is None:
        assert Biped.from_urdf(path).total_mass > 0
        return
    with pytest.raises(URDFError) as info:
        Biped.from_urdf(path)
    message = str(info.value)
    assert message.startswith(str(path)) and "\n" not in message
    for word in words:
        assert word in message, (word, message)


def test_a_local_mesh_is_accepted(tmp_path):
    path = write_mutated_urdf(tmp_path, "mesh", _local_mesh(tmp_path))
    assert Biped.from_urdf(path).body.name


def test_a_packaged_mesh_is_found_in_package_dirs(tmp_path):
    (tmp_path / "walker" / "meshes").mkdir(parents=True)
    (tmp_path / "walker" / "meshes" / "thigh.stl").write_text("solid t\nendsolid t\n")
    path = write_mutated_urdf(tmp_path, "pkg", _mesh("package://walker/meshes/thigh.stl"))
    with pytest.raises(URDFError, match="package folders"):
        Biped.from_urdf(path)
    assert Biped.from_urdf(path, package_dirs=[str(tmp_path)]).body.name


def test_encoding_size_and_file_kind(tmp_path):
    utf16 = tmp_path / "utf16.urdf"
    utf16.write_bytes(DEFAULT_URDF.read_text().encode("utf-16"))
    with pytest.raises(URDFError, match="not UTF-8"):
        Biped.from_urdf(utf16)
    big = tmp_path / "big.urdf"
    big.write_text(DEFAULT_URDF.read_text().replace("<robot", "<!-- " + "x" * (9 * 2**20) + " -->\n<robot", 1))
    with pytest.raises(URDFError, match="larger than the 8 MiB"):
        Biped.from_urdf(big)
    with pytest.raises(URDFError, match="not a regular file"):
        Biped.from_urdf(tmp_path)
    empty = tmp_path / "empty.urdf"
    empty.write_text("")
    with pytest.raises(URDFError, match="not well-formed"):
        Biped.from_urdf(empty)


@pytest.mark.parametrize("case", ["foot_origin_nan", "axis_nan", "duplicate_link", "utf16"])
def test_the_cli_prints_one_line_where_urdfdom_used_to_print_many(tmp_path, case):
    if case == "utf16":
        path = tmp_path / "utf16.urdf"
        path.write_bytes(DEFAULT_URDF.read_text().encode("utf-16"))
    else:
        path = write_mutated_urdf(tmp_path, case, CASES[case][0])
    proc = subprocess.run([KNEEWALKER, "info", "--urdf", str(path)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert str(path) in proc.stderr and "Traceback" not in proc.stderr
