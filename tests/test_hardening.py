"""Hardening: outputs follow the umask, sweeps never resume another setup's cells, the viewer's server ends
with the viewer whatever ends it, bounds are checked before any work, bad API arguments name themselves."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import KNEEWALKER

from kneewalker.control import ComputedTorque, TorqueQP
from kneewalker.study.parallel import Payload, Workers
from kneewalker.study.robustness import CELLS_FILE, SweepGrid, parse_range, sweep
from kneewalker.walker import DataFileError, InvalidArgumentError, Simulator, WalkSettings
from kneewalker.walker.files import write_text_atomic


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_every_output_follows_the_umask(default_gait, biped, tmp_path, umask):
    from kneewalker.study import StudyContext, run_scenario
    from kneewalker.viz.plots import plot_simulation

    result = run_scenario(StudyContext(biped, default_gait), "ctm", steps=1)
    old = os.umask(umask)
    try:
        paths = [default_gait.save(tmp_path / "g.json"), result.save(tmp_path / "r.json"),
                 write_text_atomic(tmp_path / "report.md", "text"), plot_simulation(result, tmp_path / "f.png")]
    finally:
        os.umask(old)
    for path in paths:
        assert _mode(path) == 0o666 & ~umask, (path.name, oct(_mode(path)))


@pytest.fixture(scope="module")
def other_gait(biped, planner):
    from kneewalker.planning import optimize_gait

    return optimize_gait(biped, step_length=0.5, planner=planner)


def test_a_sweep_never_resumes_cells_of_another_setup(biped, default_gait, other_gait, tmp_path):
    grid, one = SweepGrid(["ctm"], [30.0], [1.0], 1), Workers(1)
    first = sweep(Payload.of(biped, default_gait), grid, out_dir=tmp_path, workers=one)
    assert first.computed == 1
    assert sweep(Payload.of(biped, default_gait), grid, out_dir=tmp_path, workers=one).computed == 0  # same setup
    with pytest.raises(DataFileError, match="another setup.*--fresh"):
        sweep(Payload.of(biped, other_gait), grid, out_dir=tmp_path, workers=one)
    with pytest.raises(DataFileError, match="another setup"):
        sweep(Payload.of(biped, default_gait, WalkSettings("python")), grid, out_dir=tmp_path, workers=one)
    again = sweep(Payload.of(biped, other_gait), grid, out_dir=tmp_path, workers=one, fresh=True)
    assert again.computed == 1
    setup = json.loads((tmp_path / "sweep-setup.json").read_text())
    cells = [json.loads(line) for line in (tmp_path / CELLS_FILE).read_text().splitlines()]
    assert [c["setup"] for c in cells] == [setup["setup"]]


def test_bounds_are_checked_before_any_work(biped, default_gait, tmp_path):
    with pytest.raises(InvalidArgumentError, match="more than the"):
        parse_range("0:1e9:1e-9", "--ankle-limits")
    with pytest.raises(InvalidArgumentError, match="steps must be from 1 to 10000"):
        Simulator(biped, ComputedTorque(biped.dynamics_model(), default_gait)).run(10**9)
    with pytest.raises(InvalidArgumentError, match="min_step_length"):
        Simulator(biped, ComputedTorque(biped.dynamics_model(), default_gait), min_step_length=float("nan"))
    with pytest.raises(InvalidArgumentError, match="min_step_length"):
        Simulator(biped, ComputedTorque(biped.dynamics_model(), default_gait), min_step_length=-1)
    qp = TorqueQP(biped.dynamics_model(), default_gait, torque_limits=(20.0, np.inf, np.inf, np.inf))
    with pytest.raises(InvalidArgumentError, match="q must be 4 finite"):
        qp.torque(0.1, np.full(4, np.nan), np.zeros(4))
    for bad in (None, float("nan"), 1e308, -1.0, "40"):
        with pytest.raises(InvalidArgumentError, match="omega_n"):
            ComputedTorque(biped.dynamics_model(), default_gait, omega_n=bad)


def test_bad_api_arguments_name_themselves(biped):
    q = np.array([0.1, 0.2, np.pi - 0.1, np.pi - 0.2])
    with pytest.raises(InvalidArgumentError, match="x0"):
        biped.points(q, x0=float("nan"))
    with pytest.raises(InvalidArgumentError, match="x0"):
        biped.points(q, x0="1.0")
    assert biped.foot_point_jacobian([0.0] * 6, True).shape == (2, 6)
    with pytest.raises(InvalidArgumentError, match="swing"):
        biped.foot_point_jacobian([0.0] * 6, "yes")
    with pytest.raises(InvalidArgumentError, match="q_float"):
        biped.foot_point_jacobian([0.0] * 5, True)
    with pytest.raises(InvalidArgumentError, match="q_rel"):
        biped.floating_state([0.0] * 3)


@pytest.mark.parametrize("size", [4, 16, 200])
def test_finiteness_checks_are_exact_and_silent(size):
    """all_finite agrees with numpy's entry-by-entry test on NaN, both infinities (whose sum is NaN) and finite
    entries whose sum overflows, small arrays and large, without a numpy warning."""
    import warnings

    from kneewalker.walker.validate import all_finite

    cases = {"finite": np.linspace(-1.0, 1.0, size), "overflowing sum": np.full(size, 1e308)}
    for name, value in (("nan", np.nan), ("+inf", np.inf), ("-inf", -np.inf)):
        cases[name] = np.linspace(-1.0, 1.0, size)
        cases[name][size // 2] = value
    cases["inf - inf"] = np.linspace(-1.0, 1.0, size)
    cases["inf - inf"][:2] = np.inf, -np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name, values in cases.items():
            assert all_finite(values) == bool(np.isfinite(values).all()), name
            assert all_finite(values.reshape(-1, 2)) == bool(np.isfinite(values).all()), name


def test_dynamics_names_a_non_finite_argument_without_warnings(biped):
    import warnings

    v = np.zeros(4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for bad in (np.nan, np.inf):
            with pytest.raises(InvalidArgumentError, match="q must be finite"):
                biped.dynamics(np.array([0.1, bad, np.pi, np.pi]), v)
        M, C, G = biped.dynamics(np.array([0.1, -0.2, np.pi - 0.1, np.pi - 0.2]), v)
    assert np.isfinite(M).all() and np.allclose(M, M.T) and np.isfinite(G).all()


def _start_view(gait_file: Path, cwd: Path) -> tuple[subprocess.Popen, int]:
    proc = subprocess.Popen([KNEEWALKER, "view", "--gait", str(gait_file), "--no-browser"], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    line = proc.stdout.readline()
    assert "viewer: http://127.0.0.1:" in line, (line, proc.stderr.read() if proc.poll() is not None else "")
    port = int(line.split("127.0.0.1:")[1].split("/")[0])
    return proc, port


def _server_pids(port: int) -> list[int]:
    from test_viz import listening_addresses

    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if any(p == port for _, p in listening_addresses(int(entry.name))):
                    out.append(int(entry.name))
            except OSError:
                continue
    return out


@pytest.mark.browser
@pytest.mark.parametrize("how", [signal.SIGTERM, signal.SIGHUP, signal.SIGKILL], ids=["TERM", "HUP", "KILL"])
def test_the_viewer_server_ends_with_the_viewer(default_gait, tmp_path, how):
    gait_file = default_gait.save(tmp_path / "gait.json")
    proc, port = _start_view(gait_file, tmp_path)
    try:
        assert _server_pids(port), "the server is not listening"
        proc.send_signal(how)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 20
        while _server_pids(port) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not _server_pids(port), f"the Meshcat server outlived {how.name}"
    finally:
        if proc.poll() is None:
            proc.kill()
