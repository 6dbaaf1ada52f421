"""The one boundary helper: argument checks with messages that name the value.

Public functions call these on entry; internal hot paths (the simulator's
inner loop) skip them and work on already-checked arrays.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from kneewalker.walker.errors import InvalidArgumentError

COORDS = ("absolute", "relative")


def vector(name: str, value: object, size: int) -> np.ndarray:
    """Return ``value`` as a finite float vector of length ``size``.

    Raises:
        InvalidArgumentError: if it cannot be converted, has another length or
            contains NaN/inf.
    """
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (size,):
        arr = value  # fast path: already a float vector of the right size
    else:
        try:
            arr = np.asarray(value, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise InvalidArgumentError(f"{name} must be a vector of {size} numbers, got {value!r}") from exc
    if arr.size != size:
        raise InvalidArgumentError(f"{name} must have {size} entries, got {arr.size}")
    if not math.isfinite(float(arr @ arr)):  # NaN/inf anywhere poisons the sum of squares
        raise InvalidArgumentError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def choice(name: str, value: str, options: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``options``, else raise naming the options."""
    opts = tuple(options)
    if value not in opts:
        raise InvalidArgumentError(f"{name} must be one of {', '.join(opts)}; got {value!r}")
    return value


def coords(value: str) -> str:
    """Check a coordinate-set name (``"absolute"`` or ``"relative"``)."""
    return choice("coords", value, COORDS)


def positive(name: str, value: object) -> float:
    """Return ``value`` as a finite float > 0."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidArgumentError(f"{name} must be a positive number, got {value!r}") from exc
    if not math.isfinite(x) or x <= 0.0:
        raise InvalidArgumentError(f"{name} must be a positive number, got {value!r}")
    return x


def positive_int(name: str, value: object) -> int:
    """Return ``value`` as an int >= 1."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or int(value) < 1:
        raise InvalidArgumentError(f"{name} must be a whole number >= 1, got {value!r}")
    return int(value)
