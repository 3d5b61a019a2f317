"""The robot's world: wall segments, an optional exit circle and moving obstacles."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from yamabico.sim.geometry import Circle, Segment, wall_clearance

US = 1_000_000


@dataclass(frozen=True, slots=True)
class MovingObstacle:
    """A disc moving along a polyline at a constant speed (a person walking by).

    It starts at ``path[0]`` at ``start_s`` and walks to the last point; with
    ``mode = "bounce"`` it walks back and forth, with ``"once"`` it stays at the end.
    It does not look where it goes: it follows its path whatever the robot does.
    """

    radius: float  # [m]
    path: tuple[tuple[float, float], ...]
    speed: float  # [m/s]
    start_s: float = 0.0  # [s]
    mode: str = "once"

    def _legs(self) -> list[float]:
        return [
            math.hypot(b[0] - a[0], b[1] - a[1])
            for a, b in zip(self.path, self.path[1:], strict=False)
        ]

    def position(self, t_us: int) -> tuple[float, float]:
        """Centre of the obstacle at virtual time ``t_us``."""
        legs = self._legs()
        total = sum(legs)
        travelled = max(0.0, (t_us / US - self.start_s)) * self.speed
        if total <= 0.0:
            return self.path[0]
        if self.mode == "bounce":
            travelled %= 2.0 * total
            if travelled > total:
                travelled = 2.0 * total - travelled
        else:
            travelled = min(travelled, total)
        for (a, b), leg in zip(zip(self.path, self.path[1:], strict=False), legs, strict=True):
            if travelled <= leg and leg > 0.0:
                f = travelled / leg
                return a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])
            travelled -= leg
        return self.path[-1]

    def disc(self, t_us: int) -> Circle:
        """The obstacle as a disc at ``t_us``."""
        x, y = self.position(t_us)
        return Circle(x, y, self.radius)


@dataclass(frozen=True, slots=True)
class World:
    """Walls [m], an optional exit circle and moving obstacles."""

    walls: tuple[Segment, ...]
    exit: Circle | None = None
    obstacles: tuple[MovingObstacle, ...] = field(default_factory=tuple)

    def discs(self, t_us: int) -> list[Circle]:
        """The obstacles as discs at ``t_us``."""
        return [o.disc(t_us) for o in self.obstacles]

    def clearance(self, x: float, y: float) -> float:
        """Distance from (x, y) to the nearest wall [m]."""
        return wall_clearance(x, y, self.walls)

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the walls."""
        xs = [v for s in self.walls for v in (s.x1, s.x2)] or [0.0]
        ys = [v for s in self.walls for v in (s.y1, s.y2)] or [0.0]
        return min(xs), min(ys), max(xs), max(ys)


def walls_from_lists(rows: Sequence[Sequence[float]]) -> tuple[Segment, ...]:
    """Segments from ``[[x1, y1, x2, y2], ...]``."""
    return tuple(Segment(float(r[0]), float(r[1]), float(r[2]), float(r[3])) for r in rows)
