"""Validation of settings objects: each field's rule declared beside the field, checked in one place.

Every settings class of parkplan (:class:`~parkplan.geometry.vehicle.Vehicle`, the planner's, the
target tree's, the baselines', the bench's) is a frozen dataclass whose fields carry their rule
(:func:`setting`); ``__post_init__`` calls :func:`validate`, which raises ``ValueError`` with one
line naming the field and the problem: ``"repair.time_limit_s: must be positive, got 0"``.

Examples
--------
>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Budget:
...     steps: int = setting(100, integer(1))
...     seconds: float = setting(1.0, positive)
...     def __post_init__(self) -> None:
...         validate(self, "budget.")
>>> Budget(seconds=-1.0)
Traceback (most recent call last):
    ...
ValueError: budget.seconds: must be positive, got -1.0
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np

#: A rule returns None when the value is good, else the problem ("must be positive").
Rule = Callable[[Any], "str | None"]


def setting(default: Any = dataclasses.MISSING, rule: Rule | None = None, *,
            factory: Callable[[], Any] | None = None) -> Any:  # fmt: skip
    """A dataclass field with a default (or ``factory``) and the rule :func:`validate` applies."""
    meta = {"rule": rule} if rule is not None else {}
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def validate(obj: Any, prefix: str = "") -> None:
    """Apply every field's rule; raise ``ValueError("<prefix><field>: <problem>, got <value>")``."""
    for f in dataclasses.fields(obj):
        rule = f.metadata.get("rule")
        if rule is None:
            continue
        value = getattr(obj, f.name)
        problem = rule(value)
        if problem is not None:
            raise ValueError(f"{prefix}{f.name}: {problem}, got {value!r}")


def _is_number(value: Any) -> bool:
    numeric = isinstance(value, (int, float, np.integer, np.floating))
    return numeric and not isinstance(value, (bool, np.bool_))


def _is_int(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def positive(value: Any) -> str | None:
    """A finite number above 0."""
    return None if _is_number(value) and math.isfinite(value) and value > 0 else "must be positive"


def positive_or_inf(value: Any) -> str | None:
    """A number above 0, infinity allowed (a budget with no limit)."""
    return None if _is_number(value) and value > 0 else "must be positive"


def non_negative(value: Any) -> str | None:
    """A finite number of at least 0."""
    return None if _is_number(value) and math.isfinite(value) and value >= 0 else "must be non-negative"


def fraction(value: Any) -> str | None:
    """A number in [0, 1]."""
    return None if _is_number(value) and 0.0 <= value <= 1.0 else "must lie in [0, 1]"


def flag(value: Any) -> str | None:
    """True or False."""
    return None if isinstance(value, (bool, np.bool_)) else "must be True or False"


def integer(low: int | None = None, high: int | None = None) -> Rule:
    """An integer (not a bool) from ``low`` to ``high`` (either end open when None)."""
    if low is not None and high is not None:
        want = f"must be an integer from {low} to {high}"
    elif low is not None:
        want = f"must be an integer of at least {low}"
    else:
        want = "must be an integer"

    def rule(value: Any) -> str | None:
        ok = _is_int(value) and (low is None or value >= low) and (high is None or value <= high)
        return None if ok else want

    return rule


def in_range(low: float, high: float, *, open_low: bool = False, open_high: bool = False) -> Rule:
    """A finite number between ``low`` and ``high`` (ends included unless said open)."""
    want = f"must lie in {'(' if open_low else '['}{low:g}, {high:g}{')' if open_high else ']'}"

    def rule(value: Any) -> str | None:
        if not (_is_number(value) and math.isfinite(value)):
            return want
        above = value > low if open_low else value >= low
        below = value < high if open_high else value <= high
        return None if above and below else want

    return rule


def one_of(*choices: Any) -> Rule:
    """One of ``choices``."""
    want = f"must be one of {', '.join(map(str, choices))}"
    return lambda value: None if value in choices else want


def instance_of(kind: type) -> Rule:
    """An instance of ``kind`` (a nested settings object)."""
    return lambda value: None if isinstance(value, kind) else f"must be a {kind.__name__}"


def optional(rule: Rule) -> Rule:
    """None, or a value ``rule`` accepts."""

    def check(value: Any) -> str | None:
        problem = None if value is None else rule(value)
        return None if problem is None else f"must be None or {problem.removeprefix('must be ')}"

    return check


def each(rule: Rule) -> Rule:
    """A tuple whose every item ``rule`` accepts."""

    def check(value: Any) -> str | None:
        if not isinstance(value, tuple):
            return "must be a tuple"
        problems = [rule(item) for item in value]
        bad = next((i for i, p in enumerate(problems) if p is not None), None)
        return None if bad is None else f"item {bad} {problems[bad]}"

    return check
