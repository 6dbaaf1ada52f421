"""One controller registry: a controller is its class plus one registration, which the CLI, the scenarios and the
sweep all read; a package registers its own through an entry point."""

from __future__ import annotations

import os
import subprocess

import pytest
from conftest import KNEEWALKER

from kneewalker.control import ComputedTorque
from kneewalker.study import (
    ControllerEntry,
    Payload,
    StudyContext,
    SweepGrid,
    Workers,
    controller_entry,
    controller_names,
    register_controller,
    run_scenario,
    sweep,
    unregister_controller,
)
from kneewalker.study.cli import main
from kneewalker.walker import InvalidArgumentError


class SlowComputedTorque(ComputedTorque):
    """A user's controller: computed torque with its own default natural frequency."""


TOY = ControllerEntry("toy-ctm", "computed torque with a user's defaults", SlowComputedTorque, {"omega_n": 40.0})


@pytest.fixture
def toy():
    register_controller(TOY)
    try:
        yield TOY
    finally:
        unregister_controller(TOY.name)


def test_the_built_in_controllers_are_registered_in_order():
    assert controller_names() == ("ctm", "smc", "qp", "hzd", "hzd-smc")
    assert controller_names(passive_ankle=True) == ("hzd", "hzd-smc")
    assert controller_entry("qp").takes_torque_limits and not controller_entry("ctm").takes_torque_limits
    assert dict(controller_entry("smc").settings) == {"omega_n": 15.0, "epsilon": 0.5, "eta_c": 1.0,
                                                      "K": [21.0, 16.0, 5.0, 5.0]}  # the paper's gains


def test_a_registered_controller_is_in_simulate_help_and_walks_as_its_class_does(toy, biped, default_gait, capsys):
    with pytest.raises(SystemExit) as done:
        main(["simulate", "--help"])
    assert done.value.code == 0
    help_text = " ".join(capsys.readouterr().out.split())
    assert "toy-ctm" in help_text and "computed torque with a user's defaults" in help_text
    context = StudyContext(biped, default_gait)
    mine, theirs = (run_scenario(context, name, steps=1) for name in ("toy-ctm", "ctm"))
    assert mine.info.controller == "SlowComputedTorque"
    assert mine.steps_completed == theirs.steps_completed == 1
    assert (mine.q == theirs.q).all() and (mine.T == theirs.T).all()  # the same law, built from the registration


def test_a_registered_controller_runs_in_a_sweep(toy, biped, default_gait, tmp_path):
    grid = SweepGrid(["ctm", "toy-ctm"], [30.0], [1.0], 1)
    result = sweep(Payload.of(biped, default_gait), grid, out_dir=tmp_path, workers=Workers(1))
    rows = {r["controller"]: r for r in result.rows}
    assert set(rows) == {"ctm", "toy-ctm"}
    assert rows["toy-ctm"]["steps_completed"] == rows["ctm"]["steps_completed"] == 1
    assert rows["toy-ctm"]["max_abs_error"] == rows["ctm"]["max_abs_error"]
    assert (tmp_path / "heatmap_toy-ctm.png").is_file()


def test_registration_errors_name_what_is_wrong(toy):
    with pytest.raises(InvalidArgumentError, match="registered already"):
        register_controller(ControllerEntry("toy-ctm", "another", ComputedTorque))
    register_controller(TOY)  # the same entry again is no error
    with pytest.raises(InvalidArgumentError, match="lower case"):
        ControllerEntry("Toy CTM", "bad name", ComputedTorque)
    with pytest.raises(InvalidArgumentError, match="factory must be a class or a function"):
        ControllerEntry("toy2", "no factory", 42)
    with pytest.raises(InvalidArgumentError, match="built-in"):
        unregister_controller("ctm")
    with pytest.raises(InvalidArgumentError, match="controller must be one of ctm, smc, qp, hzd, hzd-smc, toy-ctm"):
        controller_entry("pid")


PLUGIN = '''
from kneewalker.control import ComputedTorque
from kneewalker.study.controllers import ControllerEntry

class PluginTorque(ComputedTorque):
    pass

ENTRY = ControllerEntry("plugin-ctm", "a plug-in's computed torque", PluginTorque, {"omega_n": 40.0})
'''


def test_a_package_registers_its_controller_through_an_entry_point(tmp_path):
    """A distribution on the path that declares a ``kneewalker.controllers`` entry point: the installed console
    script offers its controller and walks it."""
    (tmp_path / "kw_plugin.py").write_text(PLUGIN)
    info = tmp_path / "kw_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: kw-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[kneewalker.controllers]\nplugin-ctm = kw_plugin:ENTRY\n")
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    shown = subprocess.run([KNEEWALKER, "simulate", "--help"], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert shown.returncode == 0, shown.stderr
    assert "plugin-ctm" in shown.stdout
    walked = subprocess.run([KNEEWALKER, "simulate", "--controller", "plugin-ctm", "--steps", "1",
                             "--output", str(tmp_path / "walk.json")], capture_output=True, text=True, env=env,
                            cwd=tmp_path)
    assert walked.returncode == 0, walked.stderr
    assert "steps completed: 1 of 1" in walked.stdout
    # a broken plug-in is a one-line error naming it, not a traceback
    (tmp_path / "kw_plugin.py").write_text("raise ImportError('no such thing')\n")
    broken = subprocess.run([KNEEWALKER, "simulate", "--help"], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert broken.returncode == 2
    assert "plugin-ctm" in broken.stderr and "failed to load" in broken.stderr and "Traceback" not in broken.stderr
