"""Package layout: every top-level folder with an ``__init__.py`` is a layer of the ``kneewalker`` namespace.

``walker/`` installs as ``kneewalker.walker``, ``control/`` as ``kneewalker.control`` and so on, with their
subpackages found in the tree; ``urdf/`` ships the default walker as ``kneewalker/urdf``. ``kneewalker``
itself is an implicit namespace package, so the distribution installs no other top-level import name.
Everything else (metadata, dependencies, the console script) is in ``pyproject.toml``.
"""

from pathlib import Path

from setuptools import find_packages, setup

ROOT = Path(__file__).resolve().parent
NAMESPACE = "kneewalker"
LAYERS = sorted(p.name for p in ROOT.iterdir() if p.is_dir() and (p / "__init__.py").is_file())

packages = [NAMESPACE + ".urdf"]
package_dir = {NAMESPACE + ".urdf": "urdf"}
for layer in LAYERS:
    package_dir[f"{NAMESPACE}.{layer}"] = layer
    subpackages = find_packages(where=str(ROOT / layer))
    packages += [f"{NAMESPACE}.{layer}"] + [f"{NAMESPACE}.{layer}.{sub}" for sub in subpackages]

#: Data files shipped inside the layers (normative human gait curves, with their README: attribution and license).
DATA = {NAMESPACE + ".urdf": ["*.urdf"], NAMESPACE + ".planning": ["data/*/*.csv", "data/*/*.md"]}

setup(packages=packages, package_dir=package_dir, package_data=DATA)
