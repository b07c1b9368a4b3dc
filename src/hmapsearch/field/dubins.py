r"""Dubins paths: the shortest curve of bounded curvature between two poses (Dubins 1957).

A pose is ``(x, y, θ)``, ``θ`` in radians counter-clockwise from ``+x``. A vehicle that only
flies forward and turns at radius ``r`` or wider goes from one pose to another shortest along
one of six *words* of three segments, each a left arc ``L``, a right arc ``R`` or a straight
``S``: ``LSL``, ``RSR``, ``LSR``, ``RSL``, ``RLR``, ``LRL`` (Shkel and Lumelsky 2001, whose
normalised formulae are used here: distances in units of ``r``, the start rotated so that
the goal lies on ``+x``). Every word that exists for the two poses is solved, flown (its end
computed by integrating its segments) and kept only when it reaches the goal; the shortest is
returned. The ``dubins`` package on PyPI (1.0.1, 2018) does not build on Python 3.11 (its
generated C includes ``longintrepr.h``), hence this small module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * math.pi
WORDS = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")


def _mod(a: float) -> float:
    return a % TWO_PI


@dataclass(frozen=True, slots=True)
class DubinsPath:
    """A Dubins path from ``start`` at radius ``r``.

    Attributes:
        start: ``(x, y, θ)``.
        r: The turn radius (m).
        word: Three letters of ``L``, ``R``, ``S``.
        lengths: The three segments' lengths (m): arcs ``r · angle``, the straight its length.
    """

    start: tuple[float, float, float]
    r: float
    word: str
    lengths: tuple[float, float, float]

    @property
    def length(self) -> float:
        return float(sum(self.lengths))

    def pose_at(self, s: float) -> tuple[float, float, float]:
        """The pose after flying ``s`` metres along the path (clipped to its ends)."""
        x, y, th = self.start
        s = min(max(float(s), 0.0), self.length)
        for kind, seg in zip(self.word, self.lengths, strict=True):
            d = min(s, seg)
            x, y, th = advance((x, y, th), kind, d, self.r)
            s -= d
            if s <= 0.0:
                break
        return x, y, th

    def arcs(self) -> list[tuple[str, float, float, tuple[float, float, float]]]:
        """The arcs of the path: ``(L or R, offset from the start m, length m, pose at the
        arc's start)``; straight segments and empty arcs are left out."""
        out, pose, s0 = [], self.start, 0.0
        for kind, seg in zip(self.word, self.lengths, strict=True):
            if kind != "S" and seg > 1e-9:
                out.append((kind, s0, seg, pose))
            pose = advance(pose, kind, seg, self.r)
            s0 += seg
        return out

    def sample(self, spacing: float) -> np.ndarray:
        """``(n, 3)`` poses every ``spacing`` metres or closer, both ends included."""
        n = max(2, math.ceil(self.length / spacing) + 1)
        return np.array([self.pose_at(s) for s in np.linspace(0.0, self.length, n)])


def advance(pose: tuple[float, float, float], kind: str, s: float, r: float
            ) -> tuple[float, float, float]:
    """The pose after ``s`` metres of segment ``kind`` (``L``, ``R`` or ``S``) at radius
    ``r``."""
    x, y, th = pose
    if kind == "S":
        return x + s * math.cos(th), y + s * math.sin(th), th
    sign = 1.0 if kind == "L" else -1.0
    dth = sign * s / r
    # the centre of the turn lies r to the left (L) or right (R) of the heading
    cx, cy = x - sign * r * math.sin(th), y + sign * r * math.cos(th)
    th2 = th + dth
    return cx + sign * r * math.sin(th2), cy - sign * r * math.cos(th2), th2


def _root(p2: float) -> float | None:
    """``sqrt(p2)``, a rounding error below 0 taken as 0 (a path with no straight); ``None``
    when the word does not exist."""
    return math.sqrt(max(p2, 0.0)) if p2 >= -1e-9 else None


def _acos(x: float) -> float | None:
    return math.acos(min(max(x, -1.0), 1.0)) if abs(x) <= 1.0 + 1e-9 else None


def _words(a: float, b: float, d: float) -> dict[str, tuple[float, float, float]]:
    """The normalised ``(t, p, q)`` of every word that exists (Shkel and Lumelsky 2001):
    arcs as angles, the straight in units of ``r``."""
    sa, sb, ca, cb = math.sin(a), math.sin(b), math.cos(a), math.cos(b)
    cab = math.cos(a - b)
    out: dict[str, tuple[float, float, float]] = {}
    p = _root(2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb))
    if p is not None:
        th = math.atan2(cb - ca, d + sa - sb)
        out["LSL"] = (_mod(-a + th), p, _mod(b - th))
    p = _root(2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa))
    if p is not None:
        th = math.atan2(ca - cb, d - sa + sb)
        out["RSR"] = (_mod(a - th), p, _mod(-b + th))
    p = _root(-2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb))
    if p is not None:
        th = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out["LSR"] = (_mod(-a + th), p, _mod(-_mod(b) + th))
    p = _root(-2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb))
    if p is not None:
        th = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out["RSL"] = (_mod(a - th), p, _mod(b - th))
    c = _acos((6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0)
    if c is not None:
        p = _mod(TWO_PI - c)
        t = _mod(a - math.atan2(ca - cb, d - sa + sb) + p / 2.0)
        out["RLR"] = (t, p, _mod(a - b - t + p))
    c = _acos((6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0)
    if c is not None:
        p = _mod(TWO_PI - c)
        t = _mod(-a - math.atan2(ca - cb, d + sa - sb) + p / 2.0)
        out["LRL"] = (t, p, _mod(_mod(b) - a - t + p))
    return out


def candidates(start: tuple[float, float, float], goal: tuple[float, float, float],
               r: float) -> list[DubinsPath]:
    """Every word that joins ``start`` to ``goal`` at radius ``r`` (flown and checked to
    reach the goal), shortest first."""
    if not r > 0.0:
        raise ValueError(f"the turn radius must be > 0, got {r!r}")
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    d = math.hypot(dx, dy) / r
    phi = math.atan2(dy, dx) if d > 0 else 0.0
    a, b = _mod(start[2] - phi), _mod(goal[2] - phi)
    tol = 1e-6 * max(r, math.hypot(dx, dy))
    out = []
    for word, (t, p, q) in _words(a, b, d).items():
        lengths = tuple(float(v * r) for v in (t, p, q))
        path = DubinsPath(start=tuple(map(float, start)), r=float(r), word=word,
                          lengths=lengths)
        x, y, th = path.pose_at(path.length)
        dth = abs((th - goal[2] + math.pi) % TWO_PI - math.pi)
        if math.hypot(x - goal[0], y - goal[1]) <= tol and dth <= 1e-6:
            out.append(path)
    return sorted(out, key=lambda p: (p.length, WORDS.index(p.word)))


def shortest(start: tuple[float, float, float], goal: tuple[float, float, float],
             r: float) -> DubinsPath:
    """The shortest Dubins path from ``start`` to ``goal`` at turn radius ``r``."""
    paths = candidates(start, goal, r)
    if not paths:  # pragma: no cover - every pair of poses has a CSC word
        raise ArithmeticError(f"no Dubins word joins {start} to {goal} at r = {r}")
    return paths[0]
