"""The gait NLP's pieces compiled to C: the same numbers as the virtual machine, found again on disk,
compiled in the background without ever blocking a solve, and a clean fallback without a compiler."""

from __future__ import annotations

import numpy as np
import pytest

from kneewalker.planning import GaitOptions, GaitPlanner, SymbolicWalker
from kneewalker.planning.gait_nlp import nlp_pieces
from kneewalker.planning.gait_stages import GaitStages
from kneewalker.planning.native_stages import NATIVE, NativeStages
from kneewalker.walker import Biped, urdf_variant


@pytest.fixture(scope="module")
def segment(biped):
    """The default Hermite-Simpson torque-cost segment piece (a strong reference keeps its walker)."""
    sw = SymbolicWalker(biped)
    pieces = GaitStages(sw)
    return pieces.segment("hermite-simpson", "torque", 0.05, 0.01, None).functions, sw


@pytest.fixture
def cache(monkeypatch, tmp_path):
    monkeypatch.setenv("KNEEWALKER_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_a_compiled_piece_computes_what_the_virtual_machine_computes(segment, cache, rng):
    piece, _ = segment
    native = NativeStages(compile_after=1)
    assert native.twin(piece) is None  # scheduled, not waited for
    native.wait()
    twin = native.twin(piece)
    assert twin is not None and piece.recipe not in native.failed
    assert any(path.suffix == ".so" for path in cache.iterdir())
    for _ in range(3):
        w = rng.uniform(-1.0, 1.0, piece.n_variables)
        p = np.array([0.03, 0.88, 1.0 / 24])
        lam = rng.uniform(-1.0, 1.0, piece.n_rows)
        for name, args in (("gradient", (w, p)), ("jacobian", (w, p)), ("hessian", (w, p, 0.7, lam))):
            expected = np.array(getattr(piece, name)(*args))
            got = np.array(getattr(twin, name)(*args))
            assert np.array_equal(expected, got), name  # the same operations in the same order
        cost, g = piece.value(w, p)
        cost_c, g_c = twin.evaluate(w, p)
        assert float(cost) == float(cost_c) and np.array_equal(np.array(g), np.array(g_c))
    # A later process finds the library through the piece's recipe, without compiling again.
    again = NativeStages()
    assert again.twin(piece) is not None and again._running is None


def test_a_solve_on_compiled_pieces_is_the_virtual_machines_solve(biped):
    options = GaitOptions(segments=16).validated()
    planner = GaitPlanner(biped)
    for piece in nlp_pieces(biped, options):  # into the process's cache, as users have it
        NATIVE.schedule(piece)
    NATIVE.wait()
    nlp = planner.build(options)
    assert all(nlp.native), nlp.native
    reference = GaitPlanner(biped, compiled=False)
    nlp_vm = reference.build(options)
    assert not any(nlp_vm.native)
    a, b = planner.solve(nlp), reference.solve(nlp_vm)
    assert a.success and b.success and a.iterations == b.iterations
    assert np.array_equal(a.x, b.x)


@pytest.mark.parametrize("trouble", ["compiler fails", "read-only cache"])
def test_without_a_compiler_or_a_cache_the_pieces_stay_in_the_virtual_machine(segment, cache, monkeypatch,
                                                                              tmp_path, trouble):
    piece, _ = segment
    if trouble == "compiler fails":
        monkeypatch.setenv("CC", "false")  # a compiler that always fails
    else:  # a folder nobody can create, root included: its parent is a file
        (tmp_path / "blocker").write_text("")
        monkeypatch.setenv("KNEEWALKER_CACHE_DIR", str(tmp_path / "blocker" / "cache"))
    native = NativeStages(compile_after=1)
    assert native.twin(piece) is None
    native.wait()
    assert native.twin(piece) is None and piece.recipe in native.failed
    if cache.exists():
        assert not any(path.suffix in (".so", ".c") for path in cache.iterdir())  # nothing half-written is left


def test_a_piece_is_compiled_only_once_it_has_been_used_enough(segment, cache):
    """A one-off solve does not pay for a compile: the piece waits for its third use here."""
    piece, _ = segment
    native = NativeStages(compile_after=3)
    assert native.twin(piece) is None and native.twin(piece) is None
    assert native._running is None and not native._queue
    assert native.twin(piece) is None and native._running is not None  # the third use starts the compiler
    native.wait()
    assert native.twin(piece) is not None


def test_recipes_follow_the_body_not_the_object(biped, tmp_path):
    """A copy of the same URDF has the same recipe (one library serves both); heavier links do not."""
    def recipe(b: Biped) -> str:
        sw = SymbolicWalker(b)  # held here: the pieces hold their walker weakly
        return GaitStages(sw).knot(None).functions.recipe

    same = Biped.from_urdf(urdf_variant(biped.urdf_path, output=tmp_path / "same.urdf"))
    heavy = Biped.from_urdf(urdf_variant(biped.urdf_path, mass_scale=1.1, output=tmp_path / "heavy.urdf"))
    assert recipe(same) == recipe(biped) != recipe(heavy)
