"""The walk in a real headless browser, the viewer's sockets, the plots, and the view command's errors."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import KNEEWALKER
from matplotlib.image import imread

from kneewalker.study import make_controller
from kneewalker.viz.meshcat_viewer import MeshcatViewer, ViewerError, gait_result
from kneewalker.viz.plots import (
    errors_figure,
    plot_errors,
    plot_gait_tile,
    plot_simulation,
    plot_torques,
    torques_figure,
)
from kneewalker.walker import Simulator

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--enable-unsafe-swiftshader", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking", "--disable-component-update",
                  "--disable-sync", "--window-size=800,600"]


def chromium() -> str:
    """Headless Chromium; installed from Debian's packages when missing (we run as root here)."""
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None and shutil.which("apt-get") and os.geteuid() == 0:
        subprocess.run(["apt-get", "update", "-qq"], capture_output=True, timeout=600, check=False)
        subprocess.run(["apt-get", "install", "-y", "-qq", "chromium"], capture_output=True, timeout=900, check=False)
        path = shutil.which("chromium")
    assert path, "headless Chromium is needed: apt-get install chromium"
    return path


def screenshot(url: str, out: Path, budget_ms: int) -> np.ndarray:
    profile = out.with_suffix(".profile")
    subprocess.run([chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={profile}", f"--virtual-time-budget={budget_ms}",
                    f"--screenshot={out}", url], capture_output=True, timeout=120, check=False)
    assert out.exists(), "Chromium wrote no screenshot"
    return imread(out)[:, :, :3]


def leg_pixels(img: np.ndarray) -> tuple[int, int]:
    """Counts of leg-A blue and leg-B orange pixels (shaded)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    blue = (b > 0.55) & (r < 0.35) & (b - r > 0.35)
    orange = (r > 0.7) & (g > 0.25) & (g < 0.7) & (b < 0.3)
    return int(blue.sum()), int(orange.sum())


@pytest.fixture(scope="module")
def walk(biped, default_gait):
    return Simulator(biped, make_controller("smc", biped, default_gait)).run(4)


@pytest.mark.browser
def test_saved_html_renders_the_walker_and_plays(biped, walk, tmp_path):
    with MeshcatViewer(biped) as viewer:
        html = viewer.save_html(tmp_path / "walk.html", walk)
    assert html.stat().st_size > 500_000  # self-contained: the viewer's scripts are inlined
    early = screenshot(html.as_uri(), tmp_path / "early.png", 300)
    late = screenshot(html.as_uri(), tmp_path / "late.png", 2300)
    for img in (early, late):
        blue, orange = leg_pixels(img)
        assert blue > 100 and orange > 100, (blue, orange)
    changed = np.abs(early - late).max(axis=2) > 0.1
    assert changed.sum() > 200


@pytest.mark.browser
def test_live_viewer_renders_and_listens_on_localhost_only(biped, default_gait, tmp_path):
    with MeshcatViewer(biped) as viewer:
        viewer.show(default_gait.q(0.3), centre=True)
        assert viewer.url.startswith("http://127.0.0.1:")
        addresses = listening_addresses(viewer.server.pid)
        assert len(addresses) >= 2  # ZMQ and web
        assert all(addr == "127.0.0.1" for addr, _ in addresses), addresses
        web_port = int(viewer.url.split(":")[2].split("/")[0])
        assert web_port in {port for _, port in addresses}
        img = screenshot(viewer.url, tmp_path / "live.png", 3000)
        blue, orange = leg_pixels(img)
        assert blue > 100 and orange > 100, (blue, orange)


def test_the_viewer_from_python_and_a_notebook(biped, walk):
    """``kneewalker.viz`` exports the viewer; a notebook shows it as a cell (an iframe of the 127.0.0.1 page) or
    as the static page, which plays the walk with no server."""
    import kneewalker.viz as viz

    assert viz.MeshcatViewer is MeshcatViewer and "MeshcatViewer" in viz.__all__
    with viz.MeshcatViewer(biped) as viewer:
        cell = viewer.jupyter_cell(height=300)
        html = cell._repr_html_()
        assert f'src="{viewer.url}' in html and 'height="300"' in html
        page = viewer.static_html(walk)
    assert page.lstrip().lower().startswith("<!doctype html") or "<html" in page[:500].lower()
    assert "animation" in page.lower() and len(page) > 100_000


def listening_addresses(pid: int) -> list[tuple[str, int]]:
    """(address, port) of every listening TCP socket of a process, from /proc."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = []
    for table, v6 in (("/proc/net/tcp", False), ("/proc/net/tcp6", True)):
        if not Path(table).exists():
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if state != "0A" or inode not in inodes:
                continue
            host_hex, port_hex = local.split(":")
            if v6:
                raw = bytes.fromhex(host_hex)
                words = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
                host = socket.inet_ntop(socket.AF_INET6, words)
            else:
                host = socket.inet_ntoa(bytes.fromhex(host_hex)[::-1])
            out.append((host, int(port_hex, 16)))
    return out


def test_occupied_port_is_a_clear_error(biped):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(ViewerError, match=f"port {port}"):
            MeshcatViewer(biped, port=port)


def test_plots_have_one_axis_per_joint_and_expected_size(walk, biped, default_gait, tmp_path):
    assert len(errors_figure(walk).axes) == 4
    assert len(torques_figure(walk).axes) == 4
    for fn, size in ((plot_errors, (800, 800)), (plot_torques, (800, 800)), (plot_simulation, (800, 1200))):
        path = fn(walk, tmp_path / f"{fn.__name__}.png")
        assert imread(path).shape[:2] == size
    tile = plot_gait_tile(biped, default_gait, tmp_path / "tile.png")
    assert imread(tile).shape[:2] == (400, 1200)


def test_gait_replay_advances_along_x(biped, default_gait):
    replay = gait_result(biped, default_gait, steps=3)
    starts = [replay.x_offset[s.start] for s in replay.step_slices()]
    assert len(starts) == 3 and np.all(np.diff(starts) > 0.4)


def test_view_corrupt_result_exits_2_with_one_line(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("[1, 2")
    proc = subprocess.run([KNEEWALKER, "view", "--result", str(bad), "--no-browser"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "bad.json" in lines[0] and "Traceback" not in proc.stderr


def test_view_without_a_browser_exits_2(tmp_path, walk):
    result = walk.save(tmp_path / "r.json")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "BROWSER", "WAYLAND_DISPLAY")}
    env["PATH"] = "/usr/bin/nonexistent"  # no browser can be found
    proc = subprocess.run([KNEEWALKER, "view", "--result", str(result)],
                          capture_output=True, text=True, timeout=60, env=env)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].startswith("kneewalker: error: no web browser found")


def test_view_html_writes_a_standalone_file(tmp_path, walk):
    result = walk.save(tmp_path / "r.json")
    out = tmp_path / "w.html"
    proc = subprocess.run([KNEEWALKER, "view", "--result", str(result), "--html", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    text = out.read_text()
    assert "<html" in text.lower() and len(text) > 500_000


@pytest.mark.slow
def test_a_notebook_shows_the_walk_inline_and_as_static_html(tmp_path):
    """A real notebook, executed by a Jupyter kernel: the live viewer as a cell, the walk as a static page."""
    import nbclient
    import nbformat

    cells = [
        "from kneewalker.walker import Biped\n"
        "from kneewalker.viz import MeshcatViewer, gait_result\n"
        "from kneewalker.planning import optimize_gait\n"
        "biped = Biped.default()\n"
        "walk = gait_result(biped, optimize_gait(biped), steps=1)\n"
        "viewer = MeshcatViewer(biped)\n"
        "viewer.jupyter_cell(height=300)",
        "from IPython.display import HTML\n"
        "page = viewer.static_html(walk)\n"
        "viewer.close()\n"
        "HTML(page)",
    ]
    notebook = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in cells])
    nbclient.NotebookClient(notebook, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    live, static = (cell.outputs[-1]["data"]["text/html"] for cell in notebook.cells)
    assert "<iframe" in live and "http://127.0.0.1:" in live
    assert len(static) > 100_000 and "animation" in static.lower()
