"""The examples in the installed package's docstrings run and show what they print (doctest), and every public
class, function and method says what it does."""

from __future__ import annotations

import doctest
import importlib
import inspect
import pkgutil

import pytest

from kneewalker.study.docs import REFERENCE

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


#: The examples that run a whole (reduced) study: a minute together, so they run with the slow tests.
WHOLE_STUDY = {"kneewalker.study.paper.reproduce", "kneewalker.study.claims.evaluate_claims",
               "kneewalker.study.ensemble.run_ensemble", "kneewalker.study.paper.render_report"}


def run_examples(module_name: str, keep) -> int:
    """Run the docstring examples of one module whose doctest name ``keep`` accepts; returns how many ran."""
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    report: list[str] = []
    examples = 0
    for test in finder.find(importlib.import_module(module_name), module_name):  # defined there, not imported
        if keep(test.name):
            examples += len(test.examples)
            runner.run(test, out=report.append)
    assert runner.failures == 0, "".join(report)
    return examples


#: The modules whose examples plan gaits and walk them (2 to 9 s each, about 50 s together): with the slow tests.
WALKING_EXAMPLES = {"kneewalker.study.scenarios", "kneewalker.viz.plots", "kneewalker.viz.meshcat_viewer",
                    "kneewalker.walker.result", "kneewalker.planning.gait", "kneewalker.control.gains",
                    "kneewalker.control.zero_dynamics", "kneewalker.study.robustness", "kneewalker.planning.optimize",
                    "kneewalker.planning.human", "kneewalker.study.parallel"}


@pytest.mark.parametrize("module_name", [pytest.param(name, marks=pytest.mark.slow) if name in WALKING_EXAMPLES
                                         else name for name in MODULES])
def test_the_docstring_examples_run_and_print_what_they_show(module_name):
    run_examples(module_name, lambda name: name not in WHOLE_STUDY)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(WHOLE_STUDY))
def test_the_whole_study_examples_run_and_print_what_they_show(name):
    assert run_examples(name.rsplit(".", 1)[0], lambda test: test == name) >= 3


def test_the_examples_are_found():
    finder = doctest.DocTestFinder(exclude_empty=True)
    found = sum(len(test.examples) for name in MODULES for test in finder.find(importlib.import_module(name), name))
    assert found >= 500, found  # every exported class and function has one (below); none is skipped
    assert WALKING_EXAMPLES | {name.rsplit(".", 1)[0] for name in WHOLE_STUDY} <= set(MODULES)  # run, if slow


def exported() -> list[tuple[str, object]]:
    """The classes and functions a user imports: the API reference's pages and each layer's ``__all__``."""
    objects = [(f"{module}.{name}", getattr(importlib.import_module(module), name))
               for _, listed in REFERENCE.values() for module, name in listed]
    for layer in LAYERS:
        package = importlib.import_module(f"kneewalker.{layer}")
        objects += [(f"{package.__name__}.{name}", getattr(package, name)) for name in package.__all__]
    return [(name, obj) for name, obj in objects if inspect.isclass(obj) or inspect.isfunction(obj)]


def test_every_exported_class_and_function_has_an_example():
    """Each class and function on a page of the API reference or in a layer's ``__all__`` shows how it is used
    (an example the doctests above run)."""
    objects = exported()
    assert len(objects) > 150  # the reference pages and the five layers' exports
    missing = sorted({name for name, obj in objects if ">>>" not in (inspect.getdoc(obj) or "")})
    assert not missing, f"{len(missing)} without an example in their docstring: {', '.join(missing)}"


def public_callables(module) -> list[tuple[str, object]]:
    """(qualified name, object) of the module's public functions and classes and of those classes' public methods
    and properties, all defined in the module (an alias or a closure bound to another name is not listed)."""
    out = []
    for name, obj in vars(module).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
            continue
        if inspect.isfunction(obj) and obj.__name__ == name:
            out.append((f"{module.__name__}.{name}", obj))
        elif inspect.isclass(obj) and obj.__name__ == name:
            out.append((f"{module.__name__}.{name}", obj))
            for member_name, member in vars(obj).items():
                if member_name.startswith("_"):
                    continue
                if isinstance(member, property) or inspect.isfunction(getattr(member, "__func__", member)):
                    out.append((f"{module.__name__}.{name}.{member_name}", getattr(obj, member_name)
                                if not isinstance(member, property) else member))
    return out


def test_every_public_class_function_and_method_has_a_docstring():
    objects = [item for name in MODULES for item in public_callables(importlib.import_module(name))]
    assert len(objects) > 500  # the walk sees the package
    missing = [name for name, obj in objects if not inspect.getdoc(obj)]
    assert not missing, f"{len(missing)} without a docstring: {', '.join(missing)}"
