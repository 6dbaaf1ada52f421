"""Sphinx configuration of kneewalker's documentation.

Built by ``python docs/build.py`` (which first writes the generated pages under ``docs/_generated``): autodoc
reads the *installed* package, never this source tree, so the reference documents what users get.
"""

from __future__ import annotations

import importlib.metadata
import re

project = "kneewalker"
release = version = importlib.metadata.version("kneewalker")
author = "the kneewalker authors"
copyright = "the kneewalker authors, BSD-3-Clause"

extensions = [
    "myst_nb",  # Markdown pages (MyST) and the tutorials, executed at build time
    "sphinx.ext.autodoc",  # with napoleon's Google style (Args:, Returns:, Raises:, Attributes:), see setup()
    "sphinx.ext.mathjax",
    "sphinxarg.ext",  # the CLI reference, from the argparse parser itself
]
source_suffix = {".md": "myst-nb", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "build.py", "conf.py", "**/.ipynb_checkpoints", "_generated/study/*.md"]
html_theme = "furo"
html_title = f"kneewalker {release}"

# Every cross-reference must resolve (build.py passes -n -W). The reference inventories of numpy, Pinocchio
# and CasADi cannot be fetched on a machine with no internet beyond the package registries, so their types
# are left unlinked rather than broken links.
nitpicky = True
nitpick_ignore_regex = [
    (r"py:.*", r"(np|numpy|npt|pin|pinocchio|ca|casadi|proxsuite|meshcat|matplotlib|scipy|dask|distributed|"
               r"concurrent|collections|pathlib|argparse|subprocess|ctypes|typing|types|tqdm|abc|IPython)(\..*)?"),
    (r"py:.*", r"(Path|Executor|Future|Callable|Iterable|Iterator|Sequence|Any|NoReturn|Literal|Figure|"
               r"ProcessPoolExecutor|Popen|CDLL|Model|Data|SX|MX|DM|Function|ndarray|LoadedWalker)"),
]

autodoc_default_options = {"members": True, "undoc-members": True, "show-inheritance": True,
                           "member-order": "bysource"}
autodoc_typehints = "description"
autodoc_typehints_format = "short"
autodoc_member_order = "bysource"
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
napoleon_use_ivar = True  # an Attributes: section documents the fields autodoc does not list twice
napoleon_attr_annotations = True

myst_enable_extensions = ["dollarmath", "colon_fence", "substitution"]


def _study_figures() -> dict[str, str]:
    """The figures the method page quotes, from the study run these pages were built with (``{{ name }}``)."""
    import json
    from pathlib import Path

    path = Path(__file__).parent / "_generated" / "study" / "results.json"
    r = json.loads(path.read_text())
    g, h = r["gait"], r["hzd"]
    n = r["settings"]["steps"]
    tracked = max(max(r["scenarios"][f"{c}/unlimited/{n}"]["max_abs_torque"]) for c in ("ctm", "smc"))
    grid_peak = max(g["peak_torque"])
    return {
        "gait_segments": str(g["segments"]), "gait_refinements": str(g["refinements"]),
        "gait_replay_error": f"{g['replay_error']:.1e}", "gait_fit_mismatch": f"{g['fit_impact_mismatch']:.2f}",
        "gait_fit_error": f"{g['fit_error']:.3f}", "gait_grid_peak": f"{grid_peak:.0f}",
        "gait_grid_peak_joint": ("ankle", "stance knee", "hip", "swing knee")[g["peak_torque"].index(grid_peak)],
        "tracked_peak": f"{tracked:.1f}", "hzd_segments": str(h["gait"]["segments"]),
        "hzd_replay_error": f"{h['gait']['replay_error']:.1e}", "hzd_multiplier": f"{h['orbit']['multiplier']:.3f}",
        "hzd_floquet": f"{h['floquet']['max_modulus']:.3f}",
        "hzd_fixed_point_vs_gait": f"{h['orbit']['fixed_point_vs_gait']:.0e}",
    }


myst_substitutions = _study_figures()
myst_heading_anchors = 3
# The tutorials are jupytext percent scripts, executed at every build: a failing cell fails the build.
nb_custom_formats = {".py": ["jupytext.reads", {"fmt": "py:percent"}]}
nb_execution_mode = "force"
nb_execution_raise_on_error = True
nb_execution_timeout = 600
nb_execution_show_tb = True
suppress_warnings = ["mystnb.unknown_mime_type"]


def _resolve_export(app, env, node, contnode):
    """Resolve a reference to a name by the package that exports it (``kneewalker.walker.Biped``), or by the
    module that imports it (``Failure`` in :mod:`kneewalker.walker.simulator`), to the module that defines and
    documents it (``kneewalker.walker.biped.Biped``). Type variables are shown as text."""
    import importlib
    import typing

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


def setup(app):
    from sphinx.ext.napoleon import Config, _patch_python_domain, _skip_member

    _patch_python_domain()
    for key, default, rebuild, types in Config._config_values:
        app.add_config_value(key, default, rebuild, types=types)
    app.connect("autodoc-process-docstring", _google_style)
    app.connect("autodoc-skip-member", _skip_member)
    app.connect("missing-reference", _resolve_export)
