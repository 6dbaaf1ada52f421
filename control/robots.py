"""example-robot-data's robots by name, and perturbed copies of a Pinocchio model (a plant for a robustness test).

The example-robot-data distribution on PyPI ships its robots as data only (no ``example_robot_data`` module):
:func:`robot_urdf` finds a robot's URDF in the installed data, :func:`load_robot` builds its ``pin.Model``.
"""

from __future__ import annotations

import importlib.metadata as md
from pathlib import Path

import pinocchio as pin

from kneewalker.walker.errors import DataFileError, InvalidArgumentError

#: URDFs of example-robot-data's robots, relative to its ``robots`` folder, by the name :func:`load_robot` takes.
ROBOTS: dict[str, str] = {
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "panda": "panda_description/urdf/panda.urdf",
    "z1": "z1_description/urdf/z1.urdf",
    "kinova": "kinova_description/robots/kinova.urdf",
    "double_pendulum": "double_pendulum_description/urdf/double_pendulum.urdf",
    "talos_arm": "talos_data/robots/talos_left_arm.urdf",
    "talos": "talos_data/robots/talos_reduced.urdf",
    "human": "human_description/robots/human.urdf",
    "g1": "g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "romeo": "romeo_description/urdf/romeo.urdf",
    "icub": "icub_description/robots/icub.urdf",
}


def robots_folder() -> Path:
    """The installed example-robot-data's ``robots`` folder.

    Raises:
        DataFileError: example-robot-data is not installed.
    """
    try:
        dist = md.distribution("example-robot-data")
    except md.PackageNotFoundError as exc:
        raise DataFileError("example-robot-data is not installed (pip install example-robot-data)") from exc
    return Path(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))


def robot_urdf(name: str) -> Path:
    """The URDF of the robot called ``name`` (one of :data:`ROBOTS`).

    Example:
        >>> robot_urdf("ur5").name
        'ur5_robot.urdf'
    """
    if name not in ROBOTS:
        raise InvalidArgumentError(f"no robot called {name!r}; the robots are {', '.join(sorted(ROBOTS))}")
    path = robots_folder() / ROBOTS[name]
    if not path.is_file():
        raise DataFileError(f"{path}: example-robot-data's {name} is missing from the installed data")
    return path


def load_robot(name: str, *, mimic: bool = False) -> pin.Model:
    """The ``pin.Model`` of example-robot-data's robot ``name`` (its kinematics and inertias; no geometry).

    Args:
        mimic: build its ``<mimic>`` joints as mimic joints (kneewalker.control refuses those; the default builds
            them as independent joints, as Pinocchio does without the flag).

    Example:
        >>> load_robot("z1").nv
        7
    """
    return pin.buildModelFromUrdf(str(robot_urdf(name)), mimic=mimic)


def scaled_inertias(model: pin.Model, scale: float) -> pin.Model:
    """A copy of ``model`` with every link's mass and rotational inertia times ``scale`` (its COMs kept): a plant
    ``scale - 1`` heavier than the controller's model, as the paper's 90% and 110% plants are.

    Example:
        >>> heavy = scaled_inertias(load_robot("z1"), 1.1)
        >>> round(heavy.inertias[1].mass / load_robot("z1").inertias[1].mass, 12)
        1.1
    """
    if isinstance(scale, bool) or not isinstance(scale, int | float) or not 0.0 < scale < float("inf"):
        raise InvalidArgumentError(f"scale must be a positive finite number, got {scale!r}")
    out = model.copy()
    for i in range(1, out.njoints):
        inertia = out.inertias[i]
        out.inertias[i] = pin.Inertia(inertia.mass * scale, inertia.lever, inertia.inertia * scale)
    return out
