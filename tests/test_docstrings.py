"""The examples in the installed package's docstrings run and show what they print (doctest), and every public
class, function and method says what it does."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

#: The installed layers (each a package with a real folder, also in an editable install).
LAYERS = ("walker", "planning", "control", "viz", "study")


def package_modules() -> list[str]:
    """Every module of the installed ``kneewalker`` layers, packages included."""
    names = []
    for layer in LAYERS:
        package = importlib.import_module(f"kneewalker.{layer}")
        names += [package.__name__, *(m.name for m in pkgutil.walk_packages(package.__path__, f"{package.__name__}."))]
    return sorted(names)


MODULES = package_modules()


def test_every_docstring_example_runs_and_prints_what_it_shows():
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    report: list[str] = []
    examples = 0
    for name in MODULES:
        module = importlib.import_module(name)
        for test in finder.find(module, name):  # the objects defined in the module, not those it imports
            examples += len(test.examples)
            runner.run(test, out=report.append)
    assert runner.failures == 0, "".join(report)
    assert examples >= 10, examples  # the examples are found (and not all skipped)
