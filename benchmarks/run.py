"""kneewalker benchmarks: one script, one table of figures.

Usage: ``python benchmarks/run.py [--only model,gait,sim,hzd,study,ensemble,human,friction,peer]`` (the peer row
needs the ``bench`` extra, MuJoCo: ``pip install ".[bench]"``).
Times are medians of repeated runs on this machine; nothing here is a test.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROWS: list[tuple[str, str, str]] = []


def per_call_us(fn: Callable[[], object], repeat: int = 7, number: int = 2000) -> float:
    """Median per-call wall time in microseconds."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return statistics.median(times) * 1e6


def row(name: str, value: str, note: str = "") -> None:
    ROWS.append((name, value, note))
    print(f"  {name:<48} {value:>14}  {note}", flush=True)


def time_reproduce(*flag_sets: list[str]) -> None:
    """One row per flag set: ``kneewalker reproduce --no-html [flags]`` with a warm cache, in the same run."""
    import os
    import subprocess
    import sys
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        script = shutil.which("kneewalker", path=os.path.dirname(sys.executable)) or "kneewalker"
        for flags in flag_sets:
            t0 = time.perf_counter()
            subprocess.run([script, "reproduce", "-o", f"{tmp}/out", "--no-html", *flags], check=True,
                           capture_output=True)
            row(f"`kneewalker reproduce {' '.join(flags)}` (no HTML), warm cache", f"{time.perf_counter() - t0:.1f} s",
                "2 workers")


def bench_model() -> None:
    import pinocchio as pin

    from kneewalker.walker import OFFSET, Biped

    biped = Biped.default()
    model, data = biped.model, biped.model.createData()
    q = OFFSET + np.array([0.1, -0.2, 0.3, 0.4])
    v = np.array([1.0, 0.5, -0.3, 2.0])
    qr, vr = biped.to_relative(q, v)
    qf, vf = biped.floating_state(qr, vr)
    raw = {
        "pin.crba": lambda: pin.crba(model, data, qf),
        "pin.computeCoriolisMatrix": lambda: pin.computeCoriolisMatrix(model, data, qf, vf),
        "pin.computeGeneralizedGravity": lambda: pin.computeGeneralizedGravity(model, data, qf),
    }
    raw_total = 0.0
    for name, fn in raw.items():
        t = per_call_us(fn)
        raw_total += t
        row(name, f"{t:.2f} us")
    row("raw crba + Coriolis + gravity", f"{raw_total:.2f} us")
    t_dyn = per_call_us(lambda: biped.dynamics(q, v))
    row("Biped.dynamics (absolute)", f"{t_dyn:.2f} us", f"{t_dyn / raw_total:.2f}x raw (target <= 2x); its arguments "
        "checked, mapped to and from the floating model, its results checked finite")
    interface = biped.dynamics_model()
    t_dyn_int = per_call_us(lambda: interface.terms(q, v))
    row("BipedDynamics.terms (controller path)", f"{t_dyn_int:.2f} us", f"{t_dyn_int / raw_total:.2f}x raw")
    T = np.array([10.0, -5.0, 3.0, 1.0])
    work = biped.create_data()
    t_fd = per_call_us(lambda: biped.stance_dynamics(work, qf, vf, T))
    row("Biped.stance_dynamics (simulator path)", f"{t_fd:.2f} us")
    J = biped.foot_point_jacobian(qf, swing=True)
    t_raw_imp = per_call_us(lambda: pin.impulseDynamics(model, data, qf, vf, J, 0.0, 0.0))
    row("pin.impulseDynamics (Jacobian overload)", f"{t_raw_imp:.2f} us")
    t_imp = per_call_us(lambda: biped.impact(q, v), number=500)
    row("Biped.impact (KKT + relabel)", f"{t_imp:.2f} us")
    bench_gain_rule(biped)


def bench_gain_rule(biped) -> None:
    """``SlidingMode`` with the eq. 15 gains and boundary layer along the gait (201 samples), beside the same rule
    state by state through Pinocchio in the same run."""
    from kneewalker.control import SlidingMode
    from kneewalker.planning import optimize_gait

    gait = optimize_gait(biped)
    dynamics = biped.dynamics_model("absolute")

    class StateByState:  # the interface without its batched terms: the rule's other path
        nv, actuation = dynamics.nv, dynamics.actuation

        def terms(self, q, v):
            return dynamics.terms(q, v)

        def inverse_dynamics(self, q, v, a):
            return dynamics.inverse_dynamics(q, v, a)

    batched = per_call_us(lambda: SlidingMode(dynamics, gait), number=200) / 1e3
    one_by_one = per_call_us(lambda: SlidingMode(StateByState(), gait), repeat=3, number=20) / 1e3
    row("SlidingMode(...) with the eq. 15 gains (201 samples)", f"{batched:.2f} ms",
        f"{one_by_one / batched:.0f}x faster than state by state ({one_by_one:.1f} ms); target <= 1 ms")


def _median_seconds(fn: Callable[[], object], repeat: int = 3) -> tuple[float, object]:
    """Median wall time (s) of ``fn`` over ``repeat`` runs, and the last result."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


#: Times optimize_gait on the default walker in a fresh interpreter (imports and the walker excluded).
_FIRST_SOLVE = """
import time
from kneewalker.planning import optimize_gait
from kneewalker.walker import Biped
biped = Biped.default()
t0 = time.perf_counter()
optimize_gait(biped)
print(time.perf_counter() - t0)
"""


def bench_gait() -> None:
    import os
    import subprocess
    import tempfile
    from unittest import mock

    from kneewalker.planning import GaitOptions, GaitPlanner, JointRanges, optimize_gait, optimize_gaits
    from kneewalker.planning.gait_nlp import nlp_pieces
    from kneewalker.planning.native_stages import NATIVE, NativeStages
    from kneewalker.planning.reach import touchdown_reach
    from kneewalker.walker import Biped

    biped = Biped.default()
    # The compiled pieces: compiled once per machine (timed here in a fresh cache), then loaded from disk.
    with tempfile.TemporaryDirectory() as tmp, mock.patch.dict(os.environ, {"KNEEWALKER_CACHE_DIR": tmp}):
        fresh = NativeStages()
        t0 = time.perf_counter()
        for piece in nlp_pieces(biped, GaitOptions()):
            fresh.schedule(piece)
        fresh.wait()
        compile_seconds = time.perf_counter() - t0
    row("compile the default gait's pieces (once per machine)", f"{compile_seconds:.1f} s",
        f"in the background once used in {NATIVE.compile_after} NLP builds; meanwhile the virtual machine serves")
    for piece in nlp_pieces(biped, GaitOptions()):  # loaded from the user's cache, or compiled into it
        NATIVE.schedule(piece)
    NATIVE.wait()

    lengths = [0.55, 0.60, 0.65, 0.70, 0.75, 0.80]
    for compiled in (True, False):
        label = "compiled pieces" if compiled else "virtual machine"
        cold, gait = _median_seconds(lambda c=compiled: optimize_gait(biped, planner=GaitPlanner(biped, compiled=c)))
        s, c = gait.solver, gait.checks
        row(f"cold solve, refined to 1e-5 rad, {label}", f"{cold:.2f} s",
            f"{gait.segments} segments, {s.refinements + 1} passes, {s.iterations_total} it, replay error "
            f"{c.replay_error:.1e} rad{' (target <= 0.5 s)' if compiled else ''}")
        planner = GaitPlanner(biped, compiled=compiled)
        warm_time, warm = _median_seconds(lambda g=gait, p=planner: optimize_gait(
            biped, step_length=g.step_length * 1.05, initial_guess=g, planner=p))
        row(f"warm solve +5% length, {label}", f"{warm_time:.2f} s",
            f"{warm.solver.refinements + 1} pass(es), {warm.solver.iterations_total} it, cached solver"
            f"{' (target <= 0.15 s)' if compiled else ''}")
        t0 = time.perf_counter()
        family = optimize_gaits(biped, lengths, planner=GaitPlanner(biped, compiled=compiled))
        total = time.perf_counter() - t0
        members = ", ".join(f"{g.solver.total_seconds:.2f}" for g in family)
        row(f"continuation 0.55 -> 0.80 m in 6, {label}", f"{total:.2f} s",
            f"{sum(g.solver.iterations_total for g in family)} it; per member {members} s"
            f"{' (target <= 1.5 s)' if compiled else ''}")
        if compiled:
            # The same family without the predictors: each member from the last one, on its carried mesh.
            t0 = time.perf_counter()
            chain, plain = GaitPlanner(biped), []
            for length in lengths:
                plain.append(optimize_gait(biped, step_length=length, planner=chain,
                                           initial_guess=plain[-1] if plain else None))
            slower = time.perf_counter() - t0
            row("continuation 0.55 -> 0.80 m, each member from the last (no predictors)", f"{slower:.2f} s",
                f"{sum(g.solver.iterations_total for g in plain)} it; predictors {slower / total:.2f}x faster")
            reach = family[-1].solver.touchdown_reach
            short = [g.solver.total_seconds for g in family[:-1]]
            row("  the same family's first five members (0.55 -> 0.75 m)", f"{sum(short):.2f} s",
                f"0.80 m is {100 * lengths[-1] / reach:.1f}% of the reach at touchdown ({reach:.3f} m): its "
                f"touchdown pose is pinned by the joint ranges")
            t0 = time.perf_counter()
            speeds = optimize_gaits(biped, speeds=[0.6, 0.7, 0.8, 0.9, 1.0], planner=GaitPlanner(biped))
            row("continuation over speeds 0.6 -> 1.0 m/s in 5 (step length 0.55 m)",
                f"{time.perf_counter() - t0:.2f} s", f"{sum(g.solver.iterations_total for g in speeds)} it")
            t0 = time.perf_counter()
            wide = touchdown_reach(biped, JointRanges().knee_flexion, (-0.8, 0.8), GaitPlanner(biped).symbolic)
            row("reach at touchdown, new joint ranges (thighs +-0.8 rad)", f"{(time.perf_counter() - t0) * 1e3:.0f} ms",
                f"{wide.step_length:.3f} m; kept per body and ranges")
    first = subprocess.run([sys.executable, "-c", _FIRST_SOLVE], check=True, capture_output=True, text=True)
    row("cold solve, the first in a fresh process", f"{float(first.stdout):.2f} s",
        "symbolic model, pieces and solvers built; compiled pieces loaded from the disk cache")
    uniform, _ = _median_seconds(lambda: optimize_gait(biped, planner=GaitPlanner(biped, compiled=False),
                                                       refine=False))
    row("cold solve, uniform 24 segments (the old configuration)", f"{uniform:.2f} s", "virtual machine, not refined")
    commands = {}
    for starts in (1, 4, 1, 4):  # interleaved, the faster of two runs each
        t0 = time.perf_counter()
        subprocess.run([shutil.which("kneewalker") or "kneewalker", "gait", "--starts", str(starts), "-o",
                        "/tmp/kneewalker-bench-gait.json"], check=True, capture_output=True)
        commands[starts] = min(commands.get(starts, math.inf), time.perf_counter() - t0)
    row("whole `kneewalker gait --starts 1` command", f"{commands[1]:.2f} s", "one start, on the canonical mesh")
    row("whole `kneewalker gait` command (4 starts)", f"{commands[4]:.2f} s",
        f"the multi-start adds {commands[4] - commands[1]:.2f} s in this process (target <= 2 s; < 4 s in all)")


def bench_sim() -> None:
    import pinocchio as pin

    from kneewalker.planning import optimize_gait
    from kneewalker.study import make_controller
    from kneewalker.walker import Biped, Simulator, WalkSettings

    biped = Biped.default()
    gait = optimize_gait(biped)
    for kind in ("ctm", "smc", "qp"):
        # CTM and SMC as in the paper's unlimited walks; the QP with an ankle limit that binds (its closed form).
        limits = np.array([25.0, np.inf, np.inf, np.inf]) if kind == "qp" else None
        factors = {}
        for backend in ("python", "compiled", "virtual-machine"):
            walls = []
            sim = Simulator(biped, make_controller(kind, biped, gait, torque_limits=limits), WalkSettings(backend),
                            torque_limits=limits)
            sim.run(1)  # builds (and, the first time on this machine, compiles) the closed loop
            for _ in range(5 if backend != "python" else 3):
                result = sim.run(4)
                walls.append(result.wall_time)
            wall = statistics.median(walls)
            factors[backend] = result.duration / wall
            target = {"python": "", "compiled": " (target >= 400x)", "virtual-machine": " (target >= 50x)"}[backend]
            condition = "no limit" if limits is None else f"ankle {limits[0]:.0f} N m"
            row(f"4-step {kind.upper()} walk, {condition}, {backend}", f"{wall * 1e3:.1f} ms",
                f"real-time factor {factors[backend]:.0f}x{target}, path {result.info.backend}, "
                f"{result.steps_completed} steps")
        row(f"{kind.upper()} compiled / Python, same run", f"{factors['compiled'] / factors['python']:.1f}x",
            "(target >= 20x)")
    two_limits = np.array([25.0, 90.0, np.inf, np.inf])  # N m: ankle and stance knee, both binding
    walls = {}
    for backend in ("python", "compiled"):
        sim = Simulator(biped, make_controller("qp", biped, gait, torque_limits=two_limits), WalkSettings(backend),
                        torque_limits=two_limits)
        sim.run(1)
        result = sim.run(4)
        walls[backend] = result.wall_time
    row("QP with two limited joints", f"{walls['compiled'] * 1e3:.1f} ms",
        f"path {result.info.backend} (the optimum over the torque box's faces); Python path (proxsuite) "
        f"{walls['python'] * 1e3:.0f} ms, {walls['python'] / walls['compiled']:.0f}x slower, same run")
    slipping = Simulator(biped, make_controller("smc", biped, gait), WalkSettings("python", friction=0.3)).run(4)
    for path, walk in (("compiled", result), ("python", slipping)):
        t0 = time.perf_counter()
        report = walk.audit()
        row(f"audit of a 4-step walk ({path} path, {'SMC on mu 0.3' if path == 'python' else 'QP'})",
            f"{time.perf_counter() - t0:.2f} s", f"{len(walk.t)} samples replayed by the other path; "
            f"{'all checks passed' if report.passed else 'FAILED'}; the walk took {walk.wall_time * 1e3:.0f} ms")
    # The ceiling: Pinocchio's own calls per control period (4 RK4 stages + the controller's RNEA).
    qf, vf = biped.floating_state(*biped.to_relative(*gait.start_state()))
    tau = np.zeros(6)
    J = biped._rolling_jacobian
    z = np.zeros(2)
    model, data = biped.model, biped.model.createData()
    t_fd = per_call_us(lambda: pin.forwardDynamics(model, data, qf, vf, tau, J, z))
    t_rnea = per_call_us(lambda: pin.rnea(model, data, qf, vf, vf))
    ceiling = 4 * t_fd + t_rnea
    row("Pinocchio calls per control period", f"{ceiling:.1f} us",
        f"4 x forwardDynamics {t_fd:.1f} + RNEA {t_rnea:.1f}: the Python path's ceiling {1e3 / ceiling:.0f}x")


def bench_hzd() -> None:
    from kneewalker.control import HybridZeroDynamics, zero_dynamics_orbit
    from kneewalker.planning import DEFAULT_HZD_DEGREE, optimize_gait
    from kneewalker.walker import Biped, Simulator, WalkSettings

    biped = Biped.default()
    t0 = time.perf_counter()
    passive = optimize_gait(biped, passive_ankle=True)
    row("passive-ankle gait, cold, refined", f"{time.perf_counter() - t0:.2f} s",
        f"{passive.segments} segments, replay error {passive.checks.replay_error:.1e} rad (target <= 2 s)")
    t0 = time.perf_counter()
    gait = optimize_gait(biped, passive_ankle=True, virtual_constraint_degree=DEFAULT_HZD_DEGREE)
    row("HZD gait (passive ankle + Bezier constraints), cold", f"{time.perf_counter() - t0:.2f} s",
        f"{gait.segments} segments, {gait.solver.iterations_total} IPOPT iterations over every pass, replay "
        f"error {gait.checks.replay_error:.1e} rad (target <= 2 s)")
    vc = gait.virtual_constraints
    controller = HybridZeroDynamics(biped.dynamics_model(), vc, reference=gait)

    def impact(q, v):
        after = biped.impact(q, v)
        return after.q, after.v

    t0 = time.perf_counter()
    orbit = zero_dynamics_orbit(biped.dynamics_model(), vc, impact)
    row("zero-dynamics orbit and restricted Poincare map", f"{(time.perf_counter() - t0) * 1e3:.0f} ms",
        f"multiplier {orbit.multiplier:.3f}")
    factors = {}
    for backend, steps in (("python", 20), ("compiled", 20), ("compiled", 100)):
        sim = Simulator(biped, controller, WalkSettings(backend=backend), step_time=gait.step_time)
        sim.run(1)
        walls = []
        for _ in range(3):
            result = sim.run(steps)
            walls.append(result.wall_time)
        wall = statistics.median(walls)
        factors[(backend, steps)] = result.duration / wall
        row(f"{steps}-step HZD walk, ankle passive, {backend}", f"{wall * 1e3:.0f} ms",
            f"real-time factor {factors[(backend, steps)]:.0f}x, {result.steps_completed} steps, max |T_ankle| "
            f"{np.abs(result.T[:, 0]).max():.1e} N m")
    row("HZD compiled / Python, same run", f"{factors[('compiled', 20)] / factors[('python', 20)]:.1f}x")


def reproduce_stages(out: str) -> None:
    """Where `reproduce`'s time goes: the study in this process (warm cache, 2 workers, HTML included), each stage
    from its progress line to the next; the last runs to the files written."""
    from kneewalker.study.paper import reproduce

    marks: list[tuple[float, str]] = []

    def progress(line: str) -> None:
        if line.startswith("["):
            marks.append((time.perf_counter(), stage_label(line)))

    t0 = time.perf_counter()
    reproduce(out, workers=2, progress=progress)
    end = time.perf_counter()
    total = end - t0
    rows = [(t0, "[0/8] the walker and the worker pool"), *marks]
    for (start, label), finish in zip(rows, [*(t for t, _ in rows[1:]), end], strict=True):
        row(f"  {label[:46]}", f"{finish - start:.2f} s", f"{100 * (finish - start) / total:.0f}% of the study")
    row("`reproduce` in one process, warm cache, HTML included", f"{total:.1f} s", "2 workers: the stages above")
    reproduce_work(f"{out}_serial")


def reproduce_work(out: str) -> None:
    """What `reproduce`'s time is spent on: the study on one worker (no pool: every task in this process, so each
    stage's time is its work, not its wait), each stage split into walks (``Simulator.run``), figures and files
    drawn (the ``plot_*`` functions, the HTML animation) and the rest (planning, thresholds' and Floquet's
    arithmetic, records, the report)."""
    import kneewalker.viz.meshcat_viewer as viewer
    import kneewalker.viz.plots as plots
    from kneewalker.study.paper import reproduce
    from kneewalker.walker.simulator import Simulator

    spent = {"walks": 0.0, "figures": 0.0}
    counts = {"walks": 0, "figures": 0}

    def timed(function, kind):
        def wrapper(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                spent[kind] += time.perf_counter() - t0
                counts[kind] += 1
        return wrapper

    patched = [(Simulator, "run", "walks"), (viewer, "write_animation_html", "figures"),
               *((plots, name, "figures") for name in dir(plots) if name.startswith("plot_"))]
    originals = [(owner, name, getattr(owner, name)) for owner, name, _ in patched]
    marks: list[tuple[float, str, float, float]] = []

    def progress(line: str) -> None:
        if line.startswith("["):
            marks.append((time.perf_counter(), stage_label(line), spent["walks"],
                          spent["figures"]))

    for owner, name, kind in patched:
        setattr(owner, name, timed(getattr(owner, name), kind))
    try:
        t0 = time.perf_counter()
        reproduce(out, workers=1, progress=progress)
        end = time.perf_counter()
    finally:
        for owner, name, original in originals:
            setattr(owner, name, original)
    total = end - t0
    rows = [(t0, "[0/8] the walker", 0.0, 0.0), *marks]
    finals = [*((t, w, f) for t, _, w, f in rows[1:]), (end, spent["walks"], spent["figures"])]
    for (start, label, walks0, figures0), (finish, walks1, figures1) in zip(rows, finals, strict=True):
        wall, walks, figures = finish - start, walks1 - walks0, figures1 - figures0
        row(f"  {label[:46]}", f"{wall:.2f} s", f"walks {walks:.2f} s, figures {figures:.2f} s, the rest "
            f"{wall - walks - figures:.2f} s")
    rest = total - spent["walks"] - spent["figures"]
    row("`reproduce` on one worker, warm cache, HTML included", f"{total:.1f} s",
        f"walks {spent['walks']:.1f} s ({counts['walks']} runs), figures and the animation {spent['figures']:.1f} s "
        f"({counts['figures']} files), the rest {rest:.1f} s (planning, thresholds' and Floquet's arithmetic, "
        "records, report)")


def bench_study() -> None:
    import os
    import subprocess
    import sys
    import tempfile

    from kneewalker.planning import optimize_gait
    from kneewalker.study.parallel import Payload, Workers
    from kneewalker.study.robustness import SweepGrid, sweep
    from kneewalker.walker import Biped

    with tempfile.TemporaryDirectory() as tmp:
        script = shutil.which("kneewalker", path=os.path.dirname(sys.executable)) or "kneewalker"
        for label, env in (("cold compile cache", {"KNEEWALKER_CACHE_DIR": f"{tmp}/cold"}), ("warm cache", {})):
            t0 = time.perf_counter()
            subprocess.run([script, "reproduce", "-o", f"{tmp}/reproduce"], check=True, capture_output=True,
                           env={**os.environ, **env})
            # on the benchmark host (this host is slower some days: compare with the rows beside)
            target = "(target <= 10 s)" if "cold" in label else "(target <= 5 s)"
            row(f"whole `kneewalker reproduce`, {label}", f"{time.perf_counter() - t0:.1f} s",
                f"2 workers, HTML included {target}")
        reproduce_stages(f"{tmp}/stages")
        biped = Biped.default()
        payload = Payload.of(biped, optimize_gait(biped))
        grid = SweepGrid(["ctm", "smc"], [20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0], [0.9, 1.0, 1.1, 1.2], 20)
        rates = {}
        for workers in (1, 2):
            t0 = time.perf_counter()
            result = sweep(payload, grid, out_dir=f"{tmp}/sweep{workers}", workers=Workers(workers))
            wall = time.perf_counter() - t0
            steps = sum(r["steps_completed"] for r in result.rows)
            rates[workers] = steps / result.compute_seconds
            row(f"sweep throughput, {workers} worker(s)", f"{rates[workers] / workers:.0f} steps/s/worker",
                f"{len(result.rows)} cells, {steps} steps in {result.compute_seconds:.1f} s of cells "
                f"(+ {wall - result.compute_seconds:.1f} s of files) (target >= 400 per worker)")
        row("sweep parallel efficiency (2 workers)", f"{rates[2] / (2 * rates[1]):.2f}", "(target >= 0.8)")
        t0 = time.perf_counter()
        subprocess.run([script, "sweep", "--gait", f"{tmp}/reproduce/gait.json", "-o", f"{tmp}/map"], check=True,
                       capture_output=True)
        wall = time.perf_counter() - t0
        rows = json.loads(Path(f"{tmp}/map/sweep.json").read_text())["rows"]
        steps = sum(r["steps_completed"] for r in rows)
        row("default `kneewalker sweep`: 41 x 41 x 20 steps", f"{wall:.1f} s",
            f"{len(rows)} cells (CTM, SMC, QP), {steps} steps: {steps / wall / 2:.0f} steps/s/worker, 2 workers, "
            "everything included (target <= 45 s)")


def bench_ensemble() -> None:
    import contextlib

    from kneewalker.study.ensemble import ensemble_design, run_ensemble
    from kneewalker.study.parallel import Workers, worker_pool
    from kneewalker.walker import Biped

    urdf = str(Biped.default().urdf_path)
    design = ensemble_design()
    seconds = {}
    for workers in (2, 1):
        t0 = time.perf_counter()
        with worker_pool(workers) or contextlib.nullcontext() as pool:
            result = run_ensemble(urdf, design, workers=Workers(workers, pool=pool))
        seconds[workers] = time.perf_counter() - t0
        busy = sum(c.wall_time for c in result.configurations)
        row(f"full ensemble, {len(design)} configurations, {workers} worker(s)", f"{seconds[workers]:.1f} s",
            f"{busy:.1f} s in configurations, the rest planning {2 * len({c.gait_key for c in design})} gaits"
            + (" (target <= 90 s, warm compile cache)" if workers == 2 else ""))
    row("ensemble 1 worker / 2 workers, same run", f"{seconds[1] / seconds[2]:.2f}x")
    time_reproduce([], ["--ensemble"])


def bench_human() -> None:
    from kneewalker.planning import GaitPlanner, optimize_gait
    from kneewalker.planning.human import gait_profile, torque_effort
    from kneewalker.planning.tradeoff import human_tradeoff
    from kneewalker.walker import Biped

    biped = Biped.default()
    planner = GaitPlanner(biped)
    torque = optimize_gait(biped, planner=planner)
    scores = {m: gait_profile(torque, biped, m).gps for m in ("time", "phase")}
    row("GPS of the default gait (thigh, knee; very slow class)", f"{scores['phase']:.1f} deg",
        f"phase-normalised; time-normalised {scores['time']:.1f} deg (outside figures: 9.3 and 12.0)")
    for label, fresh in (("cold", GaitPlanner(biped)), ("planner reused", planner)):
        seconds, human = _median_seconds(lambda p=fresh: optimize_gait(biped, cost="human", planner=p))
        phase = gait_profile(human, biped, "phase").gps
        row(f"human-like gait (weight 0.03), {label}", f"{seconds:.2f} s",
            f"GPS {phase:.1f} deg phase-normalised (target <= 8), replay {human.checks.replay_error:.1e} rad, torque "
            f"effort {torque_effort(human) / torque_effort(torque):.2f}x the torque cost's (target < 2 s)")
    t0 = time.perf_counter()
    points = human_tradeoff(biped, [0.0, 0.01, 0.03, 0.1, 0.3, 1.0], planner=GaitPlanner(biped))
    row("trade-off, 6 weights 0 -> 1, each from the last", f"{time.perf_counter() - t0:.2f} s",
        "GPS " + " -> ".join(f"{p.gps_phase:.1f}" for p in points) + " deg")


def bench_friction() -> None:

    from kneewalker.planning import optimize_gait
    from kneewalker.study import make_controller
    from kneewalker.walker import Biped, Simulator, WalkSettings

    biped = Biped.default()
    gait = optimize_gait(biped)
    # 20-step walks on floors that make the foot slide: now and then (CTM at 0.35), often (SMC at 0.35), and a
    # stick-slip chatter of ~11 slides a step (SMC at 0.3).
    rolling: dict[str, Simulator] = {}  # each controller's compiled rolling walk (its simulator)

    def speed(sim: Simulator) -> float:  # a 20-step walk's real-time factor
        walk = sim.run(20)
        return walk.duration / walk.wall_time

    for kind, mu in (("ctm", None), ("ctm", 0.35), ("smc", None), ("smc", 0.35), ("smc", 0.3)):
        factors, sims = {}, {}
        for backend in ("python", "compiled"):
            sim = sims[backend] = Simulator(biped, make_controller(kind, biped, gait),
                                            WalkSettings(backend=backend, friction=mu))
            sim.run(1)
            walls, result = [], None
            for _ in range(3 if backend == "compiled" else 1):
                result = sim.run(20)
                walls.append(result.wall_time)
            factors[backend] = result.duration / statistics.median(walls)
        floor = "rolling foot" if mu is None else f"mu {mu:g}"
        if mu is None:
            rolling[kind] = sims["compiled"]
            against = ""
        else:
            roll, slip = rolling[kind], sims["compiled"]
            rolled, slipped = back_to_back(lambda roll=roll: speed(roll), lambda slip=slip: speed(slip), 5)
            ratios = [s / r for r, s in zip(rolled, slipped, strict=True)]
            target = " (target >= 0.6x)" if (kind, mu) == ("smc", 0.3) else ""
            against = (f"; {statistics.median(ratios):.2f}x the rolling walk's speed{target} (median of 5 pairs run "
                       f"back to back, {min(ratios):.2f}-{max(ratios):.2f})")
        row(f"20-step {kind.upper()} walk, {floor}, compiled", f"{factors['compiled']:.0f}x",
            f"real time; {len(result.slides)} slides{against}; Python path {factors['python']:.1f}x, "
            f"{factors['compiled'] / factors['python']:.0f}x slower, same run")
    time_reproduce([], ["--future-work"])


def walker_mjcf(biped) -> str:
    """The walker's 4-hinge chain (stance foot centre fixed, stance knee, hip, swing knee) as MJCF: the same
    masses, COMs and pitch inertias, the HAT a point mass at the hip, RK4 at 1 kHz, contacts off."""
    b = biped.body
    t, s, d = b.thigh, b.shank, b.foot_centre_below_knee

    def inertial(z: float, mass: float, inertia: float) -> str:
        small = max(inertia, 1e-9)
        return f'<inertial pos="0 0 {z:.9g}" mass="{mass:.9g}" diaginertia="{small:.9g} {small:.9g} {small:.9g}"/>'

    return f"""<mujoco model="kneewalker">
  <option timestep="0.001" integrator="RK4" gravity="0 0 -{biped.gravity:.9g}"><flag contact="disable"/></option>
  <worldbody>
    <body name="stance_shank">
      <joint name="ankle" type="hinge" axis="0 1 0"/>
      {inertial(d - s.com, s.mass, s.inertia)}
      <body name="stance_thigh" pos="0 0 {d:.9g}">
        <joint name="stance_knee" type="hinge" axis="0 1 0"/>
        {inertial(t.length - t.com, t.mass, t.inertia)}
        <body name="hat" pos="0 0 {t.length:.9g}">{inertial(0.0, b.hip_mass, 0.0)}</body>
        <body name="swing_thigh" pos="0 0 {t.length:.9g}">
          <joint name="hip" type="hinge" axis="0 1 0"/>
          {inertial(-t.com, t.mass, t.inertia)}
          <body name="swing_shank" pos="0 0 {-t.length:.9g}">
            <joint name="swing_knee" type="hinge" axis="0 1 0"/>
            {inertial(-s.com, s.mass, s.inertia)}
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>"""


def bench_peer() -> None:
    """MuJoCo's compiled rollout of the same 4-hinge body beside our compiled closed loop, in one run."""
    from kneewalker.planning import optimize_gait
    from kneewalker.study import make_controller
    from kneewalker.walker import Biped, Simulator

    try:
        import mujoco
        from mujoco import rollout
    except ImportError:
        row("MuJoCo rollout, same 4-hinge body", "not run", "MuJoCo is not installed: pip install \".[bench]\"")
        return
    biped = Biped.default()
    gait = optimize_gait(biped)
    model = mujoco.MjModel.from_xml_string(walker_mjcf(biped))
    data = mujoco.MjData(model)
    steps = int(round(4 * gait.step_time * 1000))  # the 4-step walk's control periods
    q, v = biped.to_relative(*gait.start_state())
    state = np.zeros((1, mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
    data.qpos[:], data.qvel[:] = q, v
    mujoco.mj_getState(model, data, state[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    rollout.rollout(model, data, state, nstep=steps)  # warm-up
    peer = statistics.median(_timed(lambda: rollout.rollout(model, data, state, nstep=steps)) for _ in range(7))
    row(f"MuJoCo {mujoco.__version__} rollout, 4 steps ({steps} periods), RK4 1 kHz", f"{peer * 1e3:.1f} ms",
        f"{4 * gait.step_time / peer:.0f}x real time; no controller, no rolling contact, no impacts")
    for kind in ("ctm", "smc", "qp"):
        sim = Simulator(biped, make_controller(kind, biped, gait))
        sim.run(1)
        theirs, ours = back_to_back(lambda: _timed(lambda: rollout.rollout(model, data, state, nstep=steps)),
                                    lambda sim=sim: sim.run(4).wall_time, 9)
        ratios = [a / b for a, b in zip(theirs, ours, strict=True)]
        row(f"compiled 4-step {kind.upper()} walk / MuJoCo's rollout, same run",
            f"{statistics.median(ratios):.2f}x faster",
            f"{statistics.median(ours) * 1e3:.1f} ms against {statistics.median(theirs) * 1e3:.1f} ms, median of 9 "
            f"pairs run back to back ({min(ratios):.2f}-{max(ratios):.2f}); ours with its controller, the rolling foot "
            "and 4 impacts (target >= 5x)")


def back_to_back(first: Callable[[], float], second: Callable[[], float], pairs: int
                 ) -> tuple[list[float], list[float]]:
    """``pairs`` runs of ``first`` then ``second``, one right after the other (each returns its own time or speed):
    a ratio of two figures from the same pair leaves out the host's drift over the seconds between two separate
    medians. Returns both lists, pair by pair."""
    runs = [(first(), second()) for _ in range(pairs)]
    return [a for a, _ in runs], [b for _, b in runs]


def stage_label(line: str) -> str:
    """The stage of a `reproduce` progress line ("[k/8] what ...")."""
    return line.split(" (")[0].split(" ...")[0].split(":")[0]


def _timed(fn: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


SECTIONS: dict[str, Callable[[], None]] = {"model": bench_model, "gait": bench_gait, "sim": bench_sim,
                                           "hzd": bench_hzd, "study": bench_study, "ensemble": bench_ensemble,
                                           "human": bench_human, "friction": bench_friction, "peer": bench_peer}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--only", default=",".join(SECTIONS), help="comma-separated sections")
    args = parser.parse_args()
    print(f"{'figure':<50} {'value':>14}  note")
    for name in args.only.split(","):
        print(f"[{name}]")
        SECTIONS[name]()


if __name__ == "__main__":
    main()
