"""Robustness maps: steps walked over a grid of controllers x ankle limits x plant mass scales.

Finished cells are appended to ``DIR/cells.jsonl`` as they complete, so an
interrupted sweep keeps them and a rerun with the same grid only computes
the rest. At the end the table is written as ``DIR/sweep.csv`` and
``DIR/sweep.json`` and one heatmap per controller as ``DIR/heatmap_<c>.png``.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from kneewalker.study.controllers import controller_entry, controller_names, passive_ankle_constraints
from kneewalker.study.parallel import Job, Payload, Workers, run_jobs
from kneewalker.study.records import Outcome
from kneewalker.walker import validate
from kneewalker.walker.errors import DataFileError, InvalidArgumentError
from kneewalker.walker.files import read_capped, write_text_atomic

CELLS_FILE = "cells.jsonl"


SETUP_FILE = "sweep-setup.json"


def parse_range(text: str, name: str, limit: int = validate.MAX_CELLS, allow_zero: bool = False) -> list[float]:
    """``START:STOP:STEP`` (STOP included) or a comma list or one number -> finite positive values (or
    non-negative ones with ``allow_zero``).

    Raises:
        InvalidArgumentError: naming the option ``name`` and the text given; also when the range would
            hold more than ``limit`` values (checked before any list is built).

    Example:
        >>> parse_range("20:30:5", "--ankle-limits"), parse_range("0.9,1.1", "--mass-scales")
        ([20.0, 25.0, 30.0], [0.9, 1.1])
        >>> parse_range("30:20:5", "--ankle-limits")
        Traceback (most recent call last):
        ...
        kneewalker.walker.errors.InvalidArgumentError: --ankle-limits ...
    """
    usage = (f"{name} must be START:STOP:STEP or a comma list of {'non-negative' if allow_zero else 'positive'} "
             f"numbers, got {text!r}")
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            start, stop, step = parts
            if not all(math.isfinite(x) for x in parts) or step == 0 or (stop - start) * step < 0:
                raise ValueError
            count = math.floor((stop - start) / step + 1e-9) + 1
            if count > limit:
                raise InvalidArgumentError(f"{name} {text!r} holds {count:.3g} values, more than the {limit} allowed")
            values = [round(start + k * step, 10) for k in range(int(count))]
        else:
            values = [float(p) for p in text.split(",")]  # an empty element is an error, not skipped
            if len(values) > limit:
                raise InvalidArgumentError(f"{name} holds {len(values)} values, more than the {limit} allowed")
    except InvalidArgumentError:
        raise
    except ValueError as exc:
        raise InvalidArgumentError(usage) from exc
    if not values or not all(math.isfinite(x) and (x >= 0 if allow_zero else x > 0) for x in values):
        raise InvalidArgumentError(usage)
    return values


@dataclass
class SweepResult:
    """The robustness map.

    Attributes:
        controllers, ankle_limits, mass_scales: the grid axes.
        steps: steps asked per cell.
        rows: one dict per cell (controller, ankle_limit, mass_scale, steps_completed, failure, max error...).
        computed: cells computed by this call (the rest were read from an earlier, interrupted run).
        out_dir: where the files are.
        compute_seconds: wall time spent computing cells (workers' start-up included, output files not).

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> import tempfile
        >>> from kneewalker.study import Payload, SweepGrid, Workers, sweep
        >>> grid = SweepGrid(["smc"], ankle_limits=[60.0], mass_scales=[0.9, 1.1], steps=1)
        >>> payload = Payload.of(biped, optimize_gait(biped))
        >>> result = sweep(payload, grid, out_dir=tempfile.mkdtemp(), workers=Workers(1))
        >>> isinstance(result, SweepResult), result.computed, result.grid("smc").shape  # 2 plants x 1 limit
        (True, 2, (2, 1))
    """

    controllers: list[str]
    ankle_limits: list[float]
    mass_scales: list[float]
    steps: int
    rows: list[dict[str, Any]]
    computed: int
    out_dir: Path
    compute_seconds: float = 0.0

    def grid(self, controller: str) -> np.ndarray:
        """Steps walked, rows = mass scales, columns = ankle limits."""
        out = np.full((len(self.mass_scales), len(self.ankle_limits)), np.nan)
        for row in self.rows:
            if row["controller"] == controller:
                i = self.mass_scales.index(row["mass_scale"])
                j = self.ankle_limits.index(row["ankle_limit"])
                out[i, j] = row["steps_completed"]
        return out

    def table(self) -> list[tuple]:
        """Comparable rows (controller, ankle limit, mass scale, steps, failure)."""
        return sorted((r["controller"], r["ankle_limit"], r["mass_scale"], r["steps_completed"], r["failure"])
                      for r in self.rows)


def _row(job: Job, outcome: Outcome) -> dict[str, Any]:
    return {"controller": job.controller, "ankle_limit": job.ankle_limit, "mass_scale": job.mass_scale,
            "steps": job.steps, "steps_completed": outcome.steps_completed, "failure": outcome.failure,
            "max_abs_error": outcome.max_error, "max_ankle_torque": outcome.max_abs_torque[0],
            "simulated_time": outcome.simulated_time, "wall_time": outcome.wall_time}


def _read_cells(path: Path, setup: str) -> dict[str, dict[str, Any]]:
    """The finished cells of ``path``; refuses cells computed with another setup."""
    done: dict[str, dict[str, Any]] = {}
    if not path.exists():
        return done
    lines = read_capped(path, "sweep cells").splitlines()
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            entry = json.loads(line)
            key, row, theirs = entry["key"], entry["row"], entry.get("setup")
            if not isinstance(key, str) or not isinstance(row, dict):
                raise TypeError("a cell is a key and a row")
            if theirs != setup:
                raise DataFileError(f"{path}: line {number} was computed with another setup (gait, walker, "
                                    "controllers, backend or format): pass --fresh to recompute, or choose another "
                                    "output folder")
            done[key] = row
        except (json.JSONDecodeError, KeyError, TypeError, RecursionError) as exc:
            if number == len(lines):
                # A last line cut short by an interruption: drop it (the cell is recomputed).
                write_text_atomic(path, "".join(x + "\n" for x in lines[:-1]))
                break
            raise DataFileError(f"{path}: line {number} is not a sweep cell ({exc})") from exc
    return done


@dataclass(frozen=True)
class SweepGrid:
    """The cells of a robustness map: every controller x ankle limit x plant mass scale, each walked ``steps``.

    Attributes:
        controllers: registered controllers' names (:func:`kneewalker.study.controllers.controller_names`).
        ankle_limits: N m, the ankle's torque bound (the other joints unlimited).
        mass_scales: the plants' masses and inertias relative to the controller's model.
        steps: steps per cell.

    Example:
        >>> len(SweepGrid(["ctm", "smc"], [20.0, 30.0, 40.0], [0.9, 1.0, 1.1], 20).jobs())  # 2 x 3 x 3 cells
        18
    """

    controllers: Sequence[str]
    ankle_limits: Sequence[float]
    mass_scales: Sequence[float]
    steps: int

    def validated(self, payload: Payload) -> SweepGrid:
        """The grid with its numbers as floats and ints, checked for ``payload``'s gait before any work.

        Raises:
            InvalidArgumentError: an unknown or missing controller, an empty axis or a non-positive value, more
                cells than :data:`kneewalker.walker.validate.MAX_CELLS`, steps out of range, or a passive-ankle
                controller for a gait without virtual constraints.
        """
        if not self.controllers:
            raise InvalidArgumentError(f"controllers must name at least one of {', '.join(controller_names())}")
        for c in self.controllers:
            if c not in controller_names():
                raise InvalidArgumentError(f"controllers must be among {', '.join(controller_names())}; got {c!r}")
        if any(controller_entry(c).passive_ankle for c in self.controllers):
            from kneewalker.planning import Gait

            passive_ankle_constraints(Gait.from_dict(payload.gait))
        if not self.ankle_limits or not self.mass_scales or any(not (math.isfinite(x) and x > 0)
                                                                for x in (*self.ankle_limits, *self.mass_scales)):
            raise InvalidArgumentError("ankle limits and mass scales must be non-empty lists of positive numbers")
        cells = len(self.controllers) * len(self.ankle_limits) * len(self.mass_scales)
        if cells > validate.MAX_CELLS:
            raise InvalidArgumentError(f"the map has {cells} cells, more than the {validate.MAX_CELLS} allowed")
        steps = validate.int_in("steps", self.steps, 1, validate.MAX_STEPS)
        return SweepGrid(list(self.controllers), [float(a) for a in self.ankle_limits],
                         [float(m) for m in self.mass_scales], int(steps))

    def jobs(self) -> list[Job]:
        """One :class:`kneewalker.study.parallel.Job` per cell, controllers outermost, ankle limits innermost."""
        return [Job(c, float(a), float(m), int(self.steps))
                for c in self.controllers for m in self.mass_scales for a in self.ankle_limits]


def sweep(payload: Payload, grid: SweepGrid, *, out_dir: str | Path, workers: Workers | None = None,
          progress: Callable[[int, int], None] | None = None, max_new_cells: int | None = None,
          fresh: bool = False) -> SweepResult:
    """Compute (or finish) a robustness map and write its files.

    Args:
        payload: walker URDF and gait.
        grid: the cells (:class:`SweepGrid`).
        out_dir: output folder (created; an earlier run's cells there are reused).
        workers: where the cells run (:class:`kneewalker.study.parallel.Workers`; default one process per core).
        progress: callback (done, total).
        max_new_cells: stop after computing this many new cells (for staged runs); None = all.
        fresh: discard the cells an earlier run left in ``out_dir`` (needed when its setup differs).

    Raises:
        InvalidArgumentError: a bad grid (before any work).
        DataFileError: ``out_dir`` holds cells of another setup (and ``fresh`` is False), or unreadable cells.

    Example:
        >>> import tempfile
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.study import Payload, SweepGrid, Workers
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> payload = Payload.of(biped, optimize_gait(biped))
        >>> grid = SweepGrid(["ctm"], ankle_limits=[1.0, 60.0], mass_scales=[1.0], steps=1)  # N m; one step
        >>> result = sweep(payload, grid, out_dir=tempfile.mkdtemp(), workers=Workers(1))
        >>> result.grid("ctm").tolist()  # steps walked: rows mass scales, columns ankle limits
        [[0.0, 1.0]]
    """
    grid = grid.validated(payload)
    workers = workers or Workers()
    fingerprint = payload.fingerprint()
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror or str(exc), str(out)) from exc
    cells_path = out / CELLS_FILE
    if fresh:
        cells_path.unlink(missing_ok=True)
    done = _read_cells(cells_path, fingerprint["setup"])
    write_text_atomic(out / SETUP_FILE, json.dumps(fingerprint, indent=1))
    jobs = grid.jobs()
    todo = [j for j in jobs if j.key not in done]
    if max_new_cells is not None:
        todo = todo[:max_new_cells]
    computed = 0
    started = synced = time.monotonic()
    with open(cells_path, "a") as fh:
        for job, outcome in run_jobs(todo, payload, workers=workers.processes, scheduler=workers.scheduler,
                                     progress=progress, pool=workers.pool):
            row = _row(job, outcome.summary)
            fh.write(json.dumps({"key": job.key, "setup": fingerprint["setup"], "row": row}) + "\n")
            fh.flush()  # in the OS's hands: a killed sweep keeps every finished cell
            if time.monotonic() - synced > 1.0:  # on disk at least once a second, for a crash of the machine
                os.fsync(fh.fileno())
                synced = time.monotonic()
            done[job.key] = row
            computed += 1
        os.fsync(fh.fileno())
    compute_seconds = time.monotonic() - started
    rows = [done[j.key] for j in jobs if j.key in done]
    result = SweepResult(list(grid.controllers), list(grid.ankle_limits), list(grid.mass_scales), grid.steps, rows,
                         computed, out, compute_seconds)
    if len(rows) == len(jobs):
        write_outputs(result)
    return result


def write_outputs(result: SweepResult) -> list[Path]:
    """sweep.csv, sweep.json and one heatmap PNG per controller."""
    from kneewalker.viz.plots import plot_heatmap

    out = result.out_dir
    buf = io.StringIO()
    fields = list(result.rows[0].keys())
    writer = csv.DictWriter(buf, fieldnames=fields)
    writer.writeheader()
    for row in sorted(result.rows, key=lambda r: (r["controller"], r["mass_scale"], r["ankle_limit"])):
        writer.writerow(row)
    meta = {k: v for k, v in asdict(result).items() if k not in ("out_dir", "compute_seconds")}
    paths = [write_text_atomic(out / "sweep.csv", buf.getvalue()),
             write_text_atomic(out / "sweep.json", json.dumps(meta, indent=1))]
    for c in result.controllers:
        paths.append(plot_heatmap(result.grid(c), result.ankle_limits, result.mass_scales, out / f"heatmap_{c}.png",
                                  x_label="ankle torque limit (N m)", y_label="plant mass scale",
                                  title=f"{c.upper()}: steps walked (of {result.steps})"))
    return paths
