"""The compiled closed loop walks the same walks as the Pinocchio path, and falls back cleanly.

Equality is a test, not a benchmark: the same steps and failure, touchdown times within 1e-9 s,
|dq| <= 1e-8 rad and |dT| <= 1e-6 N m over the whole walk.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from kneewalker.control import ComputedTorque, SlidingMode, TorqueQP
from kneewalker.walker import Biped, InvalidArgumentError, Simulator, WalkSettings, urdf_variant
from kneewalker.walker.native import cache_dir


@pytest.fixture(scope="module")
def heavy(biped, tmp_path_factory):
    return Biped.from_urdf(urdf_variant(biped.urdf_path, mass_scale=1.1,
                                        output=tmp_path_factory.mktemp("variants") / "heavy.urdf"))


def _walk(biped, gait, make, backend, plant=None, limits=None, steps=4):
    controller = make(biped.dynamics_model(), gait)
    return Simulator(biped, controller, WalkSettings(backend=backend), plant=plant, torque_limits=limits).run(steps)


def assert_same_walk(a, b):
    assert a.steps_completed == b.steps_completed
    assert (a.failure is None) == (b.failure is None)
    if a.failure is not None:
        assert a.failure.reason == b.failure.reason and a.failure.step == b.failure.step
    assert len(a.impacts) == len(b.impacts)
    for x, y in zip(a.impacts, b.impacts, strict=True):
        assert abs(x.time - y.time) <= 1e-9
    assert a.q.shape == b.q.shape
    assert np.abs(a.q - b.q).max() <= 1e-8
    assert np.abs(a.v - b.v).max() <= 1e-7
    assert np.abs(a.T - b.T).max() <= 1e-6
    assert np.abs(a.contact - b.contact).max() <= 1e-6
    assert np.abs(a.q_desired - b.q_desired).max() <= 1e-12
    assert a.info.saturated_samples == b.info.saturated_samples


@pytest.mark.parametrize("make", [ComputedTorque, SlidingMode], ids=["ctm", "smc"])
@pytest.mark.parametrize("case", ["nominal", "plant 110%", "ankle limit"])
def test_compiled_walks_equal_the_pinocchio_path(biped, default_gait, heavy, make, case):
    plant = heavy if case == "plant 110%" else None
    # An ankle limit that binds: CTM then falls in its first step, SMC walks on.
    limits = np.array([0.7 * 35.0, np.inf, np.inf, np.inf]) if case == "ankle limit" else None
    reference = _walk(biped, default_gait, make, "python", plant, limits)
    compiled = _walk(biped, default_gait, make, "compiled", plant, limits)
    assert reference.info.backend == "python"
    assert compiled.info.backend == "compiled"
    assert_same_walk(reference, compiled)
    if case == "ankle limit":
        assert compiled.info.saturated_samples > 0


def test_a_fall_is_located_the_same_way(biped, default_gait):
    limits = np.array([5.0, np.inf, np.inf, np.inf])
    a = _walk(biped, default_gait, ComputedTorque, "python", limits=limits)
    b = _walk(biped, default_gait, ComputedTorque, "compiled", limits=limits)
    assert a.failure is not None and a.steps_completed == 0
    assert_same_walk(a, b)
    assert b.failure.time == pytest.approx(a.failure.time, abs=1e-12)


@pytest.mark.parametrize("limit", [None, 20.0, 5.0])
def test_torque_qp_closed_form_equals_proxsuite(biped, default_gait, limit):
    """With one limited joint the compiled QP law is the closed-form optimum of the QP proxsuite solves."""
    limits = None if limit is None else np.array([limit, np.inf, np.inf, np.inf])

    def make(dynamics, gait):
        return TorqueQP(dynamics, gait, torque_limits=limits)

    a = _walk(biped, default_gait, make, "python", limits=limits)
    b = _walk(biped, default_gait, make, "compiled", limits=limits)
    assert b.info.backend == "compiled"
    assert_same_walk(a, b)


def test_the_virtual_machine_runs_the_same_functions(biped, default_gait):
    a = _walk(biped, default_gait, SlidingMode, "python", steps=2)
    b = _walk(biped, default_gait, SlidingMode, "virtual-machine", steps=2)
    assert b.info.backend == "virtual machine"
    assert_same_walk(a, b)


@pytest.mark.parametrize("fractions, together", [((0.9, 0.85, None, None), True), ((0.8, None, 0.8, None), False),
                                                 ((0.9, 0.9, 0.9, 0.9), True)],
                         ids=["ankle and knee", "ankle and hip", "every joint"])
def test_torque_qp_over_the_box_equals_proxsuite(biped, default_gait, fractions, together):
    """With several limited joints the compiled QP law, the least-cost optimum over the torque box's faces, is the
    optimum proxsuite finds, where the limits bind one at a time and together."""
    peaks = np.abs(_walk(biped, default_gait, TorqueQP, "compiled", steps=3).T).max(axis=0)  # N m, unlimited
    limits = np.array([np.inf if f is None else f * p for f, p in zip(fractions, peaks, strict=True)])

    def make(dynamics, gait):
        return TorqueQP(dynamics, gait, torque_limits=limits)

    a = _walk(biped, default_gait, make, "python", limits=limits, steps=3)
    b = _walk(biped, default_gait, make, "compiled", limits=limits, steps=3)
    assert b.info.backend == "compiled" and b.succeeded
    assert_same_walk(a, b)
    limited = np.isfinite(limits)
    at_limit = np.abs(b.T[:, limited]) >= limits[limited] * (1.0 - 1e-12)
    assert at_limit.any(axis=0).all()  # each limit binds
    if together:  # two or more at once
        assert (at_limit.sum(axis=1) >= 2).any()
    assert np.all(np.abs(b.T[:, limited]) <= limits[limited])


def test_auto_takes_the_compiled_path_only_when_it_can(biped, default_gait):
    assert _walk(biped, default_gait, ComputedTorque, "auto", steps=1).info.backend == "compiled"
    two_limits = np.array([30.0, 200.0, np.inf, np.inf])  # the QP over the torque box's faces

    def make(dynamics, gait):
        return TorqueQP(dynamics, gait, torque_limits=two_limits)

    assert _walk(biped, default_gait, make, "auto", limits=two_limits, steps=1).info.backend == "compiled"

    class Plain:  # a controller written in plain Python: the Python loop, unchanged
        def __init__(self):
            self.inner = ComputedTorque(biped.dynamics_model(), default_gait)
            self.reference = default_gait

        def reset(self, t, q, v):
            self.inner.reset(t, q, v)

        def torque(self, t, q, v):
            return self.inner.torque(t, q, v)

    r = Simulator(biped, Plain()).run(1)
    assert r.info.backend == "python" and r.steps_completed == 1
    with pytest.raises(InvalidArgumentError, match="compiled"):
        Simulator(biped, Plain(), WalkSettings(backend="compiled")).run(1)


def test_gains_limits_gait_and_masses_are_parameters_not_recompiles(biped, default_gait, heavy, tmp_path):
    """One compiled library per law serves other gains, limits, plants and gaits (a fresh process, a fresh cache)."""
    gait_file = tmp_path / "gait.json"
    default_gait.save(gait_file)
    code = f"""
import numpy as np
from kneewalker.control import ComputedTorque
from kneewalker.planning import Gait
from kneewalker.walker import Biped, Simulator, urdf_variant
b = Biped.default()
g = Gait.load({str(gait_file)!r})
heavy = Biped.from_urdf(urdf_variant(b.urdf_path, mass_scale=1.1, output={str(tmp_path / "heavy.urdf")!r}))
walks = []
for omega, plant, limit in ((40.0, None, None), (30.0, heavy, None), (40.0, heavy, 25.0)):
    limits = None if limit is None else np.array([limit, np.inf, np.inf, np.inf])
    r = Simulator(b, ComputedTorque(b.dynamics_model(), g, omega_n=omega), plant=plant, torque_limits=limits).run(1)
    walks.append(r.info.backend)
print(",".join(walks))
"""
    env = {**os.environ, "KNEEWALKER_CACHE_DIR": str(tmp_path / "cache")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "compiled,compiled,compiled"
    libraries = sorted(p.name for p in (tmp_path / "cache").glob("*.so"))
    assert len(libraries) == 1 and libraries[0].startswith("kw_ctm_"), libraries


@pytest.mark.parametrize("trouble", ["compiler fails", "read-only cache"])
def test_a_compile_failure_falls_back_with_one_warning(tmp_path, trouble):
    cache = tmp_path / "cache"
    if trouble == "read-only cache":  # a folder nobody can create, root included: its parent is a file
        (tmp_path / "blocker").write_text("")
        cache = tmp_path / "blocker" / "cache"
    env = {**os.environ, "KNEEWALKER_CACHE_DIR": str(cache)}
    if trouble == "compiler fails":
        env["CC"] = "false"  # a compiler that exits with an error
    code = """
import json, numpy as np
from kneewalker.control import ComputedTorque
from kneewalker.planning import optimize_gait
from kneewalker.walker import Biped, Simulator, WalkSettings
b = Biped.default()
g = optimize_gait(b)
out = []
for backend in ("auto", "auto", "python"):
    r = Simulator(b, ComputedTorque(b.dynamics_model(), g), WalkSettings(backend)).run(1)
    out.append([r.info.backend, r.steps_completed, r.q[-1].tolist()])
print(json.dumps(out))
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    warnings = [line for line in proc.stderr.splitlines() if "RuntimeWarning" in line]
    assert len(warnings) == 1 and "virtual machine" in warnings[0], proc.stderr
    runs = json.loads(proc.stdout)
    assert [r[0] for r in runs] == ["virtual machine", "virtual machine", "python"]
    assert [r[1] for r in runs] == [1, 1, 1]
    assert np.allclose(runs[0][2], runs[2][2], atol=1e-10) and np.allclose(runs[1][2], runs[2][2], atol=1e-10)


def test_the_cache_folder_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("KNEEWALKER_CACHE_DIR", str(tmp_path / "elsewhere"))
    assert cache_dir() == tmp_path / "elsewhere"
    monkeypatch.delenv("KNEEWALKER_CACHE_DIR")
    assert cache_dir().parts[-2:] == ("kneewalker", "compiled")


@pytest.mark.parametrize("make", [ComputedTorque, SlidingMode], ids=["ctm", "smc"])
def test_a_fixed_control_clock_samples_on_its_grid_on_both_paths(biped, default_gait, make):
    """clock="fixed": every control call on the 1 ms grid from the start, the impact between ticks."""
    walks = {}
    for backend in ("python", "compiled"):
        controller = make(biped.dynamics_model(), default_gait)
        walks[backend] = Simulator(biped, controller, WalkSettings(clock="fixed", backend=backend)).run(3)
    a, b = walks["python"], walks["compiled"]
    assert a.steps_completed == 3 and a.info.clock == "fixed"
    assert_same_walk(a, b)
    ticks = a.t[:-1] * 1000.0  # the last sample is the final touchdown itself
    assert np.abs(ticks - np.round(ticks)).max() < 1e-6
    impacts = [e.time for e in a.impacts]
    assert any(abs(t * 1000.0 - round(t * 1000.0)) > 1e-3 for t in impacts)  # touchdowns fall between ticks
    event = Simulator(biped, make(biped.dynamics_model(), default_gait), WalkSettings(backend="compiled")).run(3)
    assert event.info.clock == "event"
    after = np.searchsorted(event.t, event.impacts[0].time)
    assert event.t[after] == pytest.approx(event.impacts[0].time, abs=1e-12)  # event clock: restart at impact
