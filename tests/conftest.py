"""Shared fixtures: the default walker, seeded random states, URDF mutation helpers."""

from __future__ import annotations

import shutil
import sys
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from kneewalker.walker import DEFAULT_URDF, OFFSET, Biped

#: The installed console script (beside this interpreter, as in a venv), what users run.
KNEEWALKER = shutil.which("kneewalker", path=str(Path(sys.executable).parent)) or "kneewalker"
#: The repository the tests were checked out with (the product's source files are under it).
REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def biped() -> Biped:
    return Biped.default()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


def random_state(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A generic walking-range state in absolute coordinates (rad, rad/s)."""
    q = OFFSET + rng.uniform(-0.6, 0.6, 4)
    v = rng.uniform(-2.0, 2.0, 4)
    return q, v


def write_mutated_urdf(tmp_path: Path, name: str, mutate: Callable[[ET.Element], None]) -> Path:
    """Copy the shipped URDF with ``mutate`` applied to its XML tree; return the new path."""
    tree = ET.parse(DEFAULT_URDF)
    mutate(tree.getroot())
    out = tmp_path / f"{name}.urdf"
    tree.write(out)
    return out


def set_attribute(tag: str, name: str, path: str | None, attr: str, value: str) -> Callable[[ET.Element], None]:
    """A mutation: set ``attr`` on ``path`` (or the element itself) inside the <tag name=name> element."""
    def mutate(root: ET.Element) -> None:
        el = find(root, tag, name)
        target = el.find(path) if path else el
        target.set(attr, value)
    return mutate


def find(root: ET.Element, tag: str, name: str) -> ET.Element:
    """The <tag name=name> element of a URDF tree."""
    for el in root.iter(tag):
        if el.get("name") == name:
            return el
    raise KeyError(name)


def rk4(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, dt: float, steps: int) -> np.ndarray:
    """Classical RK4 of x' = f(x)."""
    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


@pytest.fixture(scope="session")
def planner(biped):
    from kneewalker.planning import GaitPlanner

    return GaitPlanner(biped)


@pytest.fixture(scope="session")
def default_gait(biped, planner):
    """The default gait, planned once per test session from a cold start."""
    from kneewalker.planning import optimize_gait

    return optimize_gait(biped, planner=planner)


def robot_data_urdf(relative: str) -> Path:
    """Path of a URDF shipped by example-robot-data (data-only wheel)."""
    import importlib.metadata as md

    dist = md.distribution("example-robot-data")
    return Path(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")) / relative


@pytest.fixture(scope="session")
def hzd_gait(biped, planner):
    """The default passive-ankle gait with virtual constraints (``kneewalker gait --hzd``), planned once."""
    from kneewalker.planning import DEFAULT_HZD_DEGREE, optimize_gait

    return optimize_gait(biped, passive_ankle=True, virtual_constraint_degree=DEFAULT_HZD_DEGREE, planner=planner)
