"""Reeds-Shepp paths: shortest paths of a car that turns no tighter than a radius, both gears.

Reeds and Shepp (Pacific J. Math. 145(2), 1990) show that a shortest path between two poses is
one of 48 words of at most five pieces, each a left arc (L), right arc (R) at the minimum radius
or a straight line (S), with at most two cusps. Their Sec. 8 gives closed forms for a few base
words in the frame of the start pose with unit radius; the others follow from three symmetries:

* time flip: the goal (x, y, phi) -> (-x, y, -phi), every piece's signed length negated;
* reflection: (x, y, phi) -> (x, -y, -phi), L and R exchanged;
* backwards: (x, y, phi) -> (x cos phi + y sin phi, x sin phi - y cos phi, phi), the pieces taken
  in reverse order.

The base words solved here are L+S+L+ (8.1), L+S+R+ (8.2), L+R-L (8.3, which with the backwards
symmetry covers C|C|C, C|CC and CC|C), L+R+L-R- (8.7), L+R-L-R+ (8.8), L+R-S-L- and L+R-S-R-
(8.9, 8.10, with backwards for CSC|C) and L+R-S-L-R+ (8.11). Every candidate is a list of
pieces with a kind (+1 left, 0 straight, -1 right) and a signed length (negative in reverse).

The kernels are compiled with numba: :func:`rs_length` is cheap enough for an A* heuristic, and
:func:`rs_words` lists every candidate, so a planner can try them shortest first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from parkplan.geometry.collision import CollisionModel, motion_free, pose_free
from parkplan.geometry.poses import wrap
from parkplan.geometry.vehicle import arc_step

#: Room for every candidate word (8 base words, 4 symmetries, 3 of them also backwards).
MAX_WORDS = 48
#: Longest word (C|C[pi/2] S C[pi/2]|C).
MAX_PIECES = 5
#: Slack on the sign conditions of the closed forms, as in exact arithmetic they hold at zero.
_EPS = 1e-10
_HALF_PI = 0.5 * math.pi
#: Pieces shorter than this [m] are dropped from :class:`RSPath` (they move the end by less).
TINY_PIECE = 1e-9

# Kinds of the pieces of each base word (+1 L, 0 S, -1 R), padded with 0.
_BASE_KINDS = np.array(
    [
        [1, 0, 1, 0, 0],  # 0: L S L
        [1, 0, -1, 0, 0],  # 1: L S R
        [1, -1, 1, 0, 0],  # 2: L R L
        [1, -1, 1, -1, 0],  # 3: L R+ L- R  (8.7)
        [1, -1, 1, -1, 0],  # 4: L R- L- R  (8.8)
        [1, -1, 0, 1, 0],  # 5: L R S L
        [1, -1, 0, -1, 0],  # 6: L R S R
        [1, -1, 0, 1, -1],  # 7: L R S L R
    ],
    dtype=np.int64,
)
_BASE_PIECES = np.array([3, 3, 3, 4, 4, 4, 4, 5], dtype=np.int64)
# Base words that also need the backwards symmetry (their reversed word is a different family).
_BACKWARDS = np.array([False, False, True, False, False, True, True, False])


@njit(cache=True)
def _wrap(angle: float) -> float:
    """Wrap to (-pi, pi] for the few-turn angles met here (cheaper than the modulo of ``wrap``)."""
    while angle > math.pi:
        angle -= 2.0 * math.pi
    while angle <= -math.pi:
        angle += 2.0 * math.pi
    return angle


@njit(cache=True)
def _polar(x: float, y: float):
    return math.hypot(x, y), math.atan2(y, x)


@njit(cache=True)
def _tau_omega(u: float, v: float, xi: float, eta: float, phi: float):
    """First and last arc of the four-arc words (Reeds-Shepp Sec. 8.7-8.8)."""
    delta = _wrap(u - v)
    a = math.sin(u) - math.sin(delta)
    b = math.cos(u) - math.cos(delta) - 1.0
    t1 = math.atan2(eta * a - xi * b, xi * a + eta * b)
    t2 = 2.0 * (math.cos(delta) - math.cos(v) - math.cos(u)) + 3.0
    tau = _wrap(t1 + math.pi) if t2 < 0.0 else _wrap(t1)
    return tau, _wrap(tau - u + v - phi)


@njit(cache=True)
def _base(word: int, x: float, y: float, phi: float, out: np.ndarray) -> bool:
    """Solve base ``word`` for the unit-radius goal (x, y, phi); signed lengths into ``out``."""
    s, c = math.sin(phi), math.cos(phi)
    if word == 0:  # L+ S+ L+
        u, t = _polar(x - s, y - 1.0 + c)
        v = _wrap(phi - t)
        out[0], out[1], out[2] = t, u, v
        return t >= -_EPS and v >= -_EPS
    if word == 1:  # L+ S+ R+
        r, t1 = _polar(x + s, y - 1.0 - c)
        if r * r < 4.0:
            return False
        u = math.sqrt(r * r - 4.0)
        t = _wrap(t1 + math.atan2(2.0, u))
        v = _wrap(t - phi)
        out[0], out[1], out[2] = t, u, v
        return t >= -_EPS and v >= -_EPS
    if word == 2:  # L+ R- L
        r, theta = _polar(x - s, y - 1.0 + c)
        if r > 4.0:
            return False
        u = -2.0 * math.asin(0.25 * r)
        t = _wrap(theta + 0.5 * u + math.pi)
        v = _wrap(phi - t + u)
        out[0], out[1], out[2] = t, u, v
        return t >= -_EPS and u <= _EPS
    xi, eta = x + s, y - 1.0 - c
    if word == 3:  # L+ R+ L- R-
        rho = 0.25 * (2.0 + math.hypot(xi, eta))
        if rho > 1.0:
            return False
        u = math.acos(rho)
        t, v = _tau_omega(u, -u, xi, eta, phi)
        out[0], out[1], out[2], out[3] = t, u, -u, v
        return t >= -_EPS and v <= _EPS
    if word == 4:  # L+ R- L- R+
        rho = (20.0 - xi * xi - eta * eta) / 16.0
        if rho < 0.0 or rho > 1.0:
            return False
        u = -math.acos(rho)
        if u < -_HALF_PI:
            return False
        t, v = _tau_omega(u, u, xi, eta, phi)
        out[0], out[1], out[2], out[3] = t, u, u, v
        return t >= -_EPS and v >= -_EPS
    if word == 5:  # L+ R-[pi/2] S- L-
        rho, theta = _polar(x - s, y - 1.0 + c)
        if rho < 2.0:
            return False
        r = math.sqrt(rho * rho - 4.0)
        u = 2.0 - r
        t = _wrap(theta + math.atan2(r, -2.0))
        v = _wrap(phi - _HALF_PI - t)
        out[0], out[1], out[2], out[3] = t, -_HALF_PI, u, v
        return t >= -_EPS and u <= _EPS and v <= _EPS
    if word == 6:  # L+ R-[pi/2] S- R-
        rho, theta = _polar(-eta, xi)
        if rho < 2.0:
            return False
        t = theta
        u = 2.0 - rho
        v = _wrap(t + _HALF_PI - phi)
        out[0], out[1], out[2], out[3] = t, -_HALF_PI, u, v
        return t >= -_EPS and u <= _EPS and v <= _EPS
    # word 7: L+ R-[pi/2] S- L-[pi/2] R+
    rho, _ = _polar(xi, eta)
    if rho < 2.0:
        return False
    u = 4.0 - math.sqrt(rho * rho - 4.0)
    if u > _EPS:
        return False
    t = _wrap(math.atan2((4.0 - u) * xi - 2.0 * eta, -2.0 * xi + (u - 4.0) * eta))
    v = _wrap(t - phi)
    out[0], out[1], out[2], out[3], out[4] = t, -_HALF_PI, u, -_HALF_PI, v
    return t >= -_EPS and v >= -_EPS


@njit(cache=True)
def unit_words(x: float, y: float, phi: float, kinds: np.ndarray, lens: np.ndarray, npieces: np.ndarray):
    """Every candidate word for the unit-radius goal (x, y, phi) in the start frame.

    Fills rows of ``kinds`` (kind per piece), ``lens`` (signed unit lengths) and ``npieces``;
    returns the number of rows filled.
    """
    buf = np.zeros(MAX_PIECES)
    xb = x * math.cos(phi) + y * math.sin(phi)
    yb = x * math.sin(phi) - y * math.cos(phi)
    count = 0
    for word in range(8):
        n = _BASE_PIECES[word]
        for back in range(2 if _BACKWARDS[word] else 1):
            gx, gy = (xb, yb) if back else (x, y)
            for sym in range(4):
                flip = sym & 1  # time flip
                refl = sym >> 1  # reflection
                qx = -gx if flip else gx
                qy = -gy if refl else gy
                qphi = -phi if flip != refl else phi
                buf[:] = 0.0
                if not _base(word, qx, qy, qphi, buf):
                    continue
                for i in range(n):
                    j = n - 1 - i if back else i
                    k = _BASE_KINDS[word, j]
                    kinds[count, i] = -k if refl else k
                    lens[count, i] = -buf[j] if flip else buf[j]
                for i in range(n, MAX_PIECES):
                    kinds[count, i] = 0
                    lens[count, i] = 0.0
                npieces[count] = n
                count += 1
    return count


@njit(cache=True)
def unit_goal(x0: float, y0: float, yaw0: float, x1: float, y1: float, yaw1: float, radius: float):
    """The goal in the start frame, scaled to unit turning radius."""
    c, s = math.cos(yaw0), math.sin(yaw0)
    dx, dy = x1 - x0, y1 - y0
    return (c * dx + s * dy) / radius, (-s * dx + c * dy) / radius, wrap(yaw1 - yaw0)


@njit(cache=True)
def rs_words(x0: float, y0: float, yaw0: float, x1: float, y1: float, yaw1: float, radius: float):
    """Every Reeds-Shepp candidate from pose 0 to pose 1 at turning radius ``radius``.

    Returns
    -------
    kinds : (K, 5) int array
        +1 left arc, 0 straight, -1 right arc, per piece (unused pieces 0).
    lengths : (K, 5) array
        Signed piece lengths [m], negative in reverse (unused pieces 0).
    npieces : (K,) int array
        Pieces used by each candidate.
    """
    kinds = np.zeros((MAX_WORDS, MAX_PIECES), dtype=np.int64)
    lens = np.zeros((MAX_WORDS, MAX_PIECES))
    npieces = np.zeros(MAX_WORDS, dtype=np.int64)
    x, y, phi = unit_goal(x0, y0, yaw0, x1, y1, yaw1, radius)
    k = unit_words(x, y, phi, kinds, lens, npieces)
    return kinds[:k], lens[:k] * radius, npieces[:k]


@njit(cache=True)
def rs_length(x0: float, y0: float, yaw0: float, x1: float, y1: float, yaw1: float, radius: float) -> float:
    """Length [m] of the shortest Reeds-Shepp path from pose 0 to pose 1."""
    kinds = np.empty((MAX_WORDS, MAX_PIECES), dtype=np.int64)
    lens = np.empty((MAX_WORDS, MAX_PIECES))
    npieces = np.empty(MAX_WORDS, dtype=np.int64)
    x, y, phi = unit_goal(x0, y0, yaw0, x1, y1, yaw1, radius)
    best = math.inf
    for i in range(unit_words(x, y, phi, kinds, lens, npieces)):
        total = 0.0
        for j in range(MAX_PIECES):
            total += abs(lens[i, j])
        best = min(best, total)
    return best * radius


@njit(cache=True)
def word_free(model: CollisionModel, x: float, y: float, yaw: float, kinds: np.ndarray, lens: np.ndarray,
              radius: float, step: float, probe: float) -> bool:  # fmt: skip
    """Is every motion of the word from (x, y, yaw) free (pieces split as :func:`word_motions` does)?

    Poses every ``probe`` metres are tested first: a colliding pose lies in the swept area of
    its motion, so this only finds, cheaply, the collisions the motion checks would find.
    """
    for full in range(2):
        px, py, pyaw = x, y, yaw
        for i in range(kinds.shape[0]):
            if abs(lens[i]) <= TINY_PIECE:
                continue
            kappa = kinds[i] / radius
            m = max(1, int(math.ceil(abs(lens[i]) / (step if full else probe) - 1e-12)))
            ds = lens[i] / m
            for _ in range(m):
                if full and not motion_free(model, px, py, pyaw, kappa, ds):
                    return False
                px, py, pyaw = arc_step(px, py, pyaw, kappa, ds)
                if not full and not pose_free(model, px, py, pyaw):
                    return False
    return True


@njit(cache=True)
def word_motions(kinds, lens, radius: float, step: float) -> tuple[np.ndarray, np.ndarray]:
    """A word's pieces as motions of at most ``step``: each piece split into ``ceil(|len| / step)``
    equal motions. Returns (curvatures, signed lengths), one per motion; tiny pieces are dropped."""
    m = np.zeros(len(kinds), dtype=np.int64)
    for p in range(len(kinds)):
        if abs(lens[p]) > TINY_PIECE:
            m[p] = max(1, math.ceil(abs(lens[p]) / step - 1e-12))
    kap, ds = np.empty(m.sum()), np.empty(m.sum())
    q = 0
    for p in range(len(kinds)):
        for _ in range(m[p]):
            kap[q], ds[q] = kinds[p] / radius, lens[p] / m[p]
            q += 1
    return kap, ds


@dataclass(frozen=True)
class RSPath:
    """One Reeds-Shepp word at a given radius.

    Attributes
    ----------
    kinds : tuple of int
        +1 left arc, 0 straight, -1 right arc, per piece.
    lengths : tuple of float
        Signed arc lengths of the pieces [m]; negative pieces are driven in reverse.
    radius : float
        Turning radius of the arcs [m].
    """

    kinds: tuple[int, ...]
    lengths: tuple[float, ...]
    radius: float

    @property
    def length(self) -> float:
        """Driven length [m]."""
        return float(sum(abs(s) for s in self.lengths))

    @property
    def cusps(self) -> int:
        """Number of gear changes between pieces of non-zero length."""
        signs = [1 if s > 0 else -1 for s in self.lengths if s != 0.0]
        return sum(1 for a, b in zip(signs, signs[1:], strict=False) if a != b)

    @property
    def curvatures(self) -> tuple[float, ...]:
        """Signed curvature of each piece [1/m] (positive turns left driving forward)."""
        return tuple(k / self.radius for k in self.kinds)

    def end(self, start: np.ndarray) -> np.ndarray:
        """The pose reached by driving the pieces from ``start`` exactly."""
        x, y, yaw = (float(v) for v in start)
        for kappa, s in zip(self.curvatures, self.lengths, strict=True):
            x, y, yaw = arc_step(x, y, yaw, kappa, s)
        return np.array([x, y, yaw])


def all_paths(start: np.ndarray, goal: np.ndarray, radius: float) -> list[RSPath]:
    """Every Reeds-Shepp candidate from ``start`` to ``goal``, shortest first.

    Pieces shorter than 1e-9 m are dropped. Ties keep the order the words were solved in, so the
    result is deterministic.

    Examples
    --------
    >>> import numpy as np
    >>> paths = all_paths(np.zeros(3), np.array([3.0, 0.0, 0.0]), radius=4.5)
    >>> round(paths[0].length, 9), paths[0].kinds
    (3.0, (0,))
    """
    if not radius > 0:
        raise ValueError(f"radius: must be positive, got {radius!r}")
    kinds, lens, npieces = rs_words(*(float(v) for v in start), *(float(v) for v in goal), float(radius))
    out = []
    for k, s, n in zip(kinds, lens, npieces, strict=True):
        keep = [i for i in range(int(n)) if abs(s[i]) > TINY_PIECE]
        out.append(RSPath(tuple(int(k[i]) for i in keep), tuple(float(s[i]) for i in keep), float(radius)))
    return sorted(out, key=lambda p: p.length)


def shortest_path(start: np.ndarray, goal: np.ndarray, radius: float) -> RSPath:
    """The shortest Reeds-Shepp path from ``start`` to ``goal``."""
    return all_paths(start, goal, radius)[0]
