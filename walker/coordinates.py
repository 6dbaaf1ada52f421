"""The walker's two coordinate sets and the map between them.

relative (Pinocchio's joint coordinates) and absolute (the paper's link
angles from upward vertical): ``q_abs = A q_rel + OFFSET``, ``v_abs = A v_rel``,
generalized force ``tau_abs = PHI T`` with ``PHI = A^-T`` (paper eq. 2).

The conversions act on the last axis, so they take one state (4,) or a
trajectory (n, 4) and return the same shape; no argument checks (the
public ``Biped`` methods check).
"""

from __future__ import annotations

import numpy as np

#: Angle offset of the absolute coordinates: q_abs = A q_rel + OFFSET (rad).
OFFSET = np.array([0.0, 0.0, np.pi, np.pi])
#: Lower-triangular ones: q_abs - OFFSET = A q_rel.
A_MATRIX = np.tril(np.ones((4, 4)))
A_INV = np.linalg.inv(A_MATRIX)
#: Paper eq. (2): tau_abs = PHI T.
PHI = A_INV.T.copy()
_A_T = A_MATRIX.T.copy()
_A_INV_T = A_INV.T.copy()


def to_absolute(q_rel: np.ndarray, v_rel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Relative angles and rates (rad, rad/s) -> absolute ones, along the last axis."""
    return q_rel @ _A_T + OFFSET, v_rel @ _A_T


def to_relative(q_abs: np.ndarray, v_abs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Absolute angles and rates (rad, rad/s) -> relative ones, along the last axis."""
    return (q_abs - OFFSET) @ _A_INV_T, relative_rates(v_abs)


def relative_rates(v_abs: np.ndarray) -> np.ndarray:
    """Absolute rates (rad/s) -> relative ones, along the last axis (:func:`to_relative`'s rates alone)."""
    return v_abs @ _A_INV_T


def leg_angles(q_abs):
    """Gait analysis's angles of the two legs from the absolute angles (rad).

    ``q_abs`` is indexed along its first axis: one state (4,), a trajectory transposed (4, n), or a CasADi
    vector. Returns (stance thigh, stance knee, swing thigh, swing knee): a thigh's angle from the downward
    vertical, forward positive (hip flexion against an upright trunk), a knee's flexion, positive bent.
    """
    return -q_abs[1], q_abs[0] - q_abs[1], np.pi - q_abs[2], q_abs[3] - q_abs[2]
