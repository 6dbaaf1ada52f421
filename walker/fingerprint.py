"""One fingerprint of a walker body, for every cache and file that must know which body it belongs to.

:func:`body_fingerprint` hashes what defines the body's dynamics as Pinocchio holds it (joint names and
placements, frames, gravity, the foot radius, the rolling embedding, and the links' inertias), not the URDF's
text: two files that describe one body have one fingerprint. It keys the planner's symbolic pieces and the reach
(:mod:`kneewalker.planning`), the compiled closed loops (:mod:`kneewalker.walker.compiled`, without the inertias,
which are parameters of the generated code), and the sweep's setup.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import TYPE_CHECKING, Generic, TypeVar

import numpy as np

if TYPE_CHECKING:
    from kneewalker.walker.biped import Biped

K = TypeVar("K", bound=Hashable)
V = TypeVar("V")


class LRUCache(Generic[K, V]):
    """A mapping that keeps the ``maxsize`` most recently used entries (the in-memory caches' one policy).

    Example:
        >>> cache = LRUCache(2)
        >>> _ = cache.put("a", 1), cache.put("b", 2), cache.get("a"), cache.put("c", 3)  # "b" was used least lately
        >>> cache.get("b"), cache.get("a"), cache.get_or_make("d", lambda: 4)
        (None, 1, 4)
    """

    def __init__(self, maxsize: int):
        self.maxsize = maxsize
        self._items: OrderedDict[K, V] = OrderedDict()

    def get(self, key: K) -> V | None:
        """The entry (now the most recent), or None."""
        if key not in self._items:
            return None
        self._items.move_to_end(key)
        return self._items[key]

    def put(self, key: K, value: V) -> V:
        """Store ``value`` as the most recent entry, dropping the least recent beyond ``maxsize``."""
        self._items[key] = value
        self._items.move_to_end(key)
        while len(self._items) > self.maxsize:
            self._items.popitem(last=False)
        return value

    def get_or_make(self, key: K, make: Callable[[], V]) -> V:
        """The entry, made by ``make()`` and stored if missing."""
        value = self.get(key)
        return self.put(key, make()) if value is None else value

    def __iter__(self):
        """The keys, least recently used first."""
        return iter(list(self._items))

    def __len__(self) -> int:
        return len(self._items)

    def __contains__(self, key: object) -> bool:
        return key in self._items

    def clear(self) -> None:
        """Forget every cached item."""
        self._items.clear()


#: Fingerprints per Pinocchio model object (copies of a Biped share their model): a sweep builds a plant per cell.
_FINGERPRINTS: LRUCache[tuple[int, bool], tuple[object, str]] = LRUCache(64)


def body_fingerprint(biped: Biped, *, inertias: bool = True) -> str:
    """SHA-256 (hex) of the body's dynamics: two walkers with one fingerprint behave identically.

    Args:
        inertias: include every link's mass, centre of mass and rotational inertia. Without them, what remains
            is the geometry and which inertia parameters are zero: the structure of the generated code.

    Example:
        >>> from kneewalker.walker import Biped, urdf_variant
        >>> biped = Biped.default()
        >>> heavier = Biped.from_urdf(urdf_variant(biped.urdf_path, mass_scale=1.1))
        >>> body_fingerprint(heavier) == body_fingerprint(biped)  # other inertias: another body
        False
        >>> body_fingerprint(heavier, inertias=False) == body_fingerprint(biped, inertias=False)  # the same geometry
        True
    """
    model = biped.model
    key = (id(model), inertias)
    cached = _FINGERPRINTS.get(key)
    if cached is not None and cached[0] is model:
        return cached[1]
    parts = [np.array(model.jointPlacements[i].homogeneous) for i in range(model.njoints)]
    dynamic = [np.array(inertia.toDynamicParameters()) for inertia in model.inertias]
    parts += dynamic if inertias else [np.array([p != 0.0 for p in dynamic], dtype=float)]
    parts += [np.array(frame.placement.homogeneous) for frame in model.frames]
    parts += [np.array(model.gravity.linear), np.array([biped.foot_radius]), np.asarray(biped.embedding)]
    text = repr([model.names[i] for i in range(model.njoints)] + [frame.name for frame in model.frames])
    digest = hashlib.sha256(f"{'dynamics' if inertias else 'geometry'}\n{text}".encode())
    for part in parts:
        digest.update(np.ascontiguousarray(part, dtype=float).tobytes())
    _FINGERPRINTS.put(key, (model, digest.hexdigest()))
    return digest.hexdigest()
