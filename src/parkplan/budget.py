"""Time budgets that hold: one deadline over every stage of a plan.

A plan's ``time_limit_s`` becomes a deadline (a :func:`time.perf_counter` reading) that every stage
sees: the target tree's line builder and its fall-back searches, the RRT batches, smoothing, the
cusp repair and the shortcuts. :func:`until` sets it for the code run inside (a context variable,
so threads and nested plans keep their own); Python loops call :func:`check`, which raises
:class:`OutOfTimeError` naming the stage once it has passed, and compiled kernels get the number from
:func:`current` and read the clock with :func:`clock` every few hundred iterations. Outside
:func:`until` there is no deadline (``inf``) and nothing is checked.

Examples
--------
>>> import time
>>> with until(time.perf_counter() - 1.0):
...     passed()
True
>>> passed()
False
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import time
from collections.abc import Iterator

from numba import njit, objmode

#: The deadline of the code running now (``inf``: none).
_DEADLINE: contextvars.ContextVar[float] = contextvars.ContextVar("parkplan_deadline", default=math.inf)


class OutOfTimeError(Exception):
    """The deadline passed during ``stage`` (caught by the planner, which reports it as a status)."""

    def __init__(self, stage: str) -> None:
        super().__init__(f"time limit reached in {stage}")
        self.stage = stage


def deadline_in(seconds: float) -> float:
    """The deadline ``seconds`` from now (``inf`` for an infinite budget)."""
    return time.perf_counter() + seconds if math.isfinite(seconds) else math.inf


@contextlib.contextmanager
def until(deadline: float) -> Iterator[float]:
    """Run the block under ``deadline`` (the earlier of it and any deadline already set)."""
    token = _DEADLINE.set(min(deadline, _DEADLINE.get()))
    try:
        yield _DEADLINE.get()
    finally:
        _DEADLINE.reset(token)


def current() -> float:
    """The deadline now in force (``inf``: none), for compiled kernels."""
    return _DEADLINE.get()


def left() -> float:
    """Seconds until the deadline (negative once passed; ``inf`` without one)."""
    return _DEADLINE.get() - time.perf_counter()


def passed() -> bool:
    """Has the deadline passed?"""
    return time.perf_counter() > _DEADLINE.get()


def check(stage: str) -> None:
    """Raise :class:`OutOfTimeError` naming ``stage`` if the deadline has passed."""
    if time.perf_counter() > _DEADLINE.get():
        raise OutOfTimeError(stage)


@njit(cache=True)
def clock() -> float:
    """:func:`time.perf_counter` from compiled code (about a microsecond: call it every few
    hundred iterations, not every one)."""
    with objmode(t="float64"):
        t = time.perf_counter()
    return t


@njit(cache=True)
def kernel_passed(deadline: float) -> bool:
    """Has ``deadline`` passed? For compiled loops; free when there is no deadline (``inf``)."""
    return deadline < math.inf and clock() > deadline
