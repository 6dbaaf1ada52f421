"""Other bodies: files know their body, defaults scale with it, checks warn, as a user meets them."""

from __future__ import annotations

import dataclasses
import math
import subprocess

import numpy as np
import pytest
from conftest import KNEEWALKER

from kneewalker.control import ComputedTorque
from kneewalker.planning import Gait, GaitOptions, optimize_gait
from kneewalker.planning.gait_nlp import similar_step
from kneewalker.planning.optimize import gait_warnings
from kneewalker.study.scenarios import torque_warnings
from kneewalker.walker import Biped, BodyMismatchError, SimResult, Simulator, urdf_variant


@pytest.fixture(scope="module")
def child(tmp_path_factory):
    """A 23 kg child with a 0.65 m leg (masses x0.31, lengths x0.70), its URDF and its gait planned by the CLI."""
    folder = tmp_path_factory.mktemp("child")
    urdf = urdf_variant(Biped.default().urdf_path, mass_scale=0.31, length_scale=0.70, output=folder / "child.urdf")
    proc = _cli(["gait", "--urdf", str(urdf), "-o", "child.json"], folder)
    assert proc.returncode == 0, proc.stderr
    return folder, urdf, proc


def _cli(argv: list[str], cwd) -> subprocess.CompletedProcess:
    return subprocess.run([KNEEWALKER, *argv], capture_output=True, text=True, timeout=300, cwd=cwd)


def test_similar_steps_keep_the_froude_number(biped, tmp_path):
    assert similar_step(biped) == (0.55, 0.88) and GaitOptions.similar(biped) == GaitOptions()
    small = Biped.from_urdf(urdf_variant(biped.urdf_path, length_scale=0.7, output=tmp_path / "small.urdf"))
    (l0, t0), (l1, t1) = similar_step(biped), similar_step(small)
    froude = [(length / t) ** 2 / (9.81 * b.body.leg_length)
              for (length, t), b in (((l0, t0), biped), ((l1, t1), small))]
    assert froude[1] == pytest.approx(froude[0], rel=1e-12)
    assert l1 / l0 == pytest.approx(small.body.leg_length / biped.body.leg_length, rel=1e-12)


@pytest.mark.slow
def test_the_child_plans_at_its_own_scale_and_walks(child):
    folder, urdf, proc = child
    assert "scaled from the default walker's by dynamic similarity" in proc.stderr
    gait = Gait.load(folder / "child.json")
    assert gait.step_length == pytest.approx(0.385, abs=1e-3) and gait.step_time == pytest.approx(0.736, abs=1e-3)
    assert "warning" not in proc.stdout and "gait profile score (thigh, knee)" in proc.stdout
    for controller in ("ctm", "smc"):
        walk = _cli(["simulate", "--urdf", str(urdf), "--gait", "child.json", "--controller", controller], folder)
        assert walk.returncode == 0 and "steps completed: 4 of 4" in walk.stdout, walk.stdout + walk.stderr


@pytest.mark.slow
def test_a_file_of_another_body_is_refused_in_one_line(child):
    folder, urdf, _ = child
    walk = _cli(["simulate", "--urdf", str(urdf), "--controller", "ctm", "--steps", "1", "-o", "child_walk.json"],
                folder)
    assert walk.returncode == 0, walk.stderr
    for argv in (["simulate", "--gait", "child.json", "--controller", "ctm"],
                 ["sweep", "--gait", "child.json", "--ankle-limits", "10", "--mass-scales", "1", "-o", "sweep"],
                 ["view", "--result", "child_walk.json", "--html", "walk.html"]):
        proc = _cli(argv, folder)
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1, (argv, proc.stderr)
        assert "another body" in lines[0] and "kneewalker.urdf" in lines[0] and "child" in lines[0]
    assert not (folder / "walk.html").exists() and not (folder / "sweep").exists()


@pytest.mark.slow
def test_the_library_refuses_another_body_unless_asked(child, biped):
    folder, urdf, _ = child
    gait = Gait.load(folder / "child.json")
    controller = ComputedTorque(biped.dynamics_model(), gait)
    with pytest.raises(BodyMismatchError, match="child.urdf"):
        Simulator(biped, controller)
    assert Simulator(biped, controller, allow_other_body=True).step_time == gait.step_time
    # The reference's step time is the default: a 0.74 s gait is not held to the adult's 0.88 s.
    own = Biped.from_urdf(urdf)
    assert Simulator(own, ComputedTorque(own.dynamics_model(), gait)).step_time == gait.step_time


@pytest.mark.slow
def test_adult_steps_on_the_child_warn(child):
    _, urdf, _ = child
    gait = optimize_gait(Biped.from_urdf(urdf), step_length=0.55, step_time=0.88)
    warnings = " | ".join(gait_warnings(gait))
    assert "knee flexion" in warnings and "friction ratio" in warnings and "impact mismatch" in warnings
    assert "of the reach" in warnings


def test_the_default_gait_passes_its_checks(default_gait):
    assert gait_warnings(default_gait) == []


def test_tracked_torques_far_above_the_plan_are_named_with_where(default_gait, biped):
    result = Simulator(biped, ComputedTorque(biped.dynamics_model(), default_gait)).run(2)
    planned = np.abs(default_gait.grid_T).max(axis=0)
    before = torque_warnings(result, planned)
    assert not any(w.startswith("the ankle") for w in before)
    kicked = SimResult(**{**result.__dict__, "T": result.T.copy()})
    k = int(np.flatnonzero(result.step == 1)[5])  # 5 ms after the first touchdown
    kicked.T[k, 0] = 3.0 * planned[0]
    (warning,) = [w for w in torque_warnings(kicked, planned) if w not in before]
    assert warning.startswith("the ankle reaches") and "just after an impact" in warning
    assert math.isclose(float(warning.split()[3]), 3.0 * planned[0], rel_tol=1e-3)


def test_a_closed_pipe_is_not_an_error(tmp_path):
    proc = subprocess.run(["bash", "-c", f"'{KNEEWALKER}' info | head -1; exit ${{PIPESTATUS[0]}}"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0 and proc.stdout.startswith("walker") and proc.stderr == ""


@pytest.mark.parametrize(("change", "words"), [
    (('<origin xyz="0 0 0.429" rpy="0 0 0"/>\n  </joint>', '<origin xyz="0 0 0.729" rpy="0 0 0"/>\n  </joint>'),
     "its centre of mass is 0.3000 m from the hip"),
    (('<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>',
      '<inertia ixx="2" ixy="0" ixz="0" iyy="2" iyz="0" izz="2"/>'), "it has rotational inertia"),
])
def test_a_hat_off_the_hip_is_refused_naming_the_link(biped, tmp_path, change, words):
    from kneewalker.walker import URDFError

    text = biped.urdf_path.read_text()
    assert change[0] in text
    path = tmp_path / "hat.urdf"
    path.write_text(text.replace(change[0], change[1], 1))
    with pytest.raises(URDFError, match="link 'hat'") as error:
        Biped.from_urdf(path)
    assert words in str(error.value) and "no torso joint" in str(error.value)


@pytest.mark.parametrize("radius", [0.02, 0.30])
def test_the_visuals_follow_the_foot_radius(biped, tmp_path, radius):
    """The foot disc's visual stays on its collision cylinder, and the shank's box reaches down to the arc centre."""
    import yourdfpy

    path = urdf_variant(biped.urdf_path, foot_radius=radius, output=tmp_path / "feet.urdf")
    variant = Biped.from_urdf(path)
    assert variant.foot_radius == pytest.approx(radius)
    assert variant.body.shank.length == pytest.approx(biped.body.shank.length)  # the sole stays put
    robot = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False).robot
    for name in (variant.body.link_names[0], variant.body.link_names[3]):
        link = next(link for link in robot.links if link.name == name)
        (collision,) = link.collisions
        centre = collision.origin[2, 3]
        assert centre == pytest.approx(-variant.body.foot_centre_below_knee)
        discs = [v for v in link.visuals if v.geometry.cylinder is not None]
        boxes = [v for v in link.visuals if v.geometry.box is not None]
        assert discs and all(v.origin[2, 3] == pytest.approx(centre) and v.geometry.cylinder.radius == radius
                             for v in discs)
        assert all(v.origin[2, 3] - v.geometry.box.size[2] / 2 == pytest.approx(centre) for v in boxes)


def test_a_first_compile_is_reported_and_left_out_of_the_real_time_factor(biped, default_gait, capsys):
    from kneewalker.study.cli import print_metrics

    result = Simulator(biped, ComputedTorque(biped.dynamics_model(), default_gait)).run(1)
    assert result.info.setup_seconds >= 0.0
    slow = dataclasses.replace(result, info=dataclasses.replace(result.info, setup_seconds=4.2))
    print_metrics(slow)
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert "4.2 s to build the compiled closed loop" in line
    assert f"real-time factor: {slow.metrics().real_time_factor:.1f}x" in line
