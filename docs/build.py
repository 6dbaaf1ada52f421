"""Build kneewalker's documentation: write the generated pages, then run Sphinx with warnings as errors.

Usage (from anywhere, with the package and its ``docs`` extra installed)::

    python docs/build.py [--out DIR] [--results RESULTS_JSON]

Generated under ``docs/_generated`` (never edited by hand):

* ``study/``: ``kneewalker reproduce --future-work`` run now, or the
  ``results.json`` given with ``--results``; the study page renders its report, so every number on it comes
  from that file;
* ``limits.md``: the argument bounds, from :mod:`kneewalker.walker.validate`;
* ``api/``: one page per public module of the installed package.

The CLI page renders the argparse parser itself, the benchmarks page ``benchmarks/latest.txt`` (the output of
``benchmarks/run.py``), and the tutorials are executed as the pages are built.
"""

from __future__ import annotations

import argparse
import importlib
import json
import pkgutil
import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
GENERATED = HERE / "_generated"
LAYERS = ("walker", "planning", "control", "viz", "study")
LAYER_TITLES = {"walker": "model and simulator", "planning": "gait planning", "control": "controllers",
                "viz": "viewer and plots", "study": "the study and the CLI"}


def public_modules(layer: str) -> list[str]:
    """The installed layer's modules whose names do not start with an underscore."""
    package = importlib.import_module(f"kneewalker.{layer}")
    return sorted(f"kneewalker.{layer}.{m.name}" for m in pkgutil.iter_modules(package.__path__)
                  if not m.name.startswith("_"))


def write_api() -> None:
    out = GENERATED / "api"
    out.mkdir(parents=True, exist_ok=True)
    index = ["API reference", "=============", "",
             "Every public module of the installed package, rendered from its docstrings. Each layer's package "
             "page lists the names it exports; they are documented in the module that defines them.", ""]
    for layer in LAYERS:
        modules = public_modules(layer)
        package = f"kneewalker.{layer}"
        title = f"``{package}``: {LAYER_TITLES[layer]}"
        lines = [title, "=" * len(title), "", f".. automodule:: {package}", "   :no-members:", "",
                 ".. toctree::", "   :maxdepth: 1", ""]
        lines += [f"   {m}" for m in modules]
        (out / f"{package}.rst").write_text("\n".join(lines) + "\n")
        for module in modules:
            head = f"``{module}``"
            options = "".join(f"   :{o}:\n" for o in ("members", "undoc-members", "ignore-module-all",
                                                          "show-inheritance"))
            (out / f"{module}.rst").write_text(f"{head}\n{'=' * len(head)}\n\n.. automodule:: {module}\n{options}")
        index.append(f"* :doc:`{package}`")
    index += ["", ".. toctree::", "   :hidden:", ""] + [f"   kneewalker.{layer}" for layer in LAYERS]
    (out / "index.rst").write_text("\n".join(index) + "\n")


def write_limits() -> None:
    from kneewalker.study.cli import limits_table

    (GENERATED / "limits.md").write_text(limits_table() + "\n")


def write_study(results: Path | None) -> None:
    """The study's files: a fresh ``kneewalker reproduce`` (or the given results.json, re-rendered)."""
    from kneewalker.study.paper import render_report

    out = GENERATED / "study"
    if results is None:
        if out.exists():
            shutil.rmtree(out)
        script = shutil.which("kneewalker", path=str(Path(sys.executable).parent)) or "kneewalker"
        subprocess.run([script, "reproduce", "-o", str(out), "--no-html", "--future-work"], check=True)
    else:
        out.mkdir(parents=True, exist_ok=True)
        data = json.loads(Path(results).read_text())
        (out / "results.json").write_text(json.dumps(data))
        (out / "report.md").write_text(render_report(data))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=HERE / "_build" / "html", help="HTML folder")
    parser.add_argument("--results", type=Path, help="render this results.json instead of running the study")
    args = parser.parse_args()
    GENERATED.mkdir(exist_ok=True)
    write_api()
    write_limits()
    write_study(args.results)
    from sphinx.cmd.build import build_main

    shutil.rmtree(HERE / "_build", ignore_errors=True)  # a page removed from the sources leaves no stale copy

    return build_main(["-W", "--keep-going", "-n", "-b", "html", "-d", str(HERE / "_build" / "doctrees"),
                       str(HERE), str(args.out)])


if __name__ == "__main__":
    sys.exit(main())
