"""What a user gets from ``pip install .``: one import namespace, every source file, a working command.

These tests look at the installed distribution (``importlib.metadata``) and
run the installed ``kneewalker`` console script from a temporary folder, so
that nothing is found through the source tree.
"""

from __future__ import annotations

import importlib.metadata as md
import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import KNEEWALKER, REPO

PRODUCT = ("walker", "planning", "control", "viz", "study")


def _installed() -> md.Distribution:
    """The installed distribution's metadata (a build leaves ``kneewalker.egg-info`` in the source tree too)."""
    found = [d for d in md.distributions(name="kneewalker") if Path(d.locate_file("")).resolve() != REPO]
    assert found, "kneewalker is not installed"
    return found[0]


def _installed_files() -> list[str]:
    return [str(f) for f in _installed().files or []]


def _editable() -> bool:
    text = _installed().read_text("direct_url.json") or "{}"
    return bool(json.loads(text).get("dir_info", {}).get("editable"))


def test_the_package_is_imported_from_the_installed_distribution():
    import kneewalker.walker

    where = Path(kneewalker.walker.__file__).resolve()
    if _editable():
        pytest.skip("an editable install maps kneewalker onto the source tree by design")
    # The venv may live inside the clone (the README puts it in .venv): what matters is site-packages.
    assert "site-packages" in where.parts, f"kneewalker.walker imported from outside site-packages: {where}"
    assert (REPO / "walker") not in where.parents, f"kneewalker.walker imported from the source tree: {where}"


def test_every_product_source_file_is_installed():
    if _editable():
        pytest.skip("an editable install has no file list")
    installed = {f for f in _installed_files() if f.startswith("kneewalker/")}
    sources = [p.relative_to(REPO).as_posix() for layer in PRODUCT for p in (REPO / layer).rglob("*.py")]
    sources += [p.relative_to(REPO).as_posix() for p in (REPO / "urdf").glob("*.urdf")]
    sources += [p.relative_to(REPO).as_posix() for p in (REPO / "planning" / "data").rglob("*") if p.is_file()]
    assert len(sources) > 30
    missing = [s for s in sources if f"kneewalker/{s}" not in installed]
    assert not missing, f"not in the installed distribution: {missing}"


def test_only_kneewalker_is_installed_at_the_top_level():
    if _editable():
        pytest.skip("an editable install has no file list")
    tops = {f.split("/")[0] for f in _installed_files()
            if f.endswith(".py") and not f.startswith("..") and ".dist-info" not in f}
    assert tops == {"kneewalker"}
    assert (_installed().read_text("top_level.txt") or "kneewalker").split() == ["kneewalker"]


def test_python_control_coexists_with_kneewalker_control():
    code = ("import control, kneewalker.control\n"
            "from kneewalker.control import ComputedTorque\n"
            "g = control.tf([1], [1, 1])\n"
            "print(control.__name__, kneewalker.control.__name__, float(control.dcgain(g)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd="/")
    assert out.stdout.split() == ["control", "kneewalker.control", "1.0"]


def _run(args: list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([KNEEWALKER, *args], capture_output=True, text=True, timeout=timeout, cwd=cwd)


def test_console_script_info_gait_and_simulate_from_another_directory(tmp_path):
    info = _run(["info"], tmp_path)
    assert info.returncode == 0, info.stderr
    assert "total mass" in info.stdout and "75.000 kg" in info.stdout
    gait = _run(["gait", "-o", "g.json"], tmp_path)
    assert gait.returncode == 0, gait.stderr
    assert json.loads((tmp_path / "g.json").read_text())["format"] == "kneewalker-gait"
    sim = _run(["simulate", "--gait", "g.json", "--controller", "ctm", "--steps", "1", "-o", "r.json"], tmp_path)
    assert sim.returncode == 0, sim.stderr
    result = json.loads((tmp_path / "r.json").read_text())
    assert result["steps_completed"] == 1 and result["failure"] is None


@pytest.mark.slow
def test_console_script_reproduce_quick_from_another_directory(tmp_path):
    proc = _run(["reproduce", "--quick", "--no-html", "-o", "out"], tmp_path, timeout=600)
    assert proc.returncode == 0, proc.stderr
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    assert results["settings"]["steps"] == 2 and results["claims"]
    assert (tmp_path / "out" / "report.md").read_text().startswith("# kneewalker reproduce")
