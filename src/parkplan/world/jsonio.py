"""Strict JSON for every file parkplan writes: non-finite numbers become ``null``.

``json.dumps`` writes ``NaN`` and ``Infinity`` by default, which strict parsers (browsers, ``jq``,
most other languages) refuse. :func:`dumps` turns them into ``null`` first and then dumps with
``allow_nan=False``, so a non-finite value that slipped through would raise instead of being written.
"""

from __future__ import annotations

import json
import math
from enum import Enum
from typing import Any

import numpy as np


def jsonable(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as Python values, enums as their values, tuples as
    lists and non-finite floats as ``None``."""
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, Enum):
        return jsonable(value.value)
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def _plain(value: Any) -> Any:
    """What ``json`` cannot write itself: numpy values and arrays, enums."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, Enum):
        return value.value
    raise TypeError(f"Object of type {type(value).__name__} is not JSON serializable")


def dumps(value: Any, indent: int | None = None) -> str:
    """Strict JSON text of ``value`` (see :func:`jsonable`); raises ``TypeError`` on other types.

    Most documents hold no non-finite number: they are written by ``json`` directly (its C
    encoder, about ten times faster than walking them in Python), and only one that does is
    walked by :func:`jsonable` first."""
    try:
        return json.dumps(value, indent=indent, allow_nan=False, default=_plain)
    except ValueError:  # a non-finite number somewhere
        return json.dumps(jsonable(value), indent=indent, allow_nan=False)
