"""The distance from the robot to the nearest wall, exactly, for ``/sim/pose``'s
``clearance`` and ``wall_distance``.

:func:`nearest_wall` tries every wall. :class:`Walls` gives the same number (the same
floating-point value, not an approximation) looking at fewer: the plane is cut into
square cells and, the first time a point falls in a cell, the cell keeps the walls
that can be the nearest to some point of it. For a cell of centre ``c`` and half
diagonal ``r``, and any point ``p`` of it, ``|d(p, w) - d(c, w)| <= r`` for every wall
``w`` (the triangle inequality), so the nearest wall to ``p`` is within
``min_w d(c, w) + 2 r`` of ``c``; a wall farther than that (with a micrometre to spare
for rounding) is never the nearest, and the minimum over the others is the minimum
over all. A point outside the walls' bounding box, or not a finite number, tries
every wall.
"""

from __future__ import annotations

import math
from typing import Final

Segment = tuple[float, float, float, float, float]  # x1, y1, dx, dy, 1 / length^2

#: The side of a cell [m]: a tenth of a metre, a third of the robot's radius.
CELL_M: Final = 0.1
#: What rounding may take from a bound [m], kept as a margin.
_SLACK_M: Final = 1e-6


def segment(wall: list[float]) -> Segment:
    """A wall ``[x1, y1, x2, y2]`` as :func:`nearest_wall` reads it."""
    x1, y1, x2, y2 = (float(v) for v in wall)
    dx, dy = x2 - x1, y2 - y1
    span = dx * dx + dy * dy
    return (x1, y1, dx, dy, 0.0 if span == 0.0 else 1.0 / span)


def nearest_wall(px: float, py: float, walls: list[Segment]) -> float:
    """The exact distance from ``(px, py)`` to the nearest wall segment [m]."""
    best = math.inf
    for x1, y1, dx, dy, inv in walls:  # one loop, no calls: once per pose sample
        u = ((px - x1) * dx + (py - y1) * dy) * inv
        u = 0.0 if u < 0.0 else 1.0 if u > 1.0 else u
        ex, ey = px - x1 - u * dx, py - y1 - u * dy
        d2 = ex * ex + ey * ey
        if d2 < best:
            best = d2
    return math.sqrt(best)


class Walls:
    """A world's walls, with the candidates for the nearest per cell (made when first
    needed): :meth:`nearest` is :func:`nearest_wall` over all of them."""

    def __init__(self, walls: list[Segment], cell: float = CELL_M) -> None:
        self.walls = walls
        self.cell = cell
        if walls:
            xs = [v for x1, _y1, dx, _dy, _inv in walls for v in (x1, x1 + dx)]
            ys = [v for _x1, y1, _dx, dy, _inv in walls for v in (y1, y1 + dy)]
            self.box = (min(xs), min(ys), max(xs), max(ys))
        else:
            self.box = (math.inf, math.inf, -math.inf, -math.inf)
        self._cells: dict[tuple[int, int], list[Segment]] = {}

    def __bool__(self) -> bool:
        return bool(self.walls)

    def nearest(self, px: float, py: float) -> float:
        """The exact distance from ``(px, py)`` to the nearest wall [m]."""
        x0, y0, x1, y1 = self.box
        if not (x0 <= px <= x1 and y0 <= py <= y1):  # outside, or NaN
            return nearest_wall(px, py, self.walls)
        key = (math.floor(px / self.cell), math.floor(py / self.cell))
        near = self._cells.get(key)
        if near is None:
            near = self._cells[key] = self._candidates(*key)
        return nearest_wall(px, py, near)

    def _candidates(self, i: int, j: int) -> list[Segment]:
        """The walls that can be the nearest to some point of cell ``(i, j)``."""
        half = self.cell / 2
        cx, cy = (i * self.cell) + half, (j * self.cell) + half
        reach = 2 * math.hypot(half, half) + _SLACK_M
        dists = [nearest_wall(cx, cy, [w]) for w in self.walls]
        limit = min(dists) + reach
        return [w for w, d in zip(self.walls, dists, strict=True) if d <= limit]
