"""The one boundary helper: argument checks with messages that name the value, and the documented bounds.

Public functions call these on entry; internal hot paths (the simulator's
inner loop) skip them and work on already-checked arrays. Every bound below
is checked before any allocation or work it limits (README, "Limits").
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Literal, get_args

import numpy as np

from kneewalker.walker.errors import InvalidArgumentError

#: Coordinate sets: "absolute" (link angles from the upward vertical) or "relative" (Pinocchio's joints).
Coordinates = Literal["absolute", "relative"]
COORDS: tuple[str, ...] = get_args(Coordinates)

#: Steps of one simulated walk.
MAX_STEPS = 10_000
#: Steps of a gait replay in the viewer.
MAX_VIEW_STEPS = 200
#: Collocation segments of a gait.
MAX_SEGMENTS = 400
#: Cells of one robustness map.
MAX_CELLS = 200_000
#: Local worker processes.
MAX_WORKERS = 256
#: rad/s, controller natural frequency.
MAX_OMEGA_N = 1.0e4
#: Bytes of an input file (gait, result, sweep cells).
MAX_INPUT_BYTES = 64 * 2**20
#: Bytes of a URDF file.
MAX_URDF_BYTES = 8 * 2**20
#: s, step time of a gait: at least 0.05 s (nothing walks faster; a shorter step leaves IPOPT searching for
#: minutes) and at most 60 s.
MIN_STEP_TIME, MAX_STEP_TIME = 0.05, 60.0
#: The share of a step a two-domain gait may spend in double support (the slowest normative class spends 18% of
#: the cycle in each of its two double supports: 36%).
MIN_DOUBLE_SUPPORT, MAX_DOUBLE_SUPPORT = 0.02, 0.6
#: m, step length of a gait.
MAX_STEP_LENGTH = 10.0
#: The human cost's weight (``GaitOptions.human_weight``, ``gait --human-weight``): about 330 times the default
#: 0.03; at 3 the gait already trades half its torque budget for human-likeness, and far above the bound the
#: torque cost is lost to rounding and IPOPT searches for minutes for gaits of thousands of N m.
MAX_HUMAN_WEIGHT = 10.0


#: Entries up to which :func:`all_finite` sums in Python (beyond, numpy's entry-by-entry test is the quicker).
_SMALL = 64


def all_finite(values: np.ndarray) -> bool:
    """Whether every entry of the float array ``values`` is finite.

    A small array (the hot paths' states and matrices) is summed as Python floats, NaN or inf if any entry is
    (Python's float arithmetic neither warns nor raises on them), and tested entry by entry only when that sum is
    not finite, as finite entries that overflow also make it: a few tenths of a microsecond where
    ``np.isfinite(values).all()`` takes several.
    """
    if values.size <= _SMALL and math.isfinite(sum(values.ravel().tolist())):
        return True
    return bool(np.isfinite(values).all())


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
    if not all_finite(arr):
        raise InvalidArgumentError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def finite(name: str, value: object) -> float:
    """Return ``value`` as a finite float."""
    if isinstance(value, bool | str | bytes):
        raise InvalidArgumentError(f"{name} must be a number, got {value!r}")
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError) as exc:
        raise InvalidArgumentError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(x):
        raise InvalidArgumentError(f"{name} must be finite, got {value!r}")
    return x


def non_negative(name: str, value: object) -> float:
    """Return ``value`` as a finite float >= 0."""
    x = finite(name, value)
    if x < 0.0:
        raise InvalidArgumentError(f"{name} must be >= 0, got {value!r}")
    return x


def weight(name: str, value: object, upper: float) -> float:
    """Return ``value`` as a finite float in [0, upper] (a cost weight: 0 turns its term off)."""
    x = non_negative(name, value)
    if x > upper:
        raise InvalidArgumentError(f"{name} must be at most {upper:g}, got {value!r}")
    return x


def bounded(name: str, value: object, upper: float) -> float:
    """Return ``value`` as a finite float in (0, upper]."""
    x = positive(name, value)
    if x > upper:
        raise InvalidArgumentError(f"{name} must be at most {upper:g}, got {value!r}")
    return x


def int_in(name: str, value: object, low: int, high: int) -> int:
    """Return ``value`` as an int in [low, high] (the bound named in the error)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidArgumentError(f"{name} must be a whole number from {low} to {high}, got {value!r}")
    if not low <= int(value) <= high:
        raise InvalidArgumentError(f"{name} must be from {low} to {high}, got {value!r}")
    return int(value)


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
        x = finite(name, value)
    except InvalidArgumentError as exc:
        raise InvalidArgumentError(f"{name} must be a positive number, got {value!r}") from exc
    if x <= 0.0:
        raise InvalidArgumentError(f"{name} must be a positive number, got {value!r}")
    return x


def positive_int(name: str, value: object) -> int:
    """Return ``value`` as an int >= 1."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or int(value) < 1:
        raise InvalidArgumentError(f"{name} must be a whole number >= 1, got {value!r}")
    return int(value)


def start_state(reference: object, q0: object, v0: object) -> tuple[object, object]:
    """(q0, v0), each defaulting to the ``reference``'s ``start_state()`` where None (a run's start).

    Raises:
        InvalidArgumentError: a default is needed and there is no reference.
    """
    if q0 is None or v0 is None:
        if reference is None:
            raise InvalidArgumentError("q0 and v0 are required when the controller has no reference")
        q_start, v_start = reference.start_state()
        q0 = q_start if q0 is None else q0
        v0 = v_start if v0 is None else v0
    return q0, v0
