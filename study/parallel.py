"""Running many scenarios: in this process, on local worker processes, or on a Dask cluster.

A job is a :class:`Job` (a picklable description of one scenario); a worker
rebuilds the walker and the gait once per process from a :class:`Payload`
(URDF path + gait dictionary) and returns the run's summary as a plain
dictionary, so results are identical wherever they were computed.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import sys
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from tqdm import tqdm

from kneewalker.study.records import PAPER_SMC_EPSILON, Outcome
from kneewalker.walker import validate
from kneewalker.walker.errors import BodyMismatchError, InvalidArgumentError, WalkerError
from kneewalker.walker.fingerprint import body_fingerprint
from kneewalker.walker.result import SimResult
from kneewalker.walker.settings import WalkSettings

#: Version of a sweep cell's meaning; part of every payload's fingerprint.
CELLS_FORMAT = 2


@dataclass(frozen=True)
class Payload:
    """What a worker needs to rebuild the study context: the walker URDF, the gait, and how runs are simulated
    and controlled (see :class:`kneewalker.study.StudyContext`).

    Attributes:
        urdf: the walker's URDF file.
        gait: the gait, as :meth:`kneewalker.planning.Gait.to_dict` writes it.
        body: the walker's body fingerprint (:func:`kneewalker.walker.fingerprint.body_fingerprint`), checked
            against the URDF where the context is rebuilt.
        walk: how every run is simulated (:class:`kneewalker.walker.WalkSettings`).
        smc_epsilon: rad/s, SMC's boundary layer (the paper's 0.5).

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> from kneewalker.study import Payload
        >>> from kneewalker.walker import WalkSettings
        >>> payload = Payload.of(biped, optimize_gait(biped), WalkSettings(friction=0.6))  # picklable, for workers
        >>> payload.walk.friction, payload.key == payload.fingerprint()["setup"], len(payload.key)  # its identity
        (0.6, True, 16)
    """

    urdf: str
    gait: dict
    body: str
    walk: WalkSettings = field(default_factory=WalkSettings)
    smc_epsilon: float = PAPER_SMC_EPSILON

    @classmethod
    def of(cls, biped, gait, walk: WalkSettings | None = None, smc_epsilon: float = PAPER_SMC_EPSILON) -> Payload:
        """The payload of a walker and a :class:`kneewalker.planning.Gait`."""
        return cls(str(biped.urdf_path), gait.to_dict(), body_fingerprint(biped), walk or WalkSettings(),
                   float(smc_epsilon))

    def fingerprint(self) -> dict[str, str]:
        """Everything a run's result depends on besides its own controller, limit, mass scale, steps and start.

        The gait's content, the walker's body, the controllers' settings, the simulator backend and clock, the
        control rate, the floor and the cells' format, each hashed; ``setup`` hashes them all (the payload's
        identity, :attr:`key`). The URDF's path is not part of it: a moved file is the same walker. Computed once
        per payload (a worker's every job asks for its key) and sent along with it.
        """
        return dict(self._fingerprint)

    @functools.cached_property
    def _fingerprint(self) -> dict[str, str]:
        """:meth:`fingerprint`, computed on first use (about 2 ms: the gait's content is hashed)."""
        from kneewalker.study.controllers import controller_settings

        def digest(obj: Any) -> str:
            return hashlib.sha256(json.dumps(obj, sort_keys=True).encode()).hexdigest()[:16]

        gait = {k: self.gait.get(k) for k in ("step_time", "step_length", "polynomial", "grid", "method", "cost")}
        settings = controller_settings()
        settings["smc"]["epsilon"] = self.smc_epsilon
        walk = self.walk
        parts = {"gait": digest(gait), "urdf": self.body[:16], "controllers": digest(settings),
                 "backend": walk.backend, "clock": walk.clock, "control rate": str(walk.control_rate),
                 "format": str(CELLS_FORMAT)}
        if walk.friction is not None:  # the floor (absent: the rolling foot, as the cells of older maps)
            parts["friction"] = f"{walk.friction!r}/{walk.kinetic_friction!r}"
        if walk.substeps != 1:
            parts["substeps"] = str(walk.substeps)
        return {**parts, "setup": digest(parts)}

    @property
    def key(self) -> str:
        """The payload's identity: :meth:`fingerprint`'s ``setup``."""
        return self._fingerprint["setup"]


@dataclass(frozen=True)
class Job:
    """One scenario: controller, ankle limit (None = unlimited), plant mass scale, steps, optional start state.

    Example:
        >>> from kneewalker.study.parallel import Job
        >>> job = Job("smc", ankle_limit=30.0, mass_scale=1.1, steps=4)  # N m; the plant 10% heavier
        >>> job.key  # how a sweep's file names its cell
        'smc|30.0|1.1|4'
    """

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


@dataclass(frozen=True)
class Workers:
    """Where a study's independent tasks run.

    Attributes:
        processes: local worker processes (None: one per core; 1 runs in this process).
        scheduler: address of a Dask distributed scheduler (then ``processes`` and ``pool`` are ignored).
        pool: an executor to use, left running (a :func:`worker_pool` shared between stages).

    Raises:
        InvalidArgumentError: ``processes`` outside 1 to :data:`kneewalker.walker.validate.MAX_WORKERS`.

    Example:
        >>> from kneewalker.study.parallel import Workers
        >>> Workers(processes=1).map(round, [{"number": 2.567, "ndigits": 1}, {"number": 3.14159, "ndigits": 2}])
        [2.6, 3.14]
    """

    processes: int | None = None
    scheduler: str | None = None
    pool: Executor | None = None

    def __post_init__(self) -> None:
        if self.processes is not None:
            validate.int_in("workers", self.processes, 1, validate.MAX_WORKERS)

    def map(self, function: Callable[..., Any], calls: list[dict[str, Any]],
            progress: Callable[[int, int], None] | None = None) -> list[Any]:
        """:func:`map_tasks` on these workers."""
        return map_tasks(function, calls, workers=self.processes, scheduler=self.scheduler, pool=self.pool,
                         progress=progress)


_CONTEXTS: dict[str, Any] = {}


def context_for(payload: Payload):
    """The study context of a payload, built once per process (per :attr:`Payload.key`).

    Raises:
        BodyMismatchError: the URDF file no longer holds the payload's body.
    """
    from kneewalker.planning import Gait
    from kneewalker.study.scenarios import StudyContext
    from kneewalker.walker.biped import Biped

    key = payload.key
    if key not in _CONTEXTS:
        biped = Biped.from_urdf(payload.urdf)
        if body_fingerprint(biped) != payload.body:
            raise BodyMismatchError(f"{payload.urdf} is not the body its payload was made for (it changed since): "
                                    "make the payload again")
        _CONTEXTS[key] = StudyContext(biped, Gait.from_dict(payload.gait), payload.walk, payload.smc_epsilon)
    return _CONTEXTS[key]


@dataclass(frozen=True)
class JobOutcome:
    """What a job returns: the walk's :class:`kneewalker.study.records.Outcome`, and the walk itself
    (:meth:`kneewalker.walker.SimResult.to_dict`, for figures) when the job keeps its series."""

    summary: Outcome
    series: dict[str, Any] | None = None

    def walk(self) -> SimResult | None:
        """The walk, when the job kept it."""
        return None if self.series is None else SimResult.from_dict(self.series)


def run_job(job: Job, payload: Payload) -> JobOutcome:
    """Run one job in this process (never raises for a fall)."""
    from kneewalker.study.scenarios import run_scenario

    ctx = context_for(payload)
    result = run_scenario(ctx, job.controller, steps=job.steps, ankle_limit=job.ankle_limit,
                          mass_scale=job.mass_scale, q0=None if job.q0 is None else np.array(job.q0),
                          v0=None if job.v0 is None else np.array(job.v0))
    return JobOutcome(Outcome.of(result), result.to_dict() if job.keep_series else None)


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
    tasks = [{"function": function, "payload": payload, "kwargs": kw} for kw in calls]
    return map_tasks(call_with_context, tasks, workers=workers, pool=pool)


def map_tasks(function: Callable[..., Any], calls: list[dict[str, Any]], *, workers: int | None = None,
              scheduler: str | None = None, pool: Executor | None = None,
              progress: Callable[[int, int], None] | None = None) -> list[Any]:
    """``function(**kwargs)`` for each kwargs in ``calls`` (a picklable module-level function); results in order.

    Args:
        workers: local worker processes (default: one per core; 1 runs in this process).
        scheduler: address of a Dask distributed scheduler (then ``workers`` and ``pool`` are ignored).
        pool: an executor to use (left running) instead of new local processes.
        progress: called with (done, total) as calls finish.
    """
    out: list[Any] = [None] * len(calls)
    for i, result in _completions(function, calls, {}, workers, scheduler, pool, progress):
        out[i] = result
    return out


def _completions(function: Callable[..., Any], calls: list[dict[str, Any]], shared: dict[str, Any],
                 workers: int | None, scheduler: str | None, pool: Executor | None,
                 progress: Callable[[int, int], None] | None) -> Iterator[tuple[int, Any]]:
    """(index, ``function(**calls[index], **shared)``) as each call finishes: the one dispatch of the module, on
    a Dask cluster (``shared`` sent to every worker once), a given pool, this process (one worker or one call),
    or new local processes. ``progress(done, total)`` after each."""
    total = len(calls)
    workers = workers or os.cpu_count() or 1
    if scheduler is not None:
        client, dask_completed = dask_client(scheduler)
        try:
            remote = {name: client.scatter(value, broadcast=True) for name, value in shared.items()}
            futures = {client.submit(function, pure=False, **kw, **remote): i for i, kw in enumerate(calls)}
            for done, future in enumerate(dask_completed(futures), 1):
                result = future.result()
                if progress:
                    progress(done, total)
                yield futures[future], result
        finally:
            client.close()
    elif pool is not None:
        yield from _pooled(pool, function, calls, shared, progress)
    elif workers <= 1 or total <= 1:
        for i, kw in enumerate(calls):
            result = function(**kw, **shared)
            if progress:
                progress(i + 1, total)
            yield i, result
    else:
        with ProcessPoolExecutor(max_workers=min(workers, total), initializer=_single_threaded_worker) as own:
            yield from _pooled(own, function, calls, shared, progress)


def _pooled(pool: Executor, function: Callable[..., Any], calls: list[dict[str, Any]], shared: dict[str, Any],
            progress: Callable[[int, int], None] | None) -> Iterator[tuple[int, Any]]:
    futures = {pool.submit(function, **kw, **shared): i for i, kw in enumerate(calls)}
    try:
        for done, future in enumerate(as_completed(futures), 1):
            result = future.result()
            if progress:
                progress(done, len(calls))
            yield futures[future], result
    except BaseException:  # a failed call, or the consumer stopped: the queued calls are not run
        for future in futures:
            future.cancel()
        raise


def dask_client(scheduler: str):
    """A Dask client of ``scheduler`` and Dask's ``as_completed``, or a one-line error."""
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError as exc:  # the 'distributed' extra
        raise InvalidArgumentError("--scheduler needs Dask: pip install 'kneewalker[distributed]'") from exc
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:  # unreachable, or not an address at all
        raise WalkerError(f"cannot reach the Dask scheduler at {scheduler!r} ({str(exc).splitlines()[0]})") from exc
    return client, dask_completed


def _single_threaded_worker() -> None:
    # Each worker is one core's worth of work: keep BLAS from oversubscribing.
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def run_jobs(jobs: Iterable[Job], payload: Payload, *, workers: int | None = None, scheduler: str | None = None,
             progress: Callable[[int, int], None] | None = None, pool: Executor | None = None
             ) -> Iterator[tuple[Job, JobOutcome]]:
    """Run jobs and yield (job, outcome) as each finishes (in completion order).

    Args:
        jobs: the scenarios.
        payload: walker URDF and gait.
        workers: local worker processes (default: one per core; 1 runs in this process).
        scheduler: address of a Dask distributed scheduler (then ``workers`` is ignored).
        progress: called with (done, total) after each job.
        pool: an executor to use (left running) instead of new local processes.

    Example:
        >>> from kneewalker.planning import optimize_gait
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> from kneewalker.study import Job, Payload
        >>> jobs = [Job("ctm", None, 1.0, 1), Job("smc", None, 1.0, 1)]
        >>> done = dict(run_jobs(jobs, Payload.of(biped, optimize_gait(biped)), workers=1))  # in this process
        >>> [done[job].summary.steps_completed for job in jobs]
        [1, 1]
    """
    jobs = list(jobs)
    for i, outcome in _completions(run_job, [{"job": job} for job in jobs], {"payload": payload}, workers, scheduler,
                                   pool, progress):
        yield jobs[i], outcome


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
