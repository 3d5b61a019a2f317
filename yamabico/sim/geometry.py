"""Exact 2D geometry of the world: rays, beams and a disc sweeping along a path.

Everything is closed-form (no grid, no time step): a ray against a segment is a
2x2 linear solve, a sonar beam is the nearest point of each wall clipped to the
beam's wedge, and a disc moving along a straight line or a circular arc first
touches a wall where its centre's path enters the wall's *capsule* (the points
within one radius of the segment: two offset lines and two end circles).
Lengths are metres, angles radians (0 = +x, counter-clockwise).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

EPS = 1e-9  # [m] tolerance of "on the boundary"
TAU = 2.0 * math.pi


@dataclass(frozen=True, slots=True)
class Segment:
    """A wall segment from (x1, y1) to (x2, y2) [m]."""

    x1: float
    y1: float
    x2: float
    y2: float

    @property
    def length(self) -> float:
        """The segment's length [m]."""
        return math.hypot(self.x2 - self.x1, self.y2 - self.y1)


@dataclass(frozen=True, slots=True)
class Circle:
    """A circle (disc) with centre (x, y) and radius r [m]."""

    x: float
    y: float
    r: float

    def contains(self, x: float, y: float) -> bool:
        """True when (x, y) is strictly inside the circle."""
        return math.hypot(x - self.x, y - self.y) < self.r


def wrap_angle(a: float) -> float:
    """The angle ``a`` brought into [-pi, pi)."""
    return (a + math.pi) % TAU - math.pi


def segment_distance(px: float, py: float, s: Segment) -> float:
    """Distance from point (px, py) to segment ``s`` [m]."""
    cx, cy = closest_point(px, py, s)
    return math.hypot(px - cx, py - cy)


def closest_point(px: float, py: float, s: Segment) -> tuple[float, float]:
    """The point of segment ``s`` nearest to (px, py)."""
    ex, ey = s.x2 - s.x1, s.y2 - s.y1
    ee = ex * ex + ey * ey
    u = 0.0 if ee == 0.0 else ((px - s.x1) * ex + (py - s.y1) * ey) / ee
    u = min(1.0, max(0.0, u))
    return s.x1 + u * ex, s.y1 + u * ey


def wall_clearance(px: float, py: float, walls: Iterable[Segment]) -> float:
    """Distance from (px, py) to the nearest wall [m] (inf when there is none)."""
    return min((segment_distance(px, py, s) for s in walls), default=math.inf)


def cast_ray(
    ox: float, oy: float, angle: float, walls: Iterable[Segment], max_range: float = math.inf
) -> float | None:
    """Distance along the ray from (ox, oy) at ``angle`` to the first wall, or None."""
    dx, dy = math.cos(angle), math.sin(angle)
    best = max_range
    hit = False
    for s in walls:
        ex, ey = s.x2 - s.x1, s.y2 - s.y1
        denom = dx * ey - dy * ex
        if abs(denom) < 1e-15:
            continue  # parallel: a grazing ray does not echo
        ax, ay = s.x1 - ox, s.y1 - oy
        t = (ax * ey - ay * ex) / denom
        u = (ax * dy - ay * dx) / denom
        if t >= 0.0 and -EPS <= u <= 1.0 + EPS and t <= best:
            best, hit = t, True
    return best if hit else None


def _ray_circle(ox: float, oy: float, dx: float, dy: float, c: Circle) -> float | None:
    """First t >= 0 where o + t*d (|d| = 1) meets circle ``c``; 0 when o is inside."""
    fx, fy = ox - c.x, oy - c.y
    cc = fx * fx + fy * fy - c.r * c.r
    if cc <= 0.0:
        return 0.0
    b = fx * dx + fy * dy
    disc = b * b - cc
    if disc < 0.0 or b > 0.0:
        return None
    return -b - math.sqrt(disc)


def beam_range(
    ox: float,
    oy: float,
    heading: float,
    half_width: float,
    walls: Iterable[Segment],
    discs: Iterable[Circle] = (),
    max_range: float = math.inf,
) -> float | None:
    """Distance from (ox, oy) to the nearest wall or disc inside a beam, or None.

    The beam is the wedge of half-angle ``half_width`` (< pi/2) around ``heading``:
    an ultrasonic transducer hears the first echo from anything inside its cone.
    """
    lx, ly = math.cos(heading + half_width), math.sin(heading + half_width)
    rx, ry = math.cos(heading - half_width), math.sin(heading - half_width)
    best = math.inf
    for s in walls:
        d = _wedge_segment_distance(ox, oy, lx, ly, rx, ry, s)
        if d is not None and d < best:
            best = d
    cx, cy = math.cos(heading), math.sin(heading)
    cos_hw = math.cos(half_width)
    for c in discs:
        vx, vy = c.x - ox, c.y - oy
        dist = math.hypot(vx, vy)
        if dist <= c.r:
            return 0.0
        if (vx * cx + vy * cy) >= dist * cos_hw:
            d = dist - c.r  # the centre is inside the wedge: the nearest point faces us
        else:
            hits = [h for h in (_ray_circle(ox, oy, lx, ly, c), _ray_circle(ox, oy, rx, ry, c))]
            found = [h for h in hits if h is not None]
            if not found:
                continue
            d = min(found)
        best = min(best, d)
    return best if best <= max_range and not math.isinf(best) else None


def _wedge_segment_distance(
    ox: float, oy: float, lx: float, ly: float, rx: float, ry: float, s: Segment
) -> float | None:
    """Distance from the apex to the part of ``s`` inside the wedge (edges l and r)."""
    ax, ay = s.x1 - ox, s.y1 - oy
    ex, ey = s.x2 - s.x1, s.y2 - s.y1
    lo, hi = 0.0, 1.0
    # Inside the wedge: cross(r, p) >= 0 and cross(p, l) >= 0, with p = a + u*e.
    for f0, f1 in (
        (rx * ay - ry * ax, rx * ey - ry * ex),
        (ax * ly - ay * lx, ex * ly - ey * lx),
    ):
        if abs(f1) < 1e-15:
            if f0 < 0.0:
                return None
            continue
        u = -f0 / f1
        if f1 > 0.0:
            lo = max(lo, u)
        else:
            hi = min(hi, u)
        if lo > hi:
            return None
    px, py = ax + lo * ex, ay + lo * ey
    qx, qy = ax + hi * ex, ay + hi * ey
    # Distance from the origin to the clipped piece [p, q].
    wx, wy = qx - px, qy - py
    ww = wx * wx + wy * wy
    u = 0.0 if ww == 0.0 else min(1.0, max(0.0, -(px * wx + py * wy) / ww))
    return math.hypot(px + u * wx, py + u * wy)


# -- a disc sweeping along a path ------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Path:
    """The centre's path during one motion: a straight line or a circular arc.

    A straight path starts at (x, y) with heading ``theta``; an arc turns with
    ``sigma`` = +1 (counter-clockwise, left) or -1 (right) on radius ``radius``.
    ``length`` [m] may be ``inf`` for an endless straight walk.
    """

    x: float
    y: float
    theta: float
    length: float
    radius: float = math.inf  # inf: straight
    sigma: int = 1

    @property
    def straight(self) -> bool:
        """True for a straight path."""
        return math.isinf(self.radius)

    def centre(self) -> tuple[float, float]:
        """The centre of the arc (only for arcs)."""
        r, s = self.radius, self.sigma
        return self.x - s * r * math.sin(self.theta), self.y + s * r * math.cos(self.theta)

    def point(self, s_m: float) -> tuple[float, float, float]:
        """Position and heading after ``s_m`` metres along the path."""
        if self.straight:
            c, sn = math.cos(self.theta), math.sin(self.theta)
            return self.x + s_m * c, self.y + s_m * sn, self.theta
        cx, cy = self.centre()
        phi = self.theta + self.sigma * s_m / self.radius
        r = self.sigma * self.radius
        return cx + r * math.sin(phi), cy - r * math.cos(phi), phi

    def _param_of(self, qx: float, qy: float) -> float:
        """Path length from the start to the point (qx, qy) lying on the path's line/circle."""
        if self.straight:
            return (qx - self.x) * math.cos(self.theta) + (qy - self.y) * math.sin(self.theta)
        cx, cy = self.centre()
        a0 = math.atan2(self.y - cy, self.x - cx)
        a1 = math.atan2(qy - cy, qx - cx)
        sweep = ((a1 - a0) * self.sigma) % TAU
        return sweep * self.radius

    def hits_line(
        self, px: float, py: float, dx: float, dy: float
    ) -> list[tuple[float, float, float]]:
        """Points (s, x, y) where the path meets the infinite line p + t*d (|d| = 1)."""
        out: list[tuple[float, float, float]] = []
        if self.straight:
            hx, hy = math.cos(self.theta), math.sin(self.theta)
            denom = hx * dy - hy * dx
            if abs(denom) < 1e-15:
                return out
            ax, ay = px - self.x, py - self.y
            s = (ax * dy - ay * dx) / denom
            out.append((s, self.x + s * hx, self.y + s * hy))
            return out
        cx, cy = self.centre()
        # Foot of the perpendicular from the circle's centre to the line.
        t0 = (cx - px) * dx + (cy - py) * dy
        fx, fy = px + t0 * dx, py + t0 * dy
        h2 = self.radius * self.radius - ((cx - fx) ** 2 + (cy - fy) ** 2)
        if h2 < 0.0:
            return out
        h = math.sqrt(h2)
        for sgn in (-1.0, 1.0):
            qx, qy = fx + sgn * h * dx, fy + sgn * h * dy
            out.append((self._param_of(qx, qy), qx, qy))
        return out

    def hits_circle(self, c: Circle) -> list[tuple[float, float, float]]:
        """Points (s, x, y) where the path meets circle ``c``."""
        out: list[tuple[float, float, float]] = []
        if self.straight:
            hx, hy = math.cos(self.theta), math.sin(self.theta)
            fx, fy = self.x - c.x, self.y - c.y
            b = fx * hx + fy * hy
            disc = b * b - (fx * fx + fy * fy - c.r * c.r)
            if disc < 0.0:
                return out
            root = math.sqrt(disc)
            for s in (-b - root, -b + root):
                out.append((s, self.x + s * hx, self.y + s * hy))
            return out
        cx, cy = self.centre()
        d = math.hypot(c.x - cx, c.y - cy)
        r0, r1 = self.radius, c.r
        if d == 0.0 or d > r0 + r1 or d < abs(r0 - r1):
            return out
        a = (r0 * r0 - r1 * r1 + d * d) / (2.0 * d)
        h = math.sqrt(max(0.0, r0 * r0 - a * a))
        ux, uy = (c.x - cx) / d, (c.y - cy) / d
        mx, my = cx + a * ux, cy + a * uy
        for sgn in (-1.0, 1.0):
            qx, qy = mx - sgn * h * uy, my + sgn * h * ux
            out.append((self._param_of(qx, qy), qx, qy))
        return out


def _entering(path: Path, s: float, gx: float, gy: float) -> bool:
    """True when the path at ``s`` moves against the outward direction (gx, gy)."""
    _, _, heading = path.point(s)
    return math.cos(heading) * gx + math.sin(heading) * gy < 0.0


def first_contact(path: Path, r: float, walls: Sequence[Segment]) -> float | None:
    """Path length at which a disc of radius ``r`` on ``path`` first touches a wall.

    Returns None when it never does within ``path.length``. A disc already in
    contact may move away or along the wall, but not into it (0 is returned).
    """
    best = math.inf
    for w in walls:
        ex, ey = w.x2 - w.x1, w.y2 - w.y1
        length = math.hypot(ex, ey)
        candidates: list[tuple[float, float, float, float, float]] = []  # s, x, y, gx, gy
        if length > 0.0:
            dx, dy = ex / length, ey / length
            nx, ny = -dy, dx
            for side in (-1.0, 1.0):
                ox, oy = w.x1 + side * r * nx, w.y1 + side * r * ny
                for s, qx, qy in path.hits_line(ox, oy, dx, dy):
                    u = (qx - w.x1) * dx + (qy - w.y1) * dy
                    if -EPS <= u <= length + EPS:
                        candidates.append((s, qx, qy, side * nx, side * ny))
        for cx, cy in ((w.x1, w.y1), (w.x2, w.y2)):
            for s, qx, qy in path.hits_circle(Circle(cx, cy, r)):
                candidates.append((s, qx, qy, qx - cx, qy - cy))
        for s, _qx, _qy, gx, gy in candidates:
            if -EPS <= s < best and s <= path.length + EPS and _entering(path, max(s, 0.0), gx, gy):
                best = max(s, 0.0)
    return None if math.isinf(best) else best


def first_entry(path: Path, target: Circle) -> float | None:
    """Path length at which the path's point first enters ``target``, or None."""
    if target.contains(path.x, path.y):
        return 0.0
    best = math.inf
    for s, qx, qy in path.hits_circle(target):
        if (
            0.0 <= s < best
            and s <= path.length
            and _entering(path, s, qx - target.x, qy - target.y)
        ):
            best = s
    return None if math.isinf(best) else best
