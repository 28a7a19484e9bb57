"""Batch planning: many problems, every result verified, written as a Parquet dataset.

:func:`run_batch` plans every problem of its inputs (:func:`resolve_inputs`: scenario files, folders
of them, TPCAP CSVs, built-in lot names, generator specs) with every method and seed, on an engine
(:mod:`parkplan.evaluation.engines`: local processes or a Dask cluster), and writes one row per
(problem, method, seed) into a folder of Apache Parquet files (pyarrow), so that loading it back is
one line: ``pandas.read_parquet(DATASET)`` or ``pyarrow.dataset.dataset(DATASET).to_table()``.

A row (:data:`SCHEMA`, the same explicit schema in every file) is self-contained:

* ``problem_id`` (stable: the generator's lot name ``random-KIND-SEED-i``, a file's path as given,
  a built-in lot's name), ``input`` (the input it came from) and ``problem``, the problem as the
  text of a scenario file (:meth:`parkplan.world.scenario.Scenario.to_dict`; read it back with
  ``scenario_from_dict(json.loads(row.problem))``);
* the bench's fields (:data:`parkplan.evaluation.bench.RECORD_FIELDS`; ``scenario`` is the
  scenario's own name), computed by the same :func:`parkplan.evaluation.bench.plan_trial`, so a row
  is a success only when the planner succeeded and the independent verifier accepted its path
  and its trajectory;
* the path as list columns, ``path_x``, ``path_y``, ``path_yaw`` per pose (steps + 1) and
  ``path_steer``, ``path_direction`` (+1 forward, -1 reverse), ``path_source`` (0 RRT, 1 target
  tree, 2 shortcut) per step; the trajectory, where the stage ran, as ``traj_t``, ``traj_x``,
  ``traj_y``, ``traj_yaw``, ``traj_v``, ``traj_a``, ``traj_steer``, ``traj_steer_rate``. Null
  where there is no path or trajectory.

Files (:class:`Dataset`): one ``part-NNNNN.parquet`` per finished chunk, written to a hidden
temporary file and renamed into place, so every visible part is complete; ``_meta.json`` holds
the settings, the inputs, the command and, once finished, the summary. Readers skip names that
start with ``_`` or ``.`` (pyarrow's and pandas' default). A crash or Ctrl-C loses only the chunks
in flight; ``resume=True`` reads the (problem_id, method, seed) keys already present and plans
only the others, under the same stop rule and budgets (a dataset mixes no settings). The driver
writes every key once: a chunk the engine delivers twice is written once.

Failures are rows: a trial that raises is status ``"error"`` with its message (as in the bench), a
trial out of time is the planner's ``time_budget_exhausted``, and a chunk the engine lost (its
worker died every time it ran) is one ``"error"`` row per trial with the engine's message.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import time
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path as FilePath
from typing import Any

from parkplan.checks import integer, one_of, optional, positive_or_inf, setting, validate
from parkplan.evaluation.bench import METHODS, RECORD_FIELDS, BenchSettings, plan_trial, warm_once
from parkplan.evaluation.engines import (
    ChunkOutcome,
    EngineSettings,
    chunk_size,
    chunked,
    engine_stats,
    open_engine,
    peak_rss_bytes,
)
from parkplan.world.jsonio import dumps, jsonable
from parkplan.world.result import PlanResult
from parkplan.world.scenario import Scenario, ScenarioError

#: Bumped when the columns change; ``_meta.json`` records it and resuming checks it.
FORMAT_VERSION = 1
META = "_meta.json"
PART = re.compile(r"^part-(\d{5,})\.parquet$")

PATH_COLUMNS = ("path_x", "path_y", "path_yaw", "path_steer", "path_direction", "path_source")
TRAJ_COLUMNS = ("traj_t", "traj_x", "traj_y", "traj_yaw", "traj_v", "traj_a", "traj_steer", "traj_steer_rate")

_INT_FIELDS = {"seed", "steps", "tree_nodes", "path_steps", "cusps", "cusps_in_slot", "shortcut_from",
               "shortcut_tightened", "gear_changes"}  # fmt: skip
_BOOL_FIELDS = {"success", "verified", "trajectory_verified"}
_STR_FIELDS = {"scenario", "method", "status", "error", "stop_reason", "repair"}
_STR_LISTS = {"violations", "trajectory_violations"}


def import_pyarrow() -> Any:
    """pyarrow, or a one-line ``ImportError`` saying how to install it."""
    try:
        import pyarrow
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        raise ImportError("batch datasets need pyarrow, which is not installed: "
                          "pip install 'parkplan[batch]' (or 'parkplan[dask]')") from None  # fmt: skip
    return pyarrow


def schema() -> Any:
    """The explicit pyarrow schema of every part file (module docstring)."""
    pa = import_pyarrow()

    def kind(name: str) -> Any:
        if name in _INT_FIELDS:
            return pa.int64()
        if name in _BOOL_FIELDS:
            return pa.bool_()
        if name in _STR_FIELDS:
            return pa.string()
        if name in _STR_LISTS:
            return pa.list_(pa.string())
        if name == "repair_cusps":
            return pa.list_(pa.int64())
        return pa.float64()

    cols = [pa.field("problem_id", pa.string(), nullable=False), pa.field("input", pa.string()),
            *(pa.field(n, kind(n)) for n in RECORD_FIELDS),
            *(pa.field(n, pa.list_(pa.int8() if n in ("path_direction", "path_source") else pa.float64()))
              for n in PATH_COLUMNS),
            *(pa.field(n, pa.list_(pa.float64())) for n in TRAJ_COLUMNS),
            pa.field("problem", pa.string())]  # fmt: skip
    return pa.schema(cols, metadata={"parkplan_format": str(FORMAT_VERSION)})


# ----------------------------------------------------------------------------------- inputs


@dataclass(frozen=True)
class Problem:
    """One problem of a batch, small enough to send to any worker: a generated lot by its recipe,
    anything else as its scenario dict (so remote workers need none of the driver's files).

    Attributes
    ----------
    id : str
        Stable id (module docstring).
    input : str
        The input it came from, as given.
    generated : (kind, seed, index), optional
        Lot ``index`` of ``parkplan.world.generate.lots(kind, n, seed)``.
    scenario : dict, optional
        The scenario's file form, for every other problem.
    """

    id: str
    input: str
    generated: tuple[str, int, int] | None = None
    scenario: dict | None = field(default=None, compare=False)

    def load(self) -> Scenario:
        """The scenario."""
        if self.generated is not None:
            import numpy as np

            from parkplan.world.generate import random_lot

            kind, seed, i = self.generated
            return random_lot(kind, np.random.default_rng([seed, i]), name=self.id)
        from parkplan.world.scenario import scenario_from_dict

        return scenario_from_dict(self.scenario, name=self.id)


_SPEC = re.compile(r"^(generate|random):([a-z]+):(\d+)(?::(?:seed=)?(\d+))?$")


def generated_problems(spec: str) -> list[Problem]:
    """The problems of ``generate:KIND:N[:seed=S]`` (or the bench's ``random:KIND:N[:S]``): lots
    0..N-1 of :func:`parkplan.world.generate.lots` (seed 0 unless given), ids ``random-KIND-S-i``,
    the lots' own names, so lot ``i`` has the same id whatever ``N`` is.

    >>> [p.id for p in generated_problems("generate:parallel:2:seed=7")]
    ['random-parallel-7-0', 'random-parallel-7-1']
    """
    from parkplan.world.generate import KINDS

    m = _SPEC.match(spec)
    style = "random:KIND:N[:SEED]" if spec.startswith("random:") else "generate:KIND:N[:seed=S]"
    if m is None or m.group(2) not in KINDS or (m.group(1) == "random" and "seed=" in spec):
        raise ValueError(f"{spec}: a generated set is {style}, KIND one of {', '.join(KINDS)}, "
                         "N and S non-negative integers")  # fmt: skip
    kind, n, seed = m.group(2), int(m.group(3)), int(m.group(4) or 0)
    return [Problem(f"random-{kind}-{seed}-{i}", spec, generated=(kind, seed, i)) for i in range(n)]


def _file_problem(target: str, given: str) -> Problem:
    from parkplan.world.sources import load_source

    return Problem(target, given, scenario=load_source(target).to_dict())


def resolve_inputs(inputs: Iterable[str]) -> list[Problem]:
    """Every problem of ``inputs``, in order: a generator spec (:func:`generated_problems`), a
    folder (its ``*.json`` files sorted by name, then its TPCAP cases ``CaseN.csv`` by number, as
    ``parkplan bench --tpcap`` finds them; not recursive), a scenario file
    (``.json``), a TPCAP case (``.csv``) or a built-in lot's name.

    Raises
    ------
    ValueError
        If an input cannot be read (the message starts with it), a folder holds no scenario, or
        a problem id comes twice.
    """
    problems: list[Problem] = []
    for given in inputs:
        if given.startswith(("generate:", "random:")):
            problems += generated_problems(given)
            continue
        path = FilePath(given)
        if path.is_dir():
            from parkplan.world.tpcap import find_cases

            files = sorted(p for p in path.iterdir() if p.is_file() and p.suffix.lower() == ".json")
            files += find_cases(path)
            if not files:
                raise ValueError(f"{given}: folder holds no scenario file (.json) or TPCAP case (CaseN.csv)")
            problems += [_load(str(p), given) for p in files]
        else:
            problems.append(_load(given, given))
    seen: set[str] = set()
    for p in problems:
        if p.id in seen:
            raise ValueError(f"{p.id}: problem given twice")
        seen.add(p.id)
    if not problems:
        raise ValueError("no problem given")
    return problems


def _load(target: str, given: str) -> Problem:
    try:
        return _file_problem(target, given)
    except (ScenarioError, ValueError) as err:
        text = str(err)
        raise ValueError(text if text.startswith((target, repr(target))) else f"{target}: {text}") from None


# --------------------------------------------------------------------------------- settings


@dataclass(frozen=True)
class BatchSettings:
    """What :func:`run_batch` plans: methods, seeds, stop rule and budgets.

    Attributes
    ----------
    methods : tuple of str
        Names of :data:`parkplan.evaluation.bench.METHODS`.
    trials : int
        Seeds per problem and method: ``seed``, ``seed + 1``, ...
    seed : int
        The first seed.
    stop : str
        The planner's stopping rule; ``"early"`` (the first connection, the fastest answer) by default.
    max_steps, time_limit_s : int or float, optional
        Budgets of every trial; ``None`` keeps each method's default.
    """

    methods: tuple[str, ...] = ("model",)
    trials: int = setting(1, integer(1))
    seed: int = setting(0, integer(0))
    stop: str = setting("early", one_of("paper", "early", "anytime"))
    max_steps: int | None = setting(None, optional(integer(1)))
    time_limit_s: float | None = setting(None, optional(positive_or_inf))

    def __post_init__(self) -> None:
        validate(self)
        object.__setattr__(self, "methods", tuple(dict.fromkeys(self.methods)))
        unknown = [m for m in self.methods if m not in METHODS]
        if unknown or not self.methods:
            raise ValueError(f"methods: unknown {', '.join(map(repr, unknown)) or 'none given'} "
                             f"(choose from {', '.join(METHODS)})")  # fmt: skip

    def trial_settings(self) -> BenchSettings:
        """The bench's settings of one trial (verifier tolerances at their defaults)."""
        return BenchSettings(trials=self.trials, seed=self.seed, stop=self.stop, max_steps=self.max_steps,
                             time_limit_s=self.time_limit_s, workers=1)  # fmt: skip

    #: The fields every row of one dataset must share (resuming refuses to mix them).
    FIXED = ("stop", "max_steps", "time_limit_s")


# ------------------------------------------------------------------------------------- rows

#: One trial as the worker runs it: the problem, the method's name, the seed, the trial's settings.
Item = tuple[Problem, str, int, BenchSettings]

_CACHE: dict[str, Scenario] = {}


def _scenario(problem: Problem) -> Scenario:
    """The problem's scenario; the last one is kept, as a chunk holds a problem's trials together."""
    if problem.id not in _CACHE:
        _CACHE.clear()
        _CACHE[problem.id] = problem.load()
    return _CACHE[problem.id]


def plan_row(item: Item) -> dict:
    """Plan, verify and describe one trial as a dataset row (runs in a worker)."""
    problem, name, seed, settings = item
    try:
        scenario = _scenario(problem)
    except Exception as err:  # a problem that cannot be built is a row too
        return error_row(problem, name, seed, f"{type(err).__name__}: {err}")
    method = METHODS[name]
    warm_once(problem.id, scenario, name, method)
    rec, result = plan_trial(problem.id, scenario, name, method, seed, settings)
    rec["scenario"] = scenario.name
    return {"problem_id": problem.id, "input": problem.input, **rec, **_lists(result),
            "problem": dumps(scenario.to_dict())}  # fmt: skip


def error_row(problem: Problem, method: str, seed: int, error: str) -> dict:
    """The row of a trial that never ran to the end (``status`` "error", ``error`` why)."""
    rec = dict.fromkeys(RECORD_FIELDS)
    rec.update({"scenario": problem.id, "method": method, "seed": seed, "status": "error", "success": False,
                "verified": False, "error": error})  # fmt: skip
    try:
        problem_text = dumps(problem.load().to_dict())
    except Exception:  # the problem itself is what failed
        problem_text = None
    return {"problem_id": problem.id, "input": problem.input, **rec, "problem": problem_text}


def _lists(result: PlanResult | None) -> dict:
    out: dict[str, Any] = dict.fromkeys(PATH_COLUMNS + TRAJ_COLUMNS)
    if result is None or result.path is None:
        return out
    p = result.path
    out.update(zip(PATH_COLUMNS, (p.poses[:, 0], p.poses[:, 1], p.poses[:, 2], p.steering, p.directions,
                                  p.source), strict=True))  # fmt: skip
    tr = result.trajectory
    if tr is not None:
        out.update((c, getattr(tr, c.removeprefix("traj_"))) for c in TRAJ_COLUMNS)
    return {k: None if v is None else v.tolist() for k, v in out.items()}


def row_key(row: dict) -> tuple[str, str, int]:
    return row["problem_id"], row["method"], int(row["seed"])


# ------------------------------------------------------------------------------------ dataset


class DatasetError(ValueError):
    """The output folder cannot hold this batch; the message says why and what to do."""


class Dataset:
    """The folder of part files and ``_meta.json`` (module docstring)."""

    def __init__(self, root: str | FilePath) -> None:
        self.root = FilePath(root)
        self.schema = schema()
        self._next = 1 + max((int(m.group(1)) for m in map(PART.match, self._names()) if m), default=-1)

    def _names(self) -> list[str]:
        return sorted(p.name for p in self.root.iterdir()) if self.root.is_dir() else []

    @property
    def parts(self) -> list[FilePath]:
        return [self.root / n for n in self._names() if PART.match(n)]

    def meta(self) -> dict | None:
        path = self.root / META
        return json.loads(path.read_text()) if path.is_file() else None

    def write_meta(self, meta: dict) -> None:
        tmp = self.root / f".{META}.tmp"
        tmp.write_text(dumps(meta, indent=1) + "\n")
        os.replace(tmp, self.root / META)

    def keys(self) -> set[tuple[str, str, int]]:
        """The (problem_id, method, seed) of every row present."""
        if not self.parts:
            return set()
        pq = import_pyarrow().parquet
        out: set[tuple[str, str, int]] = set()
        for part in self.parts:
            t = pq.read_table(part, columns=["problem_id", "method", "seed"])
            out.update(zip(*(t.column(c).to_pylist() for c in ("problem_id", "method", "seed")), strict=True))
        return out

    def write(self, rows: Sequence[dict]) -> FilePath:
        """One part file of ``rows``, complete or not at all (temporary file, then a rename)."""
        pa = import_pyarrow()
        table = pa.Table.from_pylist([jsonable(r) for r in rows], schema=self.schema)
        name = f"part-{self._next:05d}.parquet"
        tmp, final = self.root / f".{name}.tmp", self.root / name
        pa.parquet.write_table(table, tmp, compression="zstd")
        os.replace(tmp, final)
        self._next += 1
        return final

    def clear(self) -> None:
        """Remove this dataset's own files (parts, meta, temporaries) and nothing else."""
        for name in self._names():
            if PART.match(name) or name == META or (name.startswith(".") and name.endswith(".tmp")):
                (self.root / name).unlink()
        self._next = 0


def open_dataset(out: str | FilePath, resume: bool = False, overwrite: bool = False) -> Dataset:
    """The dataset at ``out``, created if need be.

    Raises
    ------
    DatasetError
        If ``out`` is a file, or a non-empty folder without ``resume`` or ``overwrite``, or a
        folder of other files (overwrite removes a dataset's files only).
    """
    root = FilePath(out)
    if root.exists() and not root.is_dir():
        raise DatasetError(f"{out} is a file, not a dataset folder")
    root.mkdir(parents=True, exist_ok=True)
    ds = Dataset(root)
    names = [n for n in ds._names() if not (n.startswith(".") and n.endswith(".tmp"))]
    if names and ds.meta() is None:
        raise DatasetError(f"{out} holds other files and no {META}: not a parkplan dataset; "
                           "choose a new or empty folder")  # fmt: skip
    if names and not (resume or overwrite):
        raise DatasetError(f"{out} already holds a dataset ({len(ds.parts)} part files); "
                           "add --resume to finish it or --overwrite to replace it")  # fmt: skip
    if overwrite:
        ds.clear()
    return ds


def _check_resumable(meta: dict | None, settings: BatchSettings) -> None:
    if meta is None:
        return
    if meta.get("format_version") != FORMAT_VERSION:
        raise DatasetError(f"resume: the dataset has format {meta.get('format_version')}, this "
                           f"parkplan writes {FORMAT_VERSION}; use --overwrite or a new folder")  # fmt: skip
    old = meta.get("settings", {})
    for name in BatchSettings.FIXED:
        if old.get(name) != jsonable(getattr(settings, name)):
            raise DatasetError(f"resume: the dataset was planned with {name} {old.get(name)!r}, not "
                               f"{getattr(settings, name)!r}; a dataset mixes no settings")  # fmt: skip


# ---------------------------------------------------------------------------------------- run


@dataclass
class BatchReport:
    """What :func:`run_batch` did.

    Attributes
    ----------
    planned : int
        Rows written by this run; ``skipped`` were already in the dataset (resume).
    problems : int
        Distinct problems planned by this run.
    successes, verified, paths : int
        Rows that succeeded, paths the verifier accepted, rows with a path.
    statuses : dict
        Rows by status.
    wall_time_s : float
        Seconds from the engine's start to the last row written (the engine's start-up, e.g. a
        cluster's, included; the throughput is ``problems / wall_time_s``).
    engine : str
        The engine's description; ``workers`` its workers, ``chunk_size`` the items per task.
    overhead, cpu_share : float
        Scheduling overhead per task as a fraction of the task's time, and the CPU time the tasks
        got over their wall time (:class:`parkplan.evaluation.engines.EngineStats`).
    driver_peak_rss, worker_peak_rss : int, dict
        Peak resident memory [bytes] of the driver and of every worker process (by ``host:pid``).
    memory : list of dict
        Every ``memory_every`` rows: rows done, the driver's and the largest worker's peak RSS.
    parts : int
        Part files in the dataset.
    """

    planned: int = 0
    skipped: int = 0
    problems: int = 0
    successes: int = 0
    verified: int = 0
    paths: int = 0
    statuses: dict = field(default_factory=dict)
    wall_time_s: float = 0.0
    engine: str = ""
    workers: int = 0
    chunk_size: int = 0
    overhead: float = 0.0
    cpu_share: float = 1.0
    driver_peak_rss: int = 0
    worker_peak_rss: dict = field(default_factory=dict)
    memory: list = field(default_factory=list)
    parts: int = 0

    @property
    def problems_per_s(self) -> float:
        return self.problems / self.wall_time_s if self.wall_time_s > 0 else 0.0

    @property
    def errors(self) -> int:
        return int(self.statuses.get("error", 0))


def _items(problems: Sequence[Problem], s: BatchSettings, done: set) -> Iterator[Item]:
    """Every trial not yet in the dataset, a problem's methods and seeds together."""
    trial = s.trial_settings()
    for p in problems:
        for name in s.methods:
            for i in range(s.trials):
                if (p.id, name, s.seed + i) not in done:
                    yield p, name, s.seed + i, trial


class _Tally:
    """The driver's side of a run: dedupe, write, count, sample memory."""

    def __init__(self, ds: Dataset, done: set, report: BatchReport, memory_every: int,
                 on_row: Callable[[dict], None] | None) -> None:  # fmt: skip
        self.ds, self.done, self.r = ds, done, report
        self.memory_every, self.on_row = memory_every, on_row
        self.outcomes: list[ChunkOutcome] = []
        self.statuses: Counter = Counter()
        self.problems: set[str] = set()

    def take(self, chunk: Sequence[Item], out: ChunkOutcome | BaseException) -> None:
        if isinstance(out, BaseException):
            why = f"engine: {type(out).__name__}: {out}"
            rows = [error_row(p, name, seed, why) for p, name, seed, _ in chunk]
        else:
            self.outcomes.append(_light(out))
            rows = out.results
        fresh = [r for r in rows if row_key(r) not in self.done]
        if fresh:
            self.ds.write(fresh)
        for row in fresh:
            self.done.add(row_key(row))
            self._count(row)

    def _count(self, row: dict) -> None:
        r = self.r
        r.planned += 1
        r.successes += bool(row["success"])
        r.paths += row["path_steps"] is not None
        r.verified += bool(row["verified"])
        self.statuses[row["status"]] += 1
        self.problems.add(row["problem_id"])
        if self.memory_every and r.planned % self.memory_every == 0:
            rss = [o.peak_rss_bytes for o in self.outcomes]
            r.memory.append({"rows": r.planned, "driver_peak_rss": peak_rss_bytes(),
                             "worker_peak_rss": max(rss, default=0)})  # fmt: skip
        if self.on_row is not None:
            self.on_row(row)

    def finish(self, t0: float) -> BatchReport:
        r = self.r
        r.wall_time_s = time.perf_counter() - t0
        r.problems = len(self.problems)
        r.statuses = dict(self.statuses)
        st = engine_stats(self.outcomes)
        r.overhead, r.worker_peak_rss, r.cpu_share = st.overhead, st.worker_peak_rss, st.cpu_share
        r.driver_peak_rss = peak_rss_bytes()
        r.parts = len(self.ds.parts)
        return r


def _light(out: ChunkOutcome) -> ChunkOutcome:
    """The outcome without its rows (kept for the statistics, so memory stays flat)."""
    return ChunkOutcome(out.index, [], out.worker, out.started, out.finished, out.peak_rss_bytes, out.cpu_s)


def run_batch(
    problems: Sequence[Problem],
    out: str | FilePath,
    settings: BatchSettings | None = None,
    engine: EngineSettings | None = None,
    *,
    resume: bool = False,
    overwrite: bool = False,
    command: str | None = None,
    inputs: Sequence[str] = (),
    on_row: Callable[[dict], None] | None = None,
    on_start: Callable[[int], None] | None = None,
    memory_every: int = 1000,
) -> BatchReport:
    """Plan every (problem, method, seed) not yet in the dataset at ``out`` and write it there.

    Parameters
    ----------
    problems : sequence of Problem
        From :func:`resolve_inputs`.
    out : str or Path
        The dataset folder (created).
    settings, engine : BatchSettings, EngineSettings, optional
        What to plan and where.
    resume, overwrite : bool
        Finish the dataset at ``out`` / replace it (module docstring).
    command : str, optional
        The command line, for ``_meta.json``; ``inputs`` the inputs as given.
    on_row, on_start : callable, optional
        Called with every row written (a progress bar), and once with the number of trials to plan.
    memory_every : int
        Sample the peak RSS every this many rows (:attr:`BatchReport.memory`; 0: never).

    Returns
    -------
    BatchReport

    Raises
    ------
    DatasetError
        If ``out`` cannot hold this batch (see :func:`open_dataset`), or resuming would mix settings.
    parkplan.evaluation.engines.EngineError
        If the engine cannot start. ``KeyboardInterrupt`` leaves every part written readable.
    """
    s = settings or BatchSettings()
    e = engine or EngineSettings()
    ds = open_dataset(out, resume=resume, overwrite=overwrite)
    if resume:
        _check_resumable(ds.meta(), s)
    done = ds.keys()
    report = BatchReport(skipped=len(done))
    todo = sum(1 for _ in _items(problems, s, done))
    meta = {"format": "parkplan-batch", "format_version": FORMAT_VERSION, "settings": asdict(s),
            "inputs": list(inputs), "command": command or "run_batch(...)", "complete": False}  # fmt: skip
    tally = _Tally(ds, done, report, memory_every, on_row)
    t0 = time.perf_counter()
    with open_engine(e, todo) if todo else contextlib.nullcontext() as eng:
        ds.write_meta({**(ds.meta() or {}), **meta})  # once the engine runs: a failed start leaves no dataset
        if on_start is not None:
            on_start(todo)
        if eng is not None:
            report.engine, report.workers = eng.description, eng.workers
            report.chunk_size = chunk_size(todo, eng.workers, e.chunk_size)
            for _, chunk, outcome in eng.map(plan_row, chunked(_items(problems, s, done), report.chunk_size)):
                tally.take(chunk, outcome)
    tally.finish(t0)
    ds.write_meta({**meta, "complete": report.planned == todo, "summary": _summary(report)})
    return report


def _summary(r: BatchReport) -> dict:
    return jsonable({**asdict(r), "problems_per_s": r.problems_per_s})


def dataset_summary(out: str | FilePath) -> dict:
    """Rows, distinct keys and rows by status of the dataset at ``out`` (a quick check of a dataset)."""
    keys = Dataset(out).keys()
    pq = import_pyarrow().parquet
    statuses: Counter = Counter()
    rows = 0
    for part in Dataset(out).parts:
        col = pq.read_table(part, columns=["status"]).column("status").to_pylist()
        rows += len(col)
        statuses.update(col)
    return {"rows": rows, "keys": len(keys), "statuses": dict(statuses)}


def mib(n_bytes: float) -> str:
    """``n_bytes`` in MiB for people.

    >>> mib(3 * 2**20)
    '3 MiB'
    """
    return f"{n_bytes / 2**20:.0f} MiB" if math.isfinite(n_bytes) else "?"
