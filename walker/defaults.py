"""The walking defaults of the paper, written once: a slow human walk tracked at 1 kHz (SI units), and the walker."""

from pathlib import Path

#: The shipped walker: an average adult from Winter's tables (``kneewalker/urdf`` installed, ``urdf/`` in a clone).
DEFAULT_URDF = Path(__file__).resolve().parent.parent / "urdf" / "kneewalker.urdf"


def shown_path(path: str | Path) -> str:
    """``path`` as a report names it: a file shipped in the package by its package path
    (``kneewalker/urdf/kneewalker.urdf``, the same on every install), any other file as given.

    Example:
        >>> shown_path(DEFAULT_URDF)
        'kneewalker/urdf/kneewalker.urdf'
    """
    shipped = DEFAULT_URDF.parent
    try:
        return f"kneewalker/urdf/{Path(path).resolve().relative_to(shipped).as_posix()}"
    except ValueError:
        return str(path)


#: s, duration of one step (paper section IV: "The step time is 0.88 s").
DEFAULT_STEP_TIME = 0.88
#: m, foot-centre distance at touchdown of the default gait (a slow human walk).
DEFAULT_STEP_LENGTH = 0.55
#: Hz, the controllers' update rate (torque held between updates).
DEFAULT_CONTROL_RATE = 1000.0
