"""The walker's dynamics terms at many states at once, compiled: what the sliding mode's gain rule reads.

The switching gains of paper eq. 15 take, along the reference, the largest ``|M a| + |C v| + |G|`` of each
coordinate, and the boundary layer the smallest effective inertia ``1 / (M^-1)_ii``
(:mod:`kneewalker.control.gains`). State by state through Pinocchio that costs one ``terms`` call and one 4 x 4
inverse a sample, about 60 us, so 12 ms for the rule's 201 samples: longer than the walks the controller then
runs. Here one function of the rolling stance's CasADi model (:class:`kneewalker.walker.rolling.RollingSymbolic`,
the transcription of the same Pinocchio model) evaluates :data:`BATCH` states per call, compiled once per walker
geometry (the inertias are a parameter: every mass scale shares it) and cached on disk like the closed loop;
without a C compiler it runs in CasADi's virtual machine. ``G`` is the inverse dynamics at rest,
``C v = ID(q, v, 0) - G``, ``M a = ID(q, 0, a) - G``, and ``M`` the Jacobian of ``ID(q, 0, a)`` in ``a``.
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import casadi as ca
import numpy as np

from kneewalker.walker import native
from kneewalker.walker.coordinates import A_INV, OFFSET
from kneewalker.walker.fingerprint import LRUCache, body_fingerprint
from kneewalker.walker.rolling import RollingSymbolic
from kneewalker.walker.symbolic import SymbolicModel, inertia_vector
from kneewalker.walker.validate import Coordinates

#: States per call of the compiled function (the last call is padded with the last state).
BATCH = 64
#: Bump when the generated function changes meaning (part of the cache key with the code's hash).
FORMAT = 1
INDEX_KIND = f"terms{FORMAT}"

_FUNCTIONS: LRUCache = LRUCache(16)


def model_error_terms(biped, coords: Coordinates, q: np.ndarray, v: np.ndarray, a: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """``|M a| + |C v| + |G|`` (N m) and ``1 / (M^-1)_ii`` (kg m^2) at each state of the rolling stance.

    Args:
        biped: the walker (:class:`kneewalker.walker.Biped`): its geometry and its inertias.
        coords: the coordinates of q, v, a and of the terms ("absolute" or "relative").
        q, v, a: (n, 4) states and accelerations (rad, rad/s, rad/s^2).

    Returns:
        Two (n, 4) arrays, row by row the states'.

    Example:
        >>> import numpy as np
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> q, v, a = np.array([[0.1, -0.05, 3.3, 2.9]]), np.array([[0.5, 0.2, -0.3, 0.4]]), np.zeros((1, 4))
        >>> worst, inertia = model_error_terms(biped, "absolute", q, v, a)
        >>> M, C, G = biped.dynamics(q[0], v[0])  # Pinocchio's, one state
        >>> bool(np.allclose(worst[0], np.abs(C @ v[0]) + np.abs(G))), bool(np.allclose(inertia[0],
        ...                                                                     1 / np.diag(np.linalg.inv(M))))
        (True, True)
    """
    function = _function(biped, coords)
    q, v, a = (np.asarray(x, dtype=float).reshape(-1, 4) for x in (q, v, a))
    n = q.shape[0]
    inertias = inertia_vector(biped.model)
    worst, inertia = np.empty((n, 4)), np.empty((n, 4))
    for start in range(0, n, BATCH):
        rows = np.minimum(np.arange(start, start + BATCH), n - 1)  # the last call padded with the last state
        out = function(q[rows].T, v[rows].T, a[rows].T, inertias)
        kept = min(BATCH, n - start)
        worst[start:start + kept] = np.asarray(out[0]).T[:kept]
        inertia[start:start + kept] = np.asarray(out[1]).T[:kept]
    return worst, inertia


def _function(biped, coords: Coordinates):
    """The compiled (or virtual-machine) function of ``biped``'s geometry in ``coords``, made once per process."""
    key = (body_fingerprint(biped, inertias=False), coords)

    def make():
        recipe = hashlib.sha256(repr((FORMAT, key, BATCH, _SOURCES)).encode()).hexdigest()[:20]
        cached = native.load_cached(INDEX_KIND, recipe)
        if cached is not None:
            return cached["terms"]
        function = _build(biped, coords)
        built = native.compile_functions({"terms": function}, f"terms_{coords}", recipe, INDEX_KIND,
                                         "the gain rule's dynamics terms", salt=str(FORMAT))
        return built["terms"] if built is not None else native.MachineFunction(function)

    return _FUNCTIONS.get_or_make(key, make)


def _build(biped, coords: Coordinates) -> ca.Function:
    """The terms of one state mapped over :data:`BATCH` states (the inertias shared)."""
    rolling = RollingSymbolic(biped)
    q, v, a = ca.SX.sym("q", 4), ca.SX.sym("v", 4), ca.SX.sym("a", 4)
    inertias = ca.SX.sym("inertias", rolling.n_inertia)
    if coords == "absolute":  # q_rel = A^-1 (q - offset), tau_abs = A^-T T_rel
        A_inv, offset = ca.DM(A_INV), ca.DM(OFFSET)

        def inverse_dynamics(qs, vs, as_):
            return A_inv.T @ rolling.inverse_dynamics(A_inv @ (qs - offset), A_inv @ vs, A_inv @ as_, inertias)[0]
    else:
        def inverse_dynamics(qs, vs, as_):
            return rolling.inverse_dynamics(qs, vs, as_, inertias)[0]

    zero = ca.DM.zeros(4)
    G = inverse_dynamics(q, zero, zero)
    tau_a = inverse_dynamics(q, zero, a)
    worst = ca.fabs(tau_a - G) + ca.fabs(inverse_dynamics(q, v, zero) - G) + ca.fabs(G)
    M = ca.jacobian(tau_a, a)
    inertia = 1.0 / ca.diag(ca.solve(M, ca.DM.eye(4)))
    one = ca.Function("model_error_terms", [q, v, a, inertias], ca.cse([worst, inertia]))
    return one.map(f"model_error_terms_{BATCH}", "serial", BATCH, [3], [])


#: What generates the code: a change to any of these sources makes new recipes (and new libraries).
_SOURCES = hashlib.sha256(b"".join(Path(m.__file__).read_bytes() for m in (
    sys.modules[__name__], sys.modules[SymbolicModel.__module__], sys.modules[RollingSymbolic.__module__]))
).hexdigest()
