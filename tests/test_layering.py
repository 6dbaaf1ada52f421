"""The architecture: walker imports neither planning, control nor viz (but for the composition root)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
COMPOSITION_ROOT = {"walker/cli.py", "walker/study"}


def imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module.split(".")[0])
    return out


def _files(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


def test_walker_does_not_import_planning_control_or_viz():
    for path in _files("walker"):
        rel = path.relative_to(ROOT).as_posix()
        if rel in COMPOSITION_ROOT or any(rel.startswith(p + "/") for p in COMPOSITION_ROOT):
            continue
        assert not imported_packages(path) & {"planning", "control", "viz"}, rel


def test_control_depends_only_on_a_dynamics_interface():
    for path in _files("control"):
        used = imported_packages(path)
        assert not used & {"planning", "viz"}, path
        # From walker, control uses nothing but the error hierarchy.
        text = path.read_text()
        assert "from walker import" not in text and "walker.biped" not in text, path


def test_planning_and_viz_do_not_import_control():
    for package in ("planning", "viz"):
        for path in _files(package):
            assert "control" not in imported_packages(path), path
