"""The gait NLP's pieces as native code: compiled to C in the background, cached on disk, used once ready.

A piece's derivatives (gradient, constraint Jacobian, Lagrangian Hessian) evaluated in CasADi's
virtual machine take a large share of a gait solve; compiled, a fraction of that (the benchmarks compare the
two). Compiling the pieces of one walker takes a few seconds
of C compiler, so it never delays a solve:

* once a piece has served :data:`COMPILE_AFTER` NLP builds in a process (a one-off solve does not
  pay for a compile), its C is generated and the compiler started in a detached, low-priority
  process (one at a time; the others wait in a queue), and the solves go on in the virtual machine;
* NLPs built after the compiler has finished use the compiled piece (``ca.external``), in this
  process and in every later one (the library stays in :func:`kneewalker.walker.native.cache_dir`,
  found again by the piece's *recipe*: a hash of the walker's model and of the code that builds
  the piece).

The compiled and the virtual-machine pieces compute the same operations in the same order: the
solves agree to the last bit in the tests. Only the derivatives are compiled: the NLP's own f
and g stay symbolic, which is what ``nlpsol`` differentiates when it sets up.
"""

from __future__ import annotations

import subprocess
from collections import deque
from dataclasses import dataclass, replace
from pathlib import Path

import casadi as ca

from kneewalker.planning.separable import StageFunctions
from kneewalker.walker import native

#: Bump when the compiled pieces change meaning (part of every recipe).
FORMAT = 1
#: The kind of the pieces' recipes in the cache index (:func:`kneewalker.walker.native.index_path`).
INDEX_KIND = f"stage{FORMAT}"
#: The compiled functions of a piece (the value function is compiled as ``evaluate``).
COMPILED = ("gradient", "jacobian", "hessian")
#: A piece is compiled once it has served this many NLP builds (about one solve each) in one process, unless
#: its library is on disk already. A cold refined solve builds 3 NLPs, ``kneewalker reproduce`` 6: compiling
#: costs 4 s of compiler for the default walker's pieces, which a one-off job never earns back (measured:
#: a cold-cache ``reproduce`` took 2-3 s longer with the compile running beside its workers).
COMPILE_AFTER = 8
#: Pieces with more SX instructions than this stay in the virtual machine. The largest compiled are the
#: Lagrangian-cost segment (54,000, about 10 s of compiler); the zero-dynamics multiplier row spans the
#: whole trajectory (1.7 million at 40 segments, a new piece per segment count): the compiler would take
#: minutes and gigabytes for it.
MAX_INSTRUCTIONS = 80_000


@dataclass
class _Build:
    recipe: str
    functions: StageFunctions
    library: Path | None = None
    process: subprocess.Popen | None = None


class NativeStages:
    """Compiled twins of stage functions, by recipe (one per process: :data:`NATIVE`).

    Attributes:
        failed: recipes whose compile failed in this process (not retried; their pieces stay in the
            virtual machine).
    """

    def __init__(self, compile_after: int = COMPILE_AFTER) -> None:
        self.compile_after = compile_after
        self._ready: dict[str, StageFunctions] = {}
        self._queue: deque[_Build] = deque()
        self._running: _Build | None = None
        self._uses: dict[str, int] = {}
        self._scheduled: set[str] = set()
        self.failed: set[str] = set()

    def twin(self, functions: StageFunctions) -> StageFunctions | None:
        """The compiled twin of ``functions`` if it is ready (compiled here, or found on disk); otherwise None.

        Counts a use of the piece: at the ``compile_after``-th its compile is scheduled. ``functions.recipe``
        names the piece (an empty recipe, or a piece of more than :data:`MAX_INSTRUCTIONS`, is never compiled).
        """
        recipe = functions.recipe
        if not recipe or size(functions) > MAX_INSTRUCTIONS:
            return None
        self._advance()
        if recipe in self._ready:
            return self._ready[recipe]
        uses = self._uses.get(recipe, 0) + 1
        self._uses[recipe] = uses
        if uses == 1:
            loaded = _load_cached(recipe, functions)
            if loaded is not None:
                self._ready[recipe] = loaded
                return loaded
        if uses >= self.compile_after:
            self.schedule(functions)
        return None

    def schedule(self, functions: StageFunctions) -> None:
        """Compile ``functions`` in the background now, whatever its uses (once per process)."""
        if not functions.recipe or functions.recipe in self._scheduled or functions.recipe in self._ready:
            return
        self._scheduled.add(functions.recipe)
        self._queue.append(_Build(functions.recipe, functions))
        self._advance()

    def wait(self, timeout: float = 120.0) -> None:
        """Block until every scheduled compile has finished (tests and benchmarks)."""
        while self._running is not None or self._queue:
            if self._running is not None and self._running.process is not None:
                try:
                    self._running.process.wait(timeout)
                except subprocess.TimeoutExpired:
                    return
            self._advance()

    def _advance(self) -> None:
        """Collect a finished compile and start the next one."""
        build = self._running
        if build is not None:
            if build.process is not None and build.process.poll() is None:
                return
            self._running = None
            loaded = _load(build.library, build.functions) if build.library is not None else None
            if loaded is None:
                self.failed.add(build.recipe)
            else:
                self._ready[build.recipe] = loaded
        while self._running is None and self._queue:
            build = self._queue.popleft()
            try:
                functions = [getattr(build.functions, name) for name in COMPILED]
                source = native.generate_source([*functions, _evaluate(build.functions)], f"stage_{build.recipe}")
                build.library = native.library_path(source, "stage", salt=str(FORMAT))
                native.write_index(INDEX_KIND, build.recipe, build.library)
                if build.library.is_file():  # compiled by another process since
                    loaded = _load(build.library, build.functions)
                    if loaded is None:
                        self.failed.add(build.recipe)
                    else:
                        self._ready[build.recipe] = loaded
                    continue
                build.process = native.start_build(source, build.library)
                self._running = build
            except (OSError, RuntimeError):
                # No compiler, or a cache that cannot be written: the virtual machine serves, a little slower.
                self.failed.add(build.recipe)


def size(functions: StageFunctions) -> int:
    """SX instructions of a piece's compiled functions together."""
    return functions.value.n_instructions() + sum(getattr(functions, name).n_instructions() for name in COMPILED)


def _evaluate(functions: StageFunctions) -> ca.Function:
    """The value function under the name its compiled twin has in the library."""
    value = functions.value
    return ca.Function(f"{value.name()}_evaluate", value.sx_in(), value.call(value.sx_in()))


def _load_cached(recipe: str, functions: StageFunctions) -> StageFunctions | None:
    found = native.read_index(INDEX_KIND, recipe)
    return None if found is None else _load(found[0], functions)


def _load(library: Path, functions: StageFunctions) -> StageFunctions | None:
    """``functions`` with its derivatives (and ``evaluate``) taken from the compiled ``library``."""
    if not library.is_file():
        return None
    try:
        compiled = {name: ca.external(getattr(functions, name).name(), str(library)) for name in COMPILED}
        evaluate = ca.external(f"{functions.value.name()}_evaluate", str(library))
    except RuntimeError:
        return None
    return replace(functions, **compiled, evaluate=evaluate)


#: The process's compiled pieces.
NATIVE = NativeStages()
