"""The documentation site, built from the installed package: ``kneewalker docs``.

The pages (Markdown and MyST notebooks) live in the repository's ``docs/`` folder; this module holds what
makes them a site, so that the reference always documents the installed package:

* the generated pages, under ``docs/_generated`` (never edited by hand): a ``reproduce --future-work`` run (or
  a given ``results.json``) whose report is the study page and whose figures the method page quotes by
  substitution; the argument bounds (:func:`kneewalker.study.limits.limits_table`); the API reference, a page
  per group of what a user imports (:data:`REFERENCE`), then the internals, one page per public module;
* the Sphinx configuration (no ``conf.py``): MyST and myst-nb (the tutorials are executed as the pages are
  built), autodoc with napoleon's Google style, sphinx-argparse for the CLI from its own parser, the furo
  theme; every warning and every unresolved cross-reference is an error. Numpy's, Pinocchio's and CasADi's
  reference inventories cannot be fetched from a machine with only the package registries, so their types
  are left unlinked rather than linked to nothing;
* a Sphinx extension (this module's :func:`setup`) with three adjustments to the docstrings' conventions.

Needs the ``docs`` extra (``pip install ".[docs]"`` from the clone, as the README gives it).
"""

from __future__ import annotations

import importlib
import importlib.metadata
import pkgutil
import re
import shutil
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Any

from kneewalker.study.records import UNLIMITED
from kneewalker.study.result import StudyResult
from kneewalker.walker.errors import DataFileError, InvalidArgumentError, WalkerError


class DocsBuildError(WalkerError, RuntimeError):
    """The documentation built with warnings or errors (Sphinx lists them as it goes)."""

LAYERS = ("walker", "planning", "control", "viz", "study")
LAYER_TITLES = {"walker": "model and simulator", "planning": "gait planning", "control": "controllers",
                "viz": "viewer and plots", "study": "the study and the CLI"}


def public_modules(layer: str) -> list[str]:
    """The installed layer's modules whose names do not start with an underscore, with a subpackage's own
    modules after it (``kneewalker.walker.domains``, then ``kneewalker.walker.domains.base``...)."""
    package = importlib.import_module(f"kneewalker.{layer}")
    return sorted(m.name for m in pkgutil.walk_packages(package.__path__, prefix=f"kneewalker.{layer}.")
                  if not any(part.startswith("_") for part in m.name.split(".")))


#: The reference by what a user imports: page -> (title, the objects it documents as (module, name)); the module
#: pages (the internals) leave these out and point to them.
REFERENCE: dict[str, tuple[str, tuple[tuple[str, str], ...]]] = {
    "biped": ("The walker: ``Biped``", (
        ("kneewalker.walker.biped", "Biped"), ("kneewalker.walker.biped", "BipedDynamics"),
        ("kneewalker.walker.biped", "BipedData"))),
    "simulator": ("Walking it: ``Simulator``, ``WalkSettings`` and the result", (
        ("kneewalker.walker.simulator", "Simulator"), ("kneewalker.walker.settings", "WalkSettings"),
        ("kneewalker.walker.result", "SimResult"), ("kneewalker.walker.result", "WalkInfo"),
        ("kneewalker.walker.result", "Metrics"))),
    "gait": ("A gait: ``Gait``", (
        ("kneewalker.planning.gait", "Gait"), ("kneewalker.planning.gait", "GaitGrid"),
        ("kneewalker.planning.gait", "GaitChecks"), ("kneewalker.planning.gait", "SolverReport"))),
    "optimize_gait": ("Planning one: ``GaitOptions`` and ``optimize_gait``", (
        ("kneewalker.planning.gait_nlp", "GaitOptions"), ("kneewalker.planning.optimize", "optimize_gait"),
        ("kneewalker.planning.optimize", "GaitPlanner"))),
    "computed_torque": ("Computed torque: ``ComputedTorque``", (
        ("kneewalker.control.computed_torque", "ComputedTorque"),)),
    "sliding_mode": ("Sliding mode: ``SlidingMode``", (("kneewalker.control.sliding_mode", "SlidingMode"),)),
    "torque_qp": ("The torque QP: ``TorqueQP``", (("kneewalker.control.torque_qp", "TorqueQP"),)),
    "hybrid_zero_dynamics": ("Hybrid zero dynamics: ``HybridZeroDynamics`` and ``SuperTwistingHZD``", (
        ("kneewalker.control.hybrid_zero_dynamics", "HybridZeroDynamics"),
        ("kneewalker.control.super_twisting", "SuperTwistingHZD"))),
    "fixed_base": ("Any fixed-base robot: ``FixedBaseSimulator`` and ``PinocchioDynamics``", (
        ("kneewalker.control.fixed_base", "FixedBaseSimulator"),
        ("kneewalker.control.pinocchio_dynamics", "PinocchioDynamics"),
        ("kneewalker.control.sampled", "SampledTrajectory"), ("kneewalker.control.sampled", "swing_reference"),
        ("kneewalker.control.robots", "load_robot"))),
    "study": ("The study: ``reproduce``, scenarios, sweeps and the controller registry", (
        ("kneewalker.study.paper", "reproduce"), ("kneewalker.study.paper", "StudySettings"),
        ("kneewalker.study.result", "StudyResult"), ("kneewalker.study.claims", "evaluate_claims"),
        ("kneewalker.study.claims", "Claim"),
        ("kneewalker.study.scenarios", "StudyContext"), ("kneewalker.study.scenarios", "run_scenario"),
        ("kneewalker.study.robustness", "sweep"), ("kneewalker.study.robustness", "SweepGrid"),
        ("kneewalker.study.parallel", "Workers"), ("kneewalker.study.ensemble", "run_ensemble"),
        ("kneewalker.study.controllers", "ControllerEntry"),
        ("kneewalker.study.controllers", "register_controller"))),
    "viewer": ("The viewer: ``MeshcatViewer``", (
        ("kneewalker.viz.meshcat_viewer", "MeshcatViewer"),
        ("kneewalker.viz.meshcat_viewer", "write_animation_html"))),
}


def _reference_page(title: str, objects: tuple[tuple[str, str], ...]) -> str:
    """One reference page: each object documented in full, in the module that defines it."""
    lines = [title, "=" * len(title), ""]
    for module, name in objects:
        obj = getattr(importlib.import_module(module), name)
        lines += [f".. currentmodule:: {module}", ""]
        if isinstance(obj, type):
            lines += [f".. autoclass:: {name}", "   :members:", "   :undoc-members:", "   :show-inheritance:", ""]
        else:
            lines += [f".. autofunction:: {name}", ""]
    return "\n".join(lines) + "\n"


def write_api(generated: Path) -> None:
    """The API reference's pages (``api/``): a page per group of what a user imports (:data:`REFERENCE`), then the
    internals, a page per layer and one per public module (less what the reference pages hold)."""
    out = generated / "api"
    out.mkdir(parents=True, exist_ok=True)
    index = ["API reference", "=============", "",
             "What a user imports, a page per class or group, rendered from the installed package's docstrings; "
             "their examples run as doctests in the test suite.", ""]
    on_pages: dict[str, list[tuple[str, str]]] = {}
    for page, (title, objects) in REFERENCE.items():
        (out / f"reference_{page}.rst").write_text(_reference_page(title, objects))
        index.append(f"* :doc:`reference_{page}`")
        for module, name in objects:
            on_pages.setdefault(module, []).append((name, page))
    index += ["", "Internals", "---------", "",
              "Every public module of the installed package. Each layer's package page lists the names it "
              "exports; they are documented in the module that defines them (or on the pages above).", ""]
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
            elsewhere = on_pages.get(module, [])
            if elsewhere:
                options += f"   :exclude-members: {', '.join(name for name, _ in elsewhere)}\n"
            see = "".join(f"\n``{name}``: :doc:`reference_{page}`.\n" for name, page in elsewhere)
            (out / f"{module}.rst").write_text(f"{head}\n{'=' * len(head)}\n\n.. automodule:: {module}\n{options}{see}")
        index.append(f"* :doc:`{package}`")
    index += ["", ".. toctree::", "   :hidden:", ""] + [f"   reference_{page}" for page in REFERENCE]
    index += [f"   kneewalker.{layer}" for layer in LAYERS]
    (out / "index.rst").write_text("\n".join(index) + "\n")


def write_limits(generated: Path) -> None:
    """The argument bounds' table (``limits.md``)."""
    from kneewalker.study.limits import limits_table

    (generated / "limits.md").write_text(limits_table() + "\n")



def write_domains(generated: Path) -> None:
    """The registered contact domains' graph (``domains.png``) and their transitions as a table (``domains.md``)."""
    from kneewalker.viz.plots import plot_domain_graph
    from kneewalker.walker.domains import DOMAINS, edges

    plot_domain_graph(generated / "domains.png")
    lines = ["| domain | state | torques | degrees of freedom | feet on the ground |", "|---|---|---|---|---|"]
    lines += [f"| {name} | {cls.state_size} | {cls.torque_size} | {cls.degrees_of_freedom} | {', '.join(cls.feet)} |"
              for name, cls in DOMAINS.items()]
    lines += ["", "| from | guard | foot | reset map | into |", "|---|---|---|---|---|"]
    lines += [f"| {e.source} | {e.guard.kind} | {e.guard.foot} | {e.guard.reset} | {e.target} |" for e in edges()]
    (generated / "domains.md").write_text("\n".join(lines) + "\n")


def write_human_timing(generated: Path, progress: Callable[[str], None] | None = None) -> None:
    """The two-domain steps against the one-domain gaits and the very slow class (``human_timing.md``), the
    controllers tracking the human step (``human_tracking.md``) and its figure (``human_timing.png``):
    :mod:`kneewalker.study.human_timing`."""
    from kneewalker.planning import optimize_gait
    from kneewalker.study.human_timing import human_timing, timing_table, tracking_table
    from kneewalker.viz.plots import plot_two_domain_gait
    from kneewalker.walker import Biped

    if progress:
        progress("planning the two-domain steps and walking them (human-like timing) ...")
    biped = Biped.default()
    section, human = human_timing(biped, optimize_gait(biped), progress=progress)
    (generated / "human_timing.md").write_text(timing_table(section) + "\n")
    (generated / "human_tracking.md").write_text(tracking_table(section) + "\n")
    plot_two_domain_gait(biped, human, generated / "human_timing.png")


def write_humanoids(generated: Path, progress: Callable[[str], None] | None = None) -> None:
    """The table of example-robot-data's humanoids reduced to the walker, planned and walked
    (:func:`kneewalker.study.humanoids.humanoid_walk`), as ``humanoids.md``."""
    from kneewalker.control.robots import robot_urdf
    from kneewalker.study.humanoids import HUMANOIDS, humanoid_table, humanoid_walk

    if progress:
        progress(f"reducing, planning and walking {', '.join(HUMANOIDS)} ...")
    folder = generated / "humanoids"
    folder.mkdir(exist_ok=True)
    walks = [humanoid_walk(robot_urdf(name), folder / f"{name}_walker.urdf", name=name) for name in HUMANOIDS]
    (generated / "humanoids.md").write_text(humanoid_table(walks) + "\n")


def write_study(generated: Path, results: Path | None, progress: Callable[[str], None] | None = None
                ) -> StudyResult:
    """The study's files under ``generated/study``: a fresh ``reproduce --future-work``, or ``results`` re-rendered;
    returns the result."""
    from kneewalker.study.paper import StudySettings, render_report, reproduce

    out = generated / "study"
    if results is None:
        shutil.rmtree(out, ignore_errors=True)
        return reproduce(out, StudySettings(html=False, future_work=True), progress=progress)
    try:
        loaded = StudyResult.load(results)
    except DataFileError as exc:
        raise InvalidArgumentError(str(exc)) from exc
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(Path(results).read_text())
    (out / "report.md").write_text(render_report(loaded))
    return loaded


def study_figures(result: StudyResult) -> dict[str, str]:
    """The figures the method page quotes (``{{ name }}``), from the study run the pages are built with."""
    g, h = result.gait, result.hzd
    if h is None:
        raise InvalidArgumentError("the method page quotes the passive-ankle section: give a results file with it")
    tracked = max(max(result.outcome(c, UNLIMITED).max_abs_torque) for c in ("ctm", "smc"))
    grid_peak = max(g.peak_torque)
    return {
        "gait_segments": str(g.segments), "gait_refinements": str(g.refinements),
        "gait_replay_error": f"{g.replay_error:.1e}", "gait_fit_mismatch": f"{g.fit_impact_mismatch:.2f}",
        "gait_fit_error": f"{g.fit_error:.3f}", "gait_grid_peak": f"{grid_peak:.0f}",
        "gait_grid_peak_joint": ("ankle", "stance knee", "hip", "swing knee")[g.peak_torque.index(grid_peak)],
        "tracked_peak": f"{tracked:.1f}", "hzd_segments": str(h.gait.segments),
        "hzd_replay_error": f"{h.gait.replay_error:.1e}", "hzd_multiplier": f"{h.orbit.multiplier:.3f}",
        "hzd_floquet": f"{h.floquet.max_modulus:.3f}",
        "hzd_fixed_point_vs_gait": f"{h.orbit.fixed_point_vs_gait:.0e}",
    }



def sphinx_config(results: StudyResult) -> dict[str, Any]:
    """The site's Sphinx configuration (what a ``conf.py`` would hold)."""
    release = importlib.metadata.version("kneewalker")
    external = (r"(np|numpy|npt|pin|pinocchio|ca|casadi|proxsuite|meshcat|matplotlib|scipy|dask|distributed|"
                r"concurrent|collections|pathlib|argparse|subprocess|ctypes|typing|types|tqdm|abc|IPython)(\..*)?")
    bare = (r"(Path|Executor|Future|Callable|Iterable|Iterator|Sequence|Any|NoReturn|Literal|Figure|"
            r"ProcessPoolExecutor|Popen|CDLL|Model|Data|SX|MX|DM|Function|ndarray|LoadedWalker)")
    return {
        "project": "kneewalker", "release": release, "version": release, "author": "the kneewalker authors",
        "copyright": "the kneewalker authors, BSD-3-Clause",
        # Markdown pages and the tutorials (myst_nb), autodoc with this module's napoleon, the CLI reference.
        "extensions": ["myst_nb", "sphinx.ext.autodoc", "sphinx.ext.mathjax", "sphinxarg.ext", __name__],
        "exclude_patterns": ["_build", "**/.ipynb_checkpoints", "_generated/study/*.md"],
        "html_theme": "furo", "html_title": f"kneewalker {release}",
        "nitpicky": True, "nitpick_ignore_regex": [(r"py:.*", external), (r"py:.*", bare)],
        "autodoc_default_options": {"members": True, "undoc-members": True, "show-inheritance": True,
                                    "member-order": "bysource"},
        "autodoc_typehints": "description", "autodoc_typehints_format": "short",
        "autodoc_member_order": "bysource",
        "napoleon_google_docstring": True, "napoleon_numpy_docstring": False, "napoleon_use_rtype": False,
        # An Attributes: section documents the fields that autodoc then does not list twice.
        "napoleon_use_ivar": True, "napoleon_attr_annotations": True,
        "myst_enable_extensions": ["dollarmath", "colon_fence", "substitution"], "myst_heading_anchors": 3,
        "myst_substitutions": study_figures(results),
        # The tutorials are executed at every build: a failing cell fails the build.
        "nb_execution_mode": "force", "nb_execution_raise_on_error": True, "nb_execution_timeout": 600,
        "nb_execution_show_tb": True,
    }


def build(source: Path, out: Path | None = None, results: Path | None = None,
          progress: Callable[[str], None] | None = None) -> Path:
    """Write the generated pages into ``source/_generated`` and build the HTML site; returns its folder.

    Args:
        source: the documentation's sources (the repository's ``docs/``).
        out: HTML folder (default ``source/_build/html``).
        results: render this ``results.json`` instead of running the study.

    Raises:
        InvalidArgumentError: no sources there, or the ``docs`` extra missing.
        DocsBuildError: a warning or an error in the build.
    """
    source = Path(source).resolve()
    if not (source / "index.md").is_file():
        raise InvalidArgumentError(f"{source}: no documentation sources (index.md); give the repository's docs/ "
                                   "folder with --source")
    try:
        from sphinx.application import Sphinx
    except ImportError as exc:
        raise InvalidArgumentError('the docs need the docs extra: pip install ".[docs]" (from the clone)') from exc
    generated = source / "_generated"
    generated.mkdir(exist_ok=True)
    write_api(generated)
    write_limits(generated)
    write_domains(generated)
    write_human_timing(generated, progress)
    write_humanoids(generated, progress)
    data = write_study(generated, results, progress)
    out = Path(out) if out is not None else source / "_build" / "html"
    shutil.rmtree(source / "_build", ignore_errors=True)  # a page removed from the sources leaves no stale copy
    shutil.rmtree(out, ignore_errors=True)
    app = Sphinx(source, None, out, source / "_build" / "doctrees", "html", confoverrides=sphinx_config(data),
                 warningiserror=True, keep_going=True)
    app.build()
    if app.statuscode != 0:
        raise DocsBuildError("the documentation build had warnings or errors (listed above)")
    return out


# ---------------------------------------------------------------------------------------------- the extension
def _resolve_export(app, env, node, contnode):
    """Resolve a reference to a name by the package that exports it (``kneewalker.walker.Biped``), or by the
    module that imports it (``Failure`` in :mod:`kneewalker.walker.simulator`), to the module that defines and
    documents it (``kneewalker.walker.biped.Biped``). Type variables are shown as text."""
    import importlib

    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "").lstrip("~.")
    if not target.startswith("kneewalker."):
        module = node.get("py:module")
        if not module:
            return None
        target = f"{module}.{target}"
    parts = target.split(".")
    for cut in range(len(parts) - 1, 1, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        try:
            for name in parts[cut:]:
                obj = getattr(obj, name)
        except AttributeError:
            return None
        if isinstance(obj, typing.TypeVar):
            return contnode
        owner = getattr(obj, "__module__", None)
        qualname = getattr(obj, "__qualname__", None)
        if owner is None or qualname is None:
            return None
        real = f"{owner}.{qualname}"
        if real == target:
            return None
        domain = env.get_domain("py")
        return domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], real, node, contnode)
    return None


_SHARED_ENTRY = re.compile(r"^(\s{4,})([A-Za-z_]\w*(?:, ?[A-Za-z_]\w*)+)(\s*\([^)]*\))?:(?: (.*))?$")


def _google_style(app, what, name, obj, options, lines):
    """Napoleon's Google-style docstrings, except a constant's: its ``#:`` comment ("rad/s, the rate") is prose,
    which napoleon would read as "type: description". An entry for several names at once (``q, v: rad and
    rad/s``) becomes one entry per name, each with the shared description."""
    # |x| is an absolute value in these docstrings, never an rst substitution (outside ``literals``).
    lines[:] = ["``".join(part.replace("|", "\\|") if i % 2 == 0 else part for i, part in enumerate(line.split("``")))
                for line in lines]
    if what in ("data", "attribute", "property"):
        return
    from sphinx.ext.napoleon import _process_docstring

    expanded = []
    k = 0
    while k < len(lines):
        match = _SHARED_ENTRY.match(lines[k])
        if match is None:
            expanded.append(lines[k])
            k += 1
            continue
        indent, names, kind, text = match.groups()
        k += 1
        more = []  # the entry's continuation lines, deeper indented, shared as well
        while k < len(lines) and lines[k].startswith(indent + " ") and lines[k].strip():
            more.append(lines[k].strip())
            k += 1
        shared = " ".join(([text] if text else []) + more)
        expanded += [f"{indent}{n.strip()}{kind or ''}: {shared}" for n in names.split(",")]
    lines[:] = expanded

    _process_docstring(app, what, name, obj, options, lines)


def setup(app) -> dict[str, Any]:
    """This module as a Sphinx extension: napoleon's Google style with the adjustments above, and the
    references resolved by the names the packages export."""
    from sphinx.ext.napoleon import Config, _patch_python_domain, _skip_member

    _patch_python_domain()
    for key, default, rebuild, types in Config._config_values:
        app.add_config_value(key, default, rebuild, types=types)
    app.connect("autodoc-process-docstring", _google_style)
    app.connect("autodoc-skip-member", _skip_member)
    app.connect("missing-reference", _resolve_export)
    return {"parallel_read_safe": True}
