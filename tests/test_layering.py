"""The architecture: each layer imports only the layers below it, as installed under ``kneewalker``.

Layers, bottom up: ``walker`` (model and simulator); ``planning`` and
``control`` (side by side: neither imports the other); ``viz``; ``study``
(the study API and the command line, the composition root).
"""

from __future__ import annotations

import ast
import subprocess
import sys

import pytest
from conftest import REPO

#: layer -> the kneewalker layers it may import.
ALLOWED = {
    "walker": set(),
    "planning": {"walker"},
    "control": {"walker"},
    "viz": {"walker", "planning"},
    "study": {"walker", "planning", "control", "viz"},
}


def kneewalker_imports(path) -> set[str]:
    """The kneewalker layers a source file imports (absolute ``kneewalker.X`` imports and relative ones)."""
    tree = ast.parse(path.read_text())
    own = path.relative_to(REPO).parts[0]
    out = set()
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                if node.level > len(path.relative_to(REPO).parts) - 1:
                    out.add("<outside the layer>")
                continue
            names = [node.module or ""]
        for name in names:
            parts = name.split(".")
            if parts[0] == "kneewalker" and len(parts) > 1:
                out.add(parts[1])
            elif parts[0] in ALLOWED:
                out.add(f"top-level {parts[0]}")  # would import the source tree, not the package
    out.discard(own)
    return out


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_each_layer_imports_only_the_layers_below(layer):
    files = sorted((REPO / layer).rglob("*.py"))
    assert files, layer
    for path in files:
        extra = kneewalker_imports(path) - ALLOWED[layer]
        assert not extra, f"{path.relative_to(REPO)} imports {sorted(extra)}"


def test_every_layer_is_checked():
    layers = {p.name for p in REPO.iterdir() if (p / "__init__.py").is_file()}
    assert layers == set(ALLOWED)


#: What ``control`` may take from the bottom layer: the error hierarchy and the virtual constraints, the data
#: type the gait planner hands the HZD controller. Neither knows the walker model (checked below).
CONTROL_USES = {"kneewalker.walker.errors", "kneewalker.walker.validate", "kneewalker.walker.virtual_constraints",
                "kneewalker.walker.tracking"}


def test_control_uses_only_the_model_free_modules_of_the_walker():
    for path in sorted((REPO / "control").rglob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("kneewalker.walker"):
                assert node.module in CONTROL_USES, f"{path.name} imports {node.module}"
    for module in CONTROL_USES:  # ... and those import nothing of the walker but the errors
        tree = ast.parse((REPO / "walker" / f"{module.rsplit('.', 1)[1]}.py").read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("kneewalker"):
                assert node.module == "kneewalker.walker.errors", f"{module} imports {node.module}"


def test_control_and_the_errors_load_without_the_model():
    code = ("import sys, kneewalker.control, kneewalker.walker.errors\n"
            "from kneewalker.control import ComputedTorque, HybridZeroDynamics, SlidingMode, TorqueQP\n"
            "heavy = sorted(m for m in ('pinocchio', 'yourdfpy', 'casadi', 'meshcat') if m in sys.modules)\n"
            "print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=REPO.parent)
    assert out.stdout.strip() == ""
