"""Where the robot can go: the free space of its disc among the walls, on a grid.

Discussion: the robot is a disc of radius ``r`` whose centre may be anywhere at
a distance of at least ``r`` from every wall (the configuration space of a disc
is the plane minus the walls grown by ``r``). The centre's free space is sampled
on a square grid of step ``step_m``; two free cells are joined when they touch
(8-neighbourhood). A flood fill from the start's cell then says which points the
centre can reach, without running the robot:

the exit is *reachable* when a reached cell centre lies inside the exit circle
(the run ends, reason ``exit``, when the centre enters it: ``devices.py``). The
grid covers the walls' bounding box with a margin of one diameter, so a way
around the outside of open walls counts too.

Moving obstacles are ignored (they move on). A corridor narrower than the
robot's diameter plus about one grid step may be reported closed, so the step
defaults to a small fraction of the radius.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from yamabico.sim.geometry import Circle, Segment

#: Grid step as a fraction of the robot's radius.
STEP_PER_RADIUS = 0.25
#: The grid never has more cells than this (a huge world gets a coarser step).
MAX_CELLS = 400_000


@dataclass(frozen=True, slots=True)
class Reach:
    """What the flood fill from the start found."""

    start_free: bool  # the start is at least one radius from every wall
    exit_reachable: bool | None  # None when there is no exit
    step_m: float


def clearance_grid(
    walls: tuple[Segment, ...], xs: npt.NDArray[np.float64], ys: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """Distance from each grid point ``(xs[i], ys[j])`` to the nearest wall [m]."""
    px, py = np.meshgrid(xs, ys, indexing="ij")
    best = np.full(px.shape, np.inf)
    for s in walls:
        ex, ey = s.x2 - s.x1, s.y2 - s.y1
        ee = ex * ex + ey * ey
        if ee == 0.0:
            u = np.zeros_like(px)
        else:
            u = np.clip(((px - s.x1) * ex + (py - s.y1) * ey) / ee, 0.0, 1.0)
        d = np.hypot(px - (s.x1 + u * ex), py - (s.y1 + u * ey))
        np.minimum(best, d, out=best)
    return best


def reach(
    walls: tuple[Segment, ...],
    start: tuple[float, float],
    radius_m: float,
    exit_circle: Circle | None = None,
    *,
    step_m: float | None = None,
) -> Reach:
    """Flood-fill the free space of a disc of ``radius_m`` from ``start``."""
    sx, sy = start
    xs_all = [sx] + [v for s in walls for v in (s.x1, s.x2)]
    ys_all = [sy] + [v for s in walls for v in (s.y1, s.y2)]
    margin = 2 * radius_m
    x0, x1 = min(xs_all) - margin, max(xs_all) + margin
    y0, y1 = min(ys_all) - margin, max(ys_all) + margin
    step = step_m if step_m is not None else radius_m * STEP_PER_RADIUS
    step = max(step, ((x1 - x0) * (y1 - y0) / MAX_CELLS) ** 0.5)
    xs = np.arange(x0, x1 + step, step)
    ys = np.arange(y0, y1 + step, step)
    free = clearance_grid(walls, xs, ys) >= radius_m
    start_free = float(clearance_grid(walls, np.array([sx]), np.array([sy]))[0, 0]) >= radius_m
    nx_, ny_ = free.shape
    i0 = min(max(round((sx - x0) / step), 0), nx_ - 1)
    j0 = min(max(round((sy - y0) / step), 0), ny_ - 1)
    seen = np.zeros_like(free)
    if free[i0, j0]:
        seen[i0, j0] = True
        queue = deque([(i0, j0)])
        while queue:
            i, j = queue.popleft()
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    a, b = i + di, j + dj
                    if 0 <= a < nx_ and 0 <= b < ny_ and free[a, b] and not seen[a, b]:
                        seen[a, b] = True
                        queue.append((a, b))
    exit_reachable = None
    if exit_circle is not None:
        px, py = np.meshgrid(xs, ys, indexing="ij")
        inside = np.hypot(px - exit_circle.x, py - exit_circle.y) < exit_circle.r
        exit_reachable = bool(np.any(seen & inside))
    return Reach(start_free, exit_reachable, step)
