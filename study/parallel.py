"""Running many scenarios: in this process, on local worker processes, or on a Dask cluster.

A job is a :class:`Job` (a picklable description of one scenario); a worker
rebuilds the walker and the gait once per process from a :class:`Payload`
(URDF path + gait dictionary) and returns the run's summary as a plain
dictionary, so results are identical wherever they were computed.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from tqdm import tqdm

from kneewalker.study.records import Outcome
from kneewalker.walker.errors import InvalidArgumentError, WalkerError


@dataclass(frozen=True)
class Payload:
    """What a worker needs to rebuild the study context: the walker URDF, the gait and the simulator backend."""

    urdf: str
    gait: dict
    backend: str = "auto"
    clock: str = "event"

    @classmethod
    def of(cls, biped, gait, backend: str = "auto", clock: str = "event") -> Payload:
        """The payload of a walker and a :class:`kneewalker.planning.Gait`."""
        return cls(str(biped.urdf_path), gait.to_dict(), backend, clock)

    @property
    def key(self) -> str:
        """Fingerprint of the payload (URDF path + gait content + backend)."""
        blob = json.dumps(self.gait["polynomial"]["coefficients"]) + self.urdf + self.backend + self.clock
        return hashlib.sha1(blob.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Job:
    """One scenario: controller, ankle limit (None = unlimited), plant mass scale, steps, optional start state."""

    controller: str
    ankle_limit: float | None
    mass_scale: float
    steps: int
    q0: tuple[float, ...] | None = None
    v0: tuple[float, ...] | None = None
    keep_series: bool = False

    @property
    def key(self) -> str:
        """A stable text key (for resuming)."""
        limit = "none" if self.ankle_limit is None else repr(float(self.ankle_limit))
        return f"{self.controller}|{limit}|{float(self.mass_scale)!r}|{self.steps}"


_CONTEXTS: dict[str, Any] = {}


def context_for(payload: Payload):
    """The study context of a payload, built once per process."""
    from kneewalker.planning import Gait
    from kneewalker.study.scenarios import StudyContext
    from kneewalker.walker.biped import Biped

    key = payload.key
    if key not in _CONTEXTS:
        _CONTEXTS[key] = StudyContext(Biped.from_urdf(payload.urdf), Gait.from_dict(payload.gait), payload.backend,
                                      payload.clock)
    return _CONTEXTS[key]


def run_job(job: Job, payload: Payload) -> dict[str, Any]:
    """Run one job in this process (never raises for a fall).

    Returns ``{"job": asdict(job), "summary": Outcome}``, plus ``"result"`` (the
    run's dictionary) when the job keeps its series.
    """
    from kneewalker.study.scenarios import run_scenario

    ctx = context_for(payload)
    result = run_scenario(ctx, job.controller, steps=job.steps, ankle_limit=job.ankle_limit,
                          mass_scale=job.mass_scale, q0=None if job.q0 is None else np.array(job.q0),
                          v0=None if job.v0 is None else np.array(job.v0))
    outcome: dict[str, Any] = {"job": asdict(job), "summary": Outcome.of(result)}
    if job.keep_series:
        outcome["result"] = result.to_dict()
    return outcome


def call_with_context(function: Callable[..., Any], payload: Payload, kwargs: dict[str, Any]) -> Any:
    """``function(context, **kwargs)`` in this process (a picklable task for worker pools)."""
    return function(context_for(payload), **kwargs)


def worker_pool(workers: int | None = None) -> ProcessPoolExecutor | None:
    """Local worker processes to share between stages (None for one worker: run in this process).

    Use as a context manager: ``with worker_pool(n) as pool: run_jobs(..., pool=pool)``; each worker
    builds its study context (and loads its compiled closed loops) once, not once per stage.
    """
    workers = workers or os.cpu_count() or 1
    return ProcessPoolExecutor(max_workers=workers, initializer=_single_threaded_worker) if workers > 1 else None


def run_calls(function: Callable[..., Any], calls: list[dict[str, Any]], payload: Payload, *,
              workers: int | None = None, pool: Executor | None = None) -> list[Any]:
    """``function(context, **kwargs)`` for each kwargs in ``calls``, on local processes; results in order.

    Args:
        pool: an executor to use (left running); otherwise one is made for ``workers`` processes.
    """
    if pool is not None:
        return list(pool.map(call_with_context, [function] * len(calls), [payload] * len(calls), calls))
    workers = workers or os.cpu_count() or 1
    if workers <= 1 or len(calls) <= 1:
        return [call_with_context(function, payload, kw) for kw in calls]
    with ProcessPoolExecutor(max_workers=min(workers, len(calls)), initializer=_single_threaded_worker) as own:
        return list(own.map(call_with_context, [function] * len(calls), [payload] * len(calls), calls))


def _single_threaded_worker() -> None:
    # Each worker is one core's worth of work: keep BLAS from oversubscribing.
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def run_jobs(jobs: Iterable[Job], payload: Payload, *, workers: int | None = None, scheduler: str | None = None,
             progress: Callable[[int, int], None] | None = None, pool: Executor | None = None
             ) -> Iterator[tuple[Job, dict[str, Any]]]:
    """Run jobs and yield (job, outcome) as each finishes (in completion order).

    Args:
        jobs: the scenarios.
        payload: walker URDF and gait.
        workers: local worker processes (default: one per core; 1 runs in this process).
        scheduler: address of a Dask distributed scheduler (then ``workers`` is ignored).
        progress: called with (done, total) after each job.
        pool: an executor to use (left running) instead of new local processes.
    """
    jobs = list(jobs)
    total = len(jobs)
    done = 0
    if scheduler is not None:
        try:
            from distributed import Client
            from distributed import as_completed as dask_completed
        except ImportError as exc:  # the 'distributed' extra
            raise InvalidArgumentError("--scheduler needs Dask: pip install 'kneewalker[distributed]'") from exc
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError, TypeError) as exc:  # unreachable, or not an address at all
            raise WalkerError(f"cannot reach the Dask scheduler at {scheduler!r} ({str(exc).splitlines()[0]})") \
                from exc
        try:
            remote = client.scatter(payload, broadcast=True)
            futures = {client.submit(run_job, job, remote, pure=False): job for job in jobs}
            for future in dask_completed(futures):
                done += 1
                if progress:
                    progress(done, total)
                yield futures[future], future.result()
        finally:
            client.close()
        return
    if pool is not None:
        yield from _completed(pool, jobs, payload, progress)
        return
    workers = workers or os.cpu_count() or 1
    if workers <= 1 or total <= 1:
        for job in jobs:
            outcome = run_job(job, payload)
            done += 1
            if progress:
                progress(done, total)
            yield job, outcome
        return
    with ProcessPoolExecutor(max_workers=workers, initializer=_single_threaded_worker) as own:
        yield from _completed(own, jobs, payload, progress)


def _completed(pool: Executor, jobs: list[Job], payload: Payload, progress: Callable[[int, int], None] | None
               ) -> Iterator[tuple[Job, dict[str, Any]]]:
    futures = {pool.submit(run_job, job, payload): job for job in jobs}
    try:
        for done, future in enumerate(as_completed(futures), 1):
            if progress:
                progress(done, len(jobs))
            yield futures[future], future.result()
    except BaseException:
        for future in futures:
            future.cancel()
        raise


class ProgressBar:
    """A ``progress(done, total)`` callback drawing a tqdm bar on stderr."""

    def __init__(self, label: str):
        self.label = label
        self._bar: tqdm | None = None

    def __call__(self, done: int, total: int) -> None:
        if self._bar is None:
            tty = sys.stderr.isatty()  # a log file gets a line every few seconds, not a redraw per run
            self._bar = tqdm(total=total, desc=self.label, unit="run", file=sys.stderr, dynamic_ncols=True,
                             mininterval=0.5 if tty else 5.0)
        self._bar.update(done - self._bar.n)
        if done >= total:
            self._bar.close()
