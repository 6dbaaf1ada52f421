"""The package-wide exception hierarchy.

Every error kneewalker raises on purpose derives from :class:`WalkerError`, so
a caller can catch them all at once; each also derives from the builtin that
describes it (``ValueError`` for bad input, ``RuntimeError`` for a solve or
run that could not finish), so generic handlers keep working.
"""

from __future__ import annotations


class WalkerError(Exception):
    """Base class of every kneewalker error."""


class InvalidArgumentError(WalkerError, ValueError):
    """An argument is out of its domain (wrong shape, sign, name or value)."""


class URDFError(WalkerError, ValueError):
    """A URDF file cannot describe the walker: the message names the file, element and value."""


class DataFileError(WalkerError, ValueError):
    """A saved gait or result file is missing, corrupt, or of another kind or version."""


class SolverError(WalkerError, RuntimeError):
    """A numerical solve did not succeed."""


class NonFiniteError(WalkerError, ArithmeticError):
    """A computation from finite inputs came out NaN or infinite (a controller far outside its range)."""


class BodyMismatchError(InvalidArgumentError):
    """A gait or result file belongs to another walker body than the one it is used with (both are named)."""


class WalkerWarning(UserWarning):
    """Base class of every warning kneewalker gives (a result that holds, but that a user should look at)."""


class ChatterWarning(WalkerWarning):
    """A controller's torque chatters: its increments alternate in sign period after period."""


class LimitWarning(WalkerWarning):
    """A robot's limits say something a user should know: a limit of 0, or a position or rate outside its range."""
