"""Reader for the TPCAP automated-parking benchmark cases.

TPCAP is the trajectory-planning competition for automated parking of IEEE ITSC 2022 (B. Li et al.,
"Online Competition of Trajectory Planning for Automated Parking: Benchmarks, Achievements, Learned
Lessons, and Future Perspectives", IEEE Trans. Intelligent Vehicles 8(1):16-21, 2023,
doi:10.1109/TIV.2022.3228963). Its 20 cases ``Case1.csv`` .. ``Case20.csv`` each hold one
comma-separated line of numbers ``v`` (0-based indices):

* ``v[0:3]`` start pose and ``v[3:6]`` goal pose: rear-axle midpoint x, y [m] and heading [rad];
* ``v[6]`` the obstacle count ``m``;
* ``v[7:7 + m]`` the vertex count ``n_i`` of each obstacle;
* then each obstacle's vertices in turn as ``x1, y1, x2, y2, ...``,

so the length is ``7 + m + 2 * sum(n_i)``. :func:`read_tpcap_case` checks all of this and keeps the
values exactly as written: headings are not wrapped (the files hold values such as -6.117) and
vertices keep their order, winding, duplicates and closing repeats. :func:`tpcap_scenario` turns a
case into a :class:`~parkplan.world.scenario.Scenario`, whose validator wraps the headings to (-pi, pi] and
drops repeated consecutive vertices (case 19 has many).

The files carry no map boundary and no vehicle, so the scenario has ``bounds=None`` and uses
:data:`~parkplan.geometry.vehicle.TPCAP_VEHICLE` unless told otherwise. That preset keeps this project's
30 deg steering limit; the setting common among TPCAP entrants is 0.75 rad (``max_steer_deg=42.97``).
Cases 13-15 sit about 1e9 m from the origin, where float64 resolves about 1e-6 m: the coordinates
are kept as they are, so geometry that is sensitive to cancellation should subtract a local origin.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from parkplan.geometry.vehicle import TPCAP_VEHICLE, Vehicle
from parkplan.world.scenario import Scenario, ScenarioError

#: Names of the 20 released cases, in case order.
CASES = tuple(f"Case{i}" for i in range(1, 21))

#: Numbers before the vertex counts: start pose, goal pose, obstacle count.
HEADER = 7

_CASE_FILE = re.compile(r"case(\d+)\.csv", re.IGNORECASE)
#: A number as the cases write them: ASCII digits, an optional sign, point and exponent. Python's
#: ``float`` alone would also take ``1_000``, non-ASCII digits ("\u0661") and "nan" or "inf".
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)


class TpcapError(ScenarioError):
    """A TPCAP case file is malformed; the message names the file and the problem."""


@dataclass(frozen=True, eq=False)
class TpcapCase:
    """One TPCAP case exactly as stored in its file.

    Comparison is by identity (``eq=False``): fields are arrays, and ``==`` on them is elementwise.

    Parameters
    ----------
    name : str
        File stem, e.g. ``"Case3"``.
    start, goal : (3,) arrays
        ``(x, y, theta)`` of the rear-axle midpoint; ``theta`` as in the file, not wrapped.
    obstacles : tuple of (n_i, 2) arrays
        Polygon vertices in file order, duplicates included.
    """

    name: str
    start: np.ndarray
    goal: np.ndarray
    obstacles: tuple[np.ndarray, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _frozen(self.start, (3,), f"{self.name}: start"))
        object.__setattr__(self, "goal", _frozen(self.goal, (3,), f"{self.name}: goal"))
        polys = tuple(_frozen(p, (-1, 2), f"{self.name}: obstacle {i}") for i, p in enumerate(self.obstacles))
        object.__setattr__(self, "obstacles", polys)


def _frozen(value: np.ndarray, shape: tuple[int, ...], where: str) -> np.ndarray:
    """A read-only float copy of ``value``, checked against ``shape`` (-1 = any length)."""
    arr = np.array(value, dtype=float)
    if arr.ndim != len(shape) or any(
        want not in (-1, got) for want, got in zip(shape, arr.shape, strict=True)
    ):
        raise TpcapError(f"{where}: expected shape {shape}, got {arr.shape}")
    arr.setflags(write=False)
    return arr


def _plural(count: int, word: str, plural: str) -> str:
    return f"{count} {word if count == 1 else plural}"


def _items(text: str, fname: str) -> list[str]:
    """The comma-separated items of ``text``, ignoring blank lines and trailing separators.

    A line break also separates items, so a one-number-per-line column vector reads the same.
    """
    items: list[str] = []
    for line in text.splitlines():
        line = re.sub(r"[\s,]+$", "", line)
        if line.strip():
            items.extend(item.strip() for item in line.split(","))
    for k, item in enumerate(items):
        if not item:
            raise TpcapError(f"{fname}: item {k} is empty")
    return items


def _numbers(items: list[str], fname: str) -> np.ndarray:
    values = np.empty(len(items))
    for k, item in enumerate(items):
        if item.lower().lstrip("+-") in ("nan", "inf", "infinity"):
            raise TpcapError(f"{fname}: item {k} is not finite: {item!r}")
        if not _NUMBER.fullmatch(item):
            raise TpcapError(f"{fname}: item {k} is not a number: {item[:40]!r}")
        values[k] = float(item)
        if not math.isfinite(values[k]):
            raise TpcapError(f"{fname}: item {k} is not finite: {item[:40]!r}")
    return values


def _count(value: float, what: str, fname: str) -> int:
    if not float(value).is_integer() or value < 0:
        raise TpcapError(f"{fname}: {what} must be a non-negative integer, got {float(value):g}")
    return int(value)


def _vertex_counts(v: np.ndarray, fname: str) -> list[int]:
    """Obstacle vertex counts ``n_i``, after checking ``m`` and that the counts are present."""
    if len(v) == 0:
        raise TpcapError(f"{fname}: the file is empty (no numbers)")
    if len(v) < HEADER:
        raise TpcapError(
            f"{fname}: expected at least {HEADER} numbers (start, goal, obstacle count), found {len(v)}"
        )
    m = _count(v[6], "item 6 (obstacle count)", fname)
    if len(v) < HEADER + m:
        raise TpcapError(
            f"{fname}: expected at least {HEADER + m} numbers to hold the vertex counts of "
            f"{_plural(m, 'obstacle', 'obstacles')}, found {len(v)}"
        )
    counts = []
    for i in range(m):
        n = _count(v[HEADER + i], f"item {HEADER + i} (vertex count of obstacle {i})", fname)
        if n < 3:
            raise TpcapError(f"{fname}: obstacle {i} has {n} vertices; a polygon needs at least 3")
        counts.append(n)
    return counts


def read_tpcap_case(path: str | Path) -> TpcapCase:
    """Read and validate one TPCAP case file (see module docstring for the layout).

    Trailing commas and whitespace, CRLF line ends, a byte-order mark and blank lines are tolerated.
    Items are numbered from 0 in messages, matching the indices of the layout.

    Parameters
    ----------
    path : str or Path
        A ``CaseN.csv`` file.

    Returns
    -------
    TpcapCase
        Poses and polygons exactly as written in the file.

    Raises
    ------
    TpcapError
        If the file cannot be read or breaks the layout; the message names the file and the problem.
    """
    path = Path(path)
    fname = path.name
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except OSError as err:
        raise TpcapError(f"{fname}: cannot be read ({err.strerror or err})") from None
    except UnicodeDecodeError:
        raise TpcapError(f"{fname}: not a text file") from None
    v = _numbers(_items(text, fname), fname)
    counts = _vertex_counts(v, fname)
    expected = HEADER + len(counts) + 2 * sum(counts)
    if len(v) != expected:
        raise TpcapError(
            f"{fname}: expected {expected} numbers for {_plural(len(counts), 'obstacle', 'obstacles')} "
            f"with {_plural(sum(counts), 'vertex', 'vertices')}, found {len(v)}"
        )
    coords = v[HEADER + len(counts) :].reshape(-1, 2)
    polys = np.split(coords, np.cumsum(counts)[:-1]) if counts else []
    return TpcapCase(name=path.stem, start=v[0:3], goal=v[3:6], obstacles=tuple(polys))


def tpcap_scenario(
    path_or_case: str | Path | TpcapCase,
    vehicle: Vehicle = TPCAP_VEHICLE,
    max_steer_deg: float | None = None,
) -> Scenario:
    """A planning :class:`~parkplan.world.scenario.Scenario` for a TPCAP case.

    Parameters
    ----------
    path_or_case : str, Path or TpcapCase
        A case file, or a case already read.
    vehicle : Vehicle
        The car; defaults to the TPCAP preset.
    max_steer_deg : float, optional
        Replaces the vehicle's steering limit [deg], e.g. ``math.degrees(0.75)`` for the usual TPCAP
        setting.

    Returns
    -------
    Scenario
        Headings wrapped to (-pi, pi], repeated consecutive vertices (and closing repeats) dropped,
        ``slot=None``, ``bounds=None``, ``name`` the file stem and
        ``meta={"source": "tpcap", "file": name}``.

    Raises
    ------
    TpcapError
        If the file is malformed or a polygon is unusable (for example self-intersecting).
    """
    case = path_or_case if isinstance(path_or_case, TpcapCase) else read_tpcap_case(path_or_case)
    if max_steer_deg is not None:
        vehicle = dataclasses.replace(vehicle, max_steer_deg=float(max_steer_deg))
    try:
        return Scenario(
            start=case.start,
            goal=case.goal,
            obstacles=case.obstacles,
            vehicle=vehicle,
            slot=None,
            bounds=None,
            name=case.name,
            meta={"source": "tpcap", "file": case.name},
        )
    except ScenarioError as err:
        raise TpcapError(f"{case.name}: {err}") from None


def find_cases(directory: str | Path) -> list[Path]:
    """The ``CaseN.csv`` files in ``directory``, sorted by case number (Case2 before Case10).

    Raises
    ------
    TpcapError
        If ``directory`` is not a directory.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise TpcapError(f"{directory}: not a directory")
    found = [(int(m.group(1)), p) for p in directory.iterdir() if (m := _CASE_FILE.fullmatch(p.name))]
    return [p for _, p in sorted(found)]
