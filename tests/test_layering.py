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


def module_name(path) -> str:
    """The installed name of a source file: ``planning/gait.py`` is ``kneewalker.planning.gait``."""
    parts = ["kneewalker", *path.relative_to(REPO).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """Module -> the kneewalker modules it imports at run time, at the top or inside a function.

    ``from package import name`` is an import of the submodule ``package.name`` if there is one, else of the
    package itself (its ``__init__``). Imports under ``if TYPE_CHECKING:`` never run and are left out.
    """
    paths = {module_name(p): p for layer in ALLOWED for p in (REPO / layer).rglob("*.py")}

    def known(name: str) -> str | None:
        while name and name not in paths:
            name = name.rpartition(".")[0]
        return name or None

    graph = {}
    for module, path in paths.items():
        tree = ast.parse(path.read_text())
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        type_only = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
                     and "TYPE_CHECKING" in ast.unparse(node.test) for sub in node.body for n in ast.walk(sub)}
        deps = set()
        for node in ast.walk(tree):
            if id(node) in type_only:
                continue
            if isinstance(node, ast.Import):
                deps |= {known(a.name) for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")[:len(package.split(".")) - node.level + 1]
                    base = ".".join(anchor + ([base] if base else []))
                deps |= {f"{base}.{a.name}" if f"{base}.{a.name}" in paths else known(base) for a in node.names}
        graph[module] = deps - {None, module}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``graph`` (its modules in order, the first repeated last), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 1:
                return path[path.index(dep):] + [dep]
            if dep not in state and (cycle := visit(dep)):
                return cycle
        state[node] = 2
        path.pop()
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_the_cycle_finder_finds_a_circle_through_a_function_level_import(tmp_path):
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert find_cycle(graph) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_circles_not_even_through_imports_inside_functions():
    graph = import_graph()
    assert {"kneewalker.planning.gait", "kneewalker.study.cli", "kneewalker.walker.simulator"} <= set(graph)
    # the graph sees imports inside functions: the CLI builds the docs site only when asked
    assert "kneewalker.study.docs" in graph["kneewalker.study.cli"]
    cycle = find_cycle(graph)
    assert cycle is None, "import circle: " + " -> ".join(cycle)
