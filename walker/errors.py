"""The package-wide exception hierarchy.

Every error kneewalker raises on purpose derives from :class:`WalkerError`, so
a caller can catch them all at once; each also derives from the builtin that
describes it (``ValueError`` for bad input, ``RuntimeError`` for a solve or
run that could not finish), so generic handlers keep working.
"""

from __future__ import annotations


class WalkerError(Exception):
    """Base class of every kneewalker error.

    Example:
        >>> from kneewalker.walker import Biped, WalkerError
        >>> try:
        ...     Biped.from_urdf("no-such-walker.urdf")
        ... except WalkerError as exc:  # every kneewalker error; its message names the file, element and value
        ...     print(type(exc).__name__, "-", exc)
        URDFError - no-such-walker.urdf: file not found
    """


class InvalidArgumentError(WalkerError, ValueError):
    """An argument is out of its domain (wrong shape, sign, name or value).

    Example:
        >>> from kneewalker.walker import WalkSettings
        >>> WalkSettings(control_rate=-1.0)
        Traceback (most recent call last):
        ...
        kneewalker.walker.errors.InvalidArgumentError: control_rate ...
    """


class URDFError(WalkerError, ValueError):
    """A URDF file cannot describe the walker: the message names the file, element and value.

    Example:
        >>> from kneewalker.walker import Biped
        >>> Biped.from_urdf("no-such-walker.urdf")
        Traceback (most recent call last):
        ...
        kneewalker.walker.errors.URDFError: no-such-walker.urdf: file not found
    """


class DataFileError(WalkerError, ValueError):
    """A saved gait or result file is missing, corrupt, or of another kind or version.

    Example:
        >>> import json, tempfile
        >>> from pathlib import Path
        >>> from kneewalker.planning import Gait
        >>> path = Path(tempfile.mkdtemp()) / "gait.json"
        >>> _ = path.write_text(json.dumps({"format": "kneewalker-sweep"}))
        >>> Gait.load(path)
        Traceback (most recent call last):
        ...
        kneewalker.walker.errors.DataFileError: ...gait.json: not a kneewalker gait (format 'kneewalker-sweep')
    """


class SolverError(WalkerError, RuntimeError):
    """A numerical solve did not succeed.

    Example:
        >>> from kneewalker.planning import GaitOptimizationError
        >>> from kneewalker.walker import SolverError
        >>> issubclass(GaitOptimizationError, SolverError)  # IPOPT not finding a gait is one
        True
    """


class NonFiniteError(WalkerError, ArithmeticError):
    """A computation from finite inputs came out NaN or infinite (a controller far outside its range)."""


class BodyMismatchError(InvalidArgumentError):
    """A gait or result file belongs to another walker body than the one it is used with (both are named).

    Example:
        >>> from kneewalker.control import ComputedTorque
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped, Simulator, urdf_variant
        >>> biped = Biped.default()
        >>> longer = Biped.from_urdf(urdf_variant(biped.urdf_path, length_scale=1.1))
        >>> Simulator(longer, ComputedTorque(longer.dynamics_model(), optimize_gait(biped)))
        Traceback (most recent call last):
        ...
        kneewalker.walker.errors.BodyMismatchError: the gait planned for kneewalker.urdf belongs to another body ...
    """


class WalkerWarning(UserWarning):
    """Base class of every warning kneewalker gives (a result that holds, but that a user should look at)."""


class ChatterWarning(WalkerWarning):
    """A controller's torque chatters: its increments alternate in sign period after period."""


class LimitWarning(WalkerWarning):
    """A robot's limits say something a user should know: a limit of 0, or a position or rate outside its range."""
