"""The points of a sweep and the order in which they are solved.

A sweep has one or more *axes* (a parameter and its values).  Their points are
the cartesian product of the axes (``--param`` given several times) or, with
``--zip``, the axes read side by side (the i-th value of each).

Distances between points are *scaled*: along a numeric axis the difference of
the values divided by the axis' span (max - min), along an axis of words the
difference of the positions divided by (count - 1); the distance of two points
is the Euclidean norm of those.  A span of 0.05 m in L and one of 0.12 m in w
then weigh the same, whatever the units.

Order: a few seeds are solved cold (the point nearest the schedule's own values,
then points spread over the grid, farthest first); then each pending point
nearest a solved one is solved, warm-started from that nearest solved neighbour.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from .values import format_value, is_number, point_name


@dataclass
class Item:
    """One point of the sweep: its parameter values, overrides, folder, and what became of it."""

    index: int  # position in the sweep's order (row of summary.csv)
    point: dict  # parameter -> value
    coords: tuple  # scaled position on each axis (0..1)
    overrides: dict
    folder: Path
    schedule: object = None  # the loaded Schedule (main process only)
    row: dict | None = None  # the summary row once done
    success: bool = False
    state: str = "pending"  # pending, running, done
    lost: int = 0  # times its worker died under it

    @property
    def value(self):
        """The value of a one-parameter sweep; the point's name (``L=0.4,w=0.12``) otherwise."""
        if len(self.point) == 1:
            return next(iter(self.point.values()))
        return point_name(self.point)

    @property
    def label(self) -> str:
        return ", ".join(f"{k}={format_value(v)}" for k, v in self.point.items())


def _sorted(values: list) -> list:
    return sorted(values) if all(is_number(v) for v in values) else list(values)


def make_points(params: list[str], values: list[list], zipped: bool = False) -> list[dict]:
    """The points of the sweep in order: the cartesian product of the sorted axes, or the axes side by side.

    Raises :class:`InputError` for a parameter given twice, axes of unequal
    lengths under ``zipped`` and points listed more than once.
    """
    if len(params) != len(values):
        raise InputError(f"--param given {len(params)} time(s), --values {len(values)} time(s); "
                         f"expected one --values after each --param")
    dup = sorted({p for p in params if params.count(p) > 1})
    if dup:
        raise InputError(f"--param {', '.join(dup)}: given more than once; expected each parameter once")
    for p, vals in zip(params, values):
        if not vals:
            raise InputError(f"--values of {p}: no values")
    if zipped:
        lengths = {p: len(v) for p, v in zip(params, values)}
        if len(set(lengths.values())) > 1:
            raise InputError("--zip: the --values lists have different lengths ("
                             + ", ".join(f"{p}: {n}" for p, n in lengths.items()) + "); expected equal lengths")
        points = [dict(zip(params, combo)) for combo in zip(*values)]
        if len(params) == 1 or all(is_number(v) for v in values[0]):
            points.sort(key=lambda pt: [pt[p] if is_number(pt[p]) else 0 for p in params])
    else:
        points = [dict(zip(params, combo)) for combo in itertools.product(*(_sorted(v) for v in values))]
    names = [point_name(p) for p in points]
    seen, dups = set(), []
    for n in names:
        if n in seen and n not in dups:
            dups.append(n)
        seen.add(n)
    if dups:
        what = "--values" if len(params) == 1 else "the grid"
        raise InputError(f"{what}: {', '.join(dups)} listed more than once; expected distinct values")
    return points


def scaled_coords(points: list[dict]) -> list[tuple]:
    """Each point's position on each axis scaled to 0..1 (see the module docstring)."""
    if not points:
        return []
    params = list(points[0])
    out = [[] for _ in points]
    for p in params:
        col = [pt[p] for pt in points]
        if all(is_number(v) for v in col):
            lo, hi = min(col), max(col)
            span = float(hi - lo) or 1.0
            scaled = [(float(v) - float(lo)) / span for v in col]
        else:
            order = list(dict.fromkeys(format_value(v) for v in col))
            scaled = [order.index(format_value(v)) / max(1, len(order) - 1) for v in col]
        for row, s in zip(out, scaled):
            row.append(s)
    return [tuple(r) for r in out]


def distance(a: Item, b: Item) -> float:
    """The scaled distance of two points (see the module docstring)."""
    return math.dist(a.coords, b.coords)


def seeds(items: list[Item], jobs: int, anchor: dict | None = None) -> list[Item]:
    """The points solved cold first (none once any point is solved).

    The first is the pending point nearest ``anchor`` (the schedule's own values
    of the swept parameters, which its author presumably solved; numeric ones
    only) or, without one, the middle point; with more than 3 processes,
    ``jobs // 2`` seeds in all, each next the pending point farthest from the
    seeds chosen (each grows its own region).
    """
    pending = [it for it in items if it.state == "pending"]
    if not pending or any(it.success for it in items):
        return []
    k = max(1, min(jobs // 2, len(pending)))
    first = None
    anchor = anchor or {}
    axes = [i for i, p in enumerate(pending[0].point) if is_number(anchor.get(p))
            and all(is_number(it.point[p]) for it in pending)]
    if axes:
        names = list(pending[0].point)

        def gap(it):
            return math.fsum((float(it.point[names[i]]) - float(anchor[names[i]])) ** 2
                             / _span(items, names[i]) ** 2 for i in axes)

        first = min(pending, key=lambda it: (gap(it), it.index))
    else:
        mid = [0.5] * len(pending[0].coords)
        first = min(pending, key=lambda it: (math.dist(it.coords, mid), it.index))
    chosen = [first]
    while len(chosen) < k:
        nxt = max((it for it in pending if it not in chosen),
                  key=lambda it: (min(distance(it, c) for c in chosen), -it.index))
        chosen.append(nxt)
    return chosen


def _span(items, name) -> float:
    col = [float(it.point[name]) for it in items]
    return (max(col) - min(col)) or 1.0


def pick(items: list[Item], warm: bool) -> tuple[Item, Item | None] | None:
    """The next point to solve and the solved neighbour to warm-start it from (None: cold), or None to wait.

    Prefers the pending point nearest a successful one (the frontier grows
    outward from the solved points; a point whose nearer neighbour is still
    running comes after those that have a solved one, but does not wait for it).
    With no success yet, waits while solves run, then tries cold the pending
    point nearest those that failed (or the middle one).  With ``warm`` False
    (``--cold``) never waits: the pending point nearest the grid's centre.
    """
    pending = [it for it in items if it.state == "pending"]
    if not pending:
        return None
    solved = [it for it in items if it.state == "done" and it.success]
    running = [it for it in items if it.state == "running"]
    centre = [0.5] * len(pending[0].coords)
    if not warm:  # every point cold: nothing to wait for
        return min(pending, key=lambda it: (math.dist(it.coords, centre), it.index)), None
    if solved:
        best = None
        for it in pending:
            nb = min(solved, key=lambda s: (distance(it, s), s.index))
            d = distance(it, nb)
            # a pending point whose nearer neighbour is still running waits behind points whose neighbour is solved
            d_run = min((distance(it, r) for r in running), default=math.inf)
            key = (d > d_run + 1e-12, round(d, 12), math.dist(it.coords, centre), it.index)
            if best is None or key < best[0]:
                best = (key, it, nb)
        return best[1], best[2]
    if running:
        return None
    tried = [it for it in items if it.state == "done"]
    if tried:  # next to the points that failed cold (the seeds), the likeliest to be within reach
        return min(pending, key=lambda it: (min(distance(it, t) for t in tried), it.index)), None
    return min(pending, key=lambda it: (math.dist(it.coords, centre), it.index)), None


__all__ = ["Item", "make_points", "scaled_coords", "distance", "seeds", "pick"]
