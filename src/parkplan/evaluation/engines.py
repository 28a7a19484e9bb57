"""Engines: where chunks of trials run, in processes on this machine or on a Dask cluster.

An engine takes an iterable of *chunks* (lists of picklable items) and a module-level function,
runs ``fn(item)`` for every item of a chunk in one task (:func:`run_chunk`), and yields every
chunk's :class:`ChunkOutcome` as it completes. Both ``parkplan bench`` and ``parkplan batch`` run
through :func:`open_engine`, so one code path serves both.

* :class:`LocalEngine` (``engine="local"``, the default): a ``ProcessPoolExecutor`` of ``workers``
  processes (all cores unless given), or this process alone with ``workers=1``. Worker processes
  ignore SIGINT, so Ctrl-C reaches the driver only, which stops cleanly. A worker that dies (a
  segfault, the out-of-memory killer) breaks the whole pool: the engine starts a new pool and runs
  the chunks that were in flight again, up to ``retries`` times each; a chunk still unfinished
  after that is yielded with the exception, and its items become error rows, never lost ones.
* :class:`DaskEngine` (``engine="dask"``): a ``dask.distributed`` ``Client`` of the scheduler at
  ``scheduler`` (``dask scheduler`` + ``dask worker`` processes, or any deployment), or without an
  address of a ``LocalCluster`` of ``workers`` single-threaded worker processes. The scheduler
  reruns the tasks of a worker that dies elsewhere (Dask's ``allowed-failures``, 3 by default,
  before it gives the task up as ``KilledWorker``, which is then yielded like a local failure).
  Dask is imported only here and only when asked for; without it the engine is an
  :class:`EngineError` that says how to install it. The ``LocalCluster``'s workers run without
  Dask's statistical profiler, whose history grows for an hour (start workers of your own with
  ``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False`` for the same).

The driver keeps at most a few chunks per worker in flight (:attr:`EngineSettings.window`), so
its memory does not grow with the batch and an interruption loses little. Chunks are
:func:`chunk_size` items (32 at most, at least 8 chunks per worker), so a task lasts long against
the scheduling overhead of one task (about a millisecond locally) yet the last chunks still spread
over the workers.

Compiling the numba kernels once per worker: the kernels are compiled with ``cache=True``, so
their on-disk cache (in the installed package) is shared by every process of a machine and
compiled once per installation; each worker process then loads them once, through the warm-up
the item function runs before its first item of each kind (``parkplan.evaluation.bench``), not
in any trial's time.
"""

from __future__ import annotations

import contextlib
import math
import os
import platform
import resource
import signal
import socket
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from itertools import islice
from typing import Any

from parkplan.checks import integer, one_of, optional, positive, setting, validate

#: Chunk sizes :func:`chunk_size` chooses from: at most this many items per task.
MAX_CHUNK = 32
#: ... and at least this many chunks per worker (so the last chunks still spread over the workers).
CHUNKS_PER_WORKER = 8


class EngineError(RuntimeError):
    """An engine cannot start or lost its cluster; the message says why, in one line."""


def _address(value: Any) -> str | None:
    ok = isinstance(value, str) and value.strip() != ""
    return None if ok else "must be a scheduler address such as tcp://host:8786"


@dataclass(frozen=True)
class EngineSettings:
    """Where and how the trials run.

    Attributes
    ----------
    engine : {"local", "dask"}
        Processes on this machine, or a Dask cluster.
    workers : int, optional
        Local: worker processes (``None``: every core; 1 runs in this process). Dask without a
        scheduler: the ``LocalCluster``'s worker processes (``None``: every core). Ignored with a
        scheduler (the cluster has its own workers).
    scheduler : str, optional
        Address of a running ``dask.distributed`` scheduler (``tcp://host:8786``); engine dask only.
    chunk_size : int, optional
        Items per task; ``None`` chooses (:func:`chunk_size`).
    connect_timeout_s : float
        Seconds to reach the scheduler (and for a first worker to join) before giving up.
    retries : int
        Local engine: how many times a chunk in flight when a worker process died runs again.
    """

    engine: str = setting("local", one_of("local", "dask"))
    workers: int | None = setting(None, optional(integer(1)))
    scheduler: str | None = setting(None, optional(_address))
    chunk_size: int | None = setting(None, optional(integer(1)))
    connect_timeout_s: float = setting(10.0, positive)
    retries: int = setting(2, integer(0))

    def __post_init__(self) -> None:
        validate(self)
        if self.scheduler is not None and self.engine != "dask":
            raise ValueError(f"scheduler: needs engine dask, got engine {self.engine!r}")

    @property
    def n_workers(self) -> int:
        """The worker processes asked for (every core unless given)."""
        return int(self.workers or os.cpu_count() or 1)


@dataclass(frozen=True)
class ChunkOutcome:
    """One finished task: the results of its items, where and when it ran.

    Attributes
    ----------
    index : int
        The chunk's position in the input.
    results : list
        ``fn(item)`` for every item, in order.
    worker : str
        ``host:pid`` of the process that ran it.
    started, finished : float
        Wall-clock times (``time.time()``) of the task's start and end, in that process.
    peak_rss_bytes : int
        That process's peak resident memory so far.
    cpu_s : float
        CPU time the task got [s] (below ``finished - started`` when other processes share the cores).
    """

    index: int
    results: list
    worker: str
    started: float
    finished: float
    peak_rss_bytes: int
    cpu_s: float = 0.0

    @property
    def seconds(self) -> float:
        return self.finished - self.started


#: What an engine yields per chunk: its index, its items, and the outcome or the exception that lost it.
Done = tuple[int, Sequence, "ChunkOutcome | BaseException"]


def peak_rss_bytes() -> int:
    """This process's peak resident set size [bytes] (0 where the platform does not say)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(peak if platform.system() == "Darwin" else peak * 1024)  # macOS: bytes; Linux: KiB


def run_chunk(fn: Callable[[Any], Any], index: int, items: Sequence) -> ChunkOutcome:
    """Run ``fn`` on every item of one chunk (the body of every task of every engine)."""
    started, cpu = time.time(), time.process_time()
    results = [fn(item) for item in items]
    return ChunkOutcome(index, results, f"{socket.gethostname()}:{os.getpid()}", started, time.time(),
                        peak_rss_bytes(), time.process_time() - cpu)  # fmt: skip


def chunk_size(n_items: int, workers: int, given: int | None = None) -> int:
    """Items per task: ``given``, or ``ceil(n / (8 workers))`` clipped to [1, 32].

    >>> chunk_size(10_000, 2), chunk_size(100, 2), chunk_size(3, 4), chunk_size(100, 2, given=5)
    (32, 7, 1, 5)
    """
    if given is not None:
        return given
    return max(1, min(MAX_CHUNK, math.ceil(n_items / (CHUNKS_PER_WORKER * max(workers, 1)))))


def chunked(items: Iterable, size: int) -> Iterator[list]:
    """Consecutive lists of ``size`` items (the last one shorter).

    >>> list(chunked(range(5), 2))
    [[0, 1], [2, 3], [4]]
    """
    it = iter(items)
    while chunk := list(islice(it, size)):
        yield chunk


class Engine:
    """Runs chunks and yields :data:`Done` triples as they complete (see the module docstring)."""

    #: Worker processes (or threads of a Dask cluster) the tasks spread over.
    workers: int = 1

    def map(self, fn: Callable[[Any], Any], chunks: Iterable[Sequence]) -> Iterator[Done]:
        raise NotImplementedError

    def close(self) -> None:
        """Stop the workers this engine started (idempotent)."""

    def abort(self) -> None:
        """Stop at once, dropping the tasks in flight (after Ctrl-C or an error in the driver)."""
        self.close()

    @property
    def description(self) -> str:
        return f"{type(self).__name__} ({self.workers} workers)"

    @property
    def window(self) -> int:
        """Chunks kept in flight: two per worker and two more, so no worker waits for the driver."""
        return 2 * self.workers + 2

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, kind: type | None, *exc: object) -> None:
        if kind is None:
            self.close()
        else:
            self.abort()


def _ignore_sigint() -> None:
    """Worker processes leave Ctrl-C to the driver, which stops the pool."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class LocalEngine(Engine):
    """Processes on this machine (``workers=1``: this process alone)."""

    def __init__(self, workers: int, retries: int = 2) -> None:
        self.workers = workers
        self.retries = retries
        self._pool: ProcessPoolExecutor | None = None

    @property
    def description(self) -> str:
        return "local, this process" if self.workers == 1 else f"local, {self.workers} processes"

    def _new_pool(self) -> ProcessPoolExecutor:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = ProcessPoolExecutor(max_workers=self.workers, initializer=_ignore_sigint)
        return self._pool

    def map(self, fn: Callable[[Any], Any], chunks: Iterable[Sequence]) -> Iterator[Done]:
        if self.workers == 1:
            for index, chunk in enumerate(chunks):
                yield index, chunk, run_chunk(fn, index, chunk)
            return
        yield from self._map_pool(fn, enumerate(chunks))

    def _map_pool(self, fn: Callable[[Any], Any], todo: Iterator[tuple[int, Sequence]]) -> Iterator[Done]:
        pool = self._pool or self._new_pool()
        pending: dict[Future, tuple[int, Sequence, int]] = {}  # future -> index, chunk, attempt
        again: list[tuple[int, Sequence, int]] = []  # in flight when a worker died: to run again

        def fill() -> None:
            while len(pending) < self.window:
                if again:
                    index, chunk, attempt = again.pop(0)
                else:
                    nxt = next(todo, None)
                    if nxt is None:
                        return
                    index, chunk, attempt = *nxt, 0
                pending[pool.submit(run_chunk, fn, index, chunk)] = (index, chunk, attempt)

        fill()
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            if not any(isinstance(f.exception(), BrokenProcessPool) for f in done):
                for fut in done:
                    index, chunk, _ = pending.pop(fut)
                    err = fut.exception()
                    yield index, chunk, fut.result() if err is None else err
            else:  # a worker died: every future of the pool fails; run those chunks again
                wait(pending)
                for fut, (index, chunk, attempt) in pending.items():
                    err = fut.exception()
                    if isinstance(err, BrokenProcessPool) and attempt < self.retries:
                        again.append((index, chunk, attempt + 1))
                    else:
                        yield index, chunk, fut.result() if err is None else err
                pending.clear()
                pool = self._new_pool()
            fill()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def abort(self) -> None:
        """Terminate the worker processes rather than wait for their chunks (a chunk of slow problems
        can take a minute). ``ProcessPoolExecutor`` has no public way before Python 3.14
        (``terminate_workers``), so this reaches for its ``_processes``."""
        if self._pool is None:
            return
        stop = getattr(self._pool, "terminate_workers", None)
        if stop is not None:
            stop()
        else:
            for proc in list(getattr(self._pool, "_processes", {}).values()):
                with contextlib.suppress(Exception):
                    proc.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._pool = None


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise EngineError("engine dask needs Dask, which is not installed: "
                          "pip install 'parkplan[dask]'") from None  # fmt: skip
    return distributed


class DaskEngine(Engine):
    """A ``dask.distributed`` cluster: the one at ``scheduler``, or a ``LocalCluster`` started here."""

    def __init__(self, scheduler: str | None, workers: int, timeout_s: float = 10.0) -> None:
        distributed = _import_distributed()
        self._cluster = None
        self.scheduler = scheduler
        if scheduler is None:
            import dask

            # Without the statistical profiler: its history (an hour of one-second cycles) made
            # the workers' RSS grow by 140 MiB over a 10,000-problem batch (docs/BATCH.md).
            with dask.config.set({"distributed.worker.profile.enabled": False}):
                self._cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1,
                                                         processes=True, dashboard_address=None)  # fmt: skip
            self.client = distributed.Client(self._cluster)
        else:
            self.client = _connect(distributed, scheduler, timeout_s)
        try:
            self.client.wait_for_workers(1, timeout=timeout_s)
        except (TimeoutError, OSError):
            self.close()
            raise EngineError(f"scheduler {scheduler}: no worker joined within {timeout_s:g} s") from None
        self.workers = max(1, sum(w["nthreads"] for w in self.client.scheduler_info()["workers"].values()))

    @property
    def description(self) -> str:
        where = "LocalCluster" if self.scheduler is None else f"scheduler {self.scheduler}"
        return f"dask, {where}, {self.workers} worker threads"

    def map(self, fn: Callable[[Any], Any], chunks: Iterable[Sequence]) -> Iterator[Done]:
        distributed = _import_distributed()
        todo = enumerate(chunks)
        meta: dict[Any, tuple[int, Sequence]] = {}
        flow = distributed.as_completed()

        def submit(n: int) -> None:
            for index, chunk in islice(todo, n):
                fut = self.client.submit(run_chunk, fn, index, chunk, pure=False)
                meta[fut.key] = (index, chunk)
                flow.add(fut)

        submit(self.window)
        for fut in flow:
            index, chunk = meta.pop(fut.key)
            if fut.status == "cancelled":
                raise EngineError("the Dask cluster cancelled a task (scheduler lost?); "
                                  "the dataset keeps what finished")  # fmt: skip
            yield index, chunk, fut.exception() if fut.status == "error" else fut.result()
            fut.release()
            submit(1)

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.client.close()
        if self._cluster is not None:
            with contextlib.suppress(Exception):
                self._cluster.close()
            self._cluster = None


def _connect(distributed: Any, address: str, timeout_s: float) -> Any:
    try:
        return distributed.Client(address, timeout=timeout_s)
    except (OSError, TimeoutError) as err:
        text = str(err).splitlines()[0] if str(err) else ""
        why = "" if isinstance(err, TimeoutError) or "timed out" in text.lower() or not text else f" ({text})"
        raise EngineError(f"scheduler {address}: cannot reach it within {timeout_s:g} s{why}") from None
    except ValueError as err:  # not an address distributed understands
        raise EngineError(f"scheduler {address}: {err}") from None


def open_engine(settings: EngineSettings, n_items: int | None = None) -> Engine:
    """The engine ``settings`` ask for; a local engine never has more workers than ``n_items``.

    Raises
    ------
    EngineError
        If Dask is asked for but not installed, or the scheduler cannot be reached.
    """
    if settings.engine == "dask":
        return DaskEngine(settings.scheduler, settings.n_workers, settings.connect_timeout_s)
    workers = settings.n_workers if n_items is None else max(1, min(settings.n_workers, n_items))
    return LocalEngine(workers, settings.retries)


# ------------------------------------------------------------------------------------ stats


@dataclass(frozen=True)
class EngineStats:
    """How busy the workers were, from the outcomes of a run.

    Attributes
    ----------
    tasks : int
        Chunks run.
    task_s : float
        Summed time inside the tasks [s].
    gap_s : float
        Summed idle time between consecutive tasks of the same worker process [s]: what
        scheduling a task costs (sending it, its result back, the driver's turn), measured.
    overhead : float
        ``gap_s / task_s``: the scheduling overhead per task as a fraction of the task's time.
    worker_peak_rss : dict
        Peak RSS [bytes] of every worker process, by ``host:pid``.
    cpu_share : float
        CPU time over wall time inside the tasks: 1 when every worker had a core to itself.
    """

    tasks: int
    task_s: float
    gap_s: float
    overhead: float
    worker_peak_rss: dict[str, int]
    cpu_share: float = 1.0


def engine_stats(outcomes: Iterable[ChunkOutcome]) -> EngineStats:
    """:class:`EngineStats` of ``outcomes`` (the gaps before each worker's first task left out: that
    is the worker starting, not scheduling)."""
    by_worker: dict[str, list[ChunkOutcome]] = {}
    for o in outcomes:
        by_worker.setdefault(o.worker, []).append(o)
    task_s = gap_s = cpu_s = 0.0
    n = 0
    for runs in by_worker.values():
        runs.sort(key=lambda o: o.started)
        n += len(runs)
        task_s += sum(o.seconds for o in runs)
        cpu_s += sum(o.cpu_s for o in runs)
        gap_s += sum(max(0.0, b.started - a.finished) for a, b in zip(runs, runs[1:], strict=False))
    rss = {w: max(o.peak_rss_bytes for o in runs) for w, runs in by_worker.items()}
    return EngineStats(n, task_s, gap_s, gap_s / task_s if task_s > 0 else 0.0, rss,
                       cpu_s / task_s if task_s > 0 else 1.0)
