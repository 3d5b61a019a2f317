"""Exact geometry: rays, beams, and a disc sweeping along lines and arcs."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from yamabico.sim.geometry import (
    Circle,
    Path,
    Segment,
    beam_range,
    cast_ray,
    first_contact,
    first_entry,
    segment_distance,
)

WALL = Segment(2.0, -1.0, 2.0, 1.0)  # a wall across the +x axis at x = 2


def test_cast_ray_hits_the_wall_in_front_and_misses_behind() -> None:
    assert cast_ray(0, 0, 0.0, [WALL]) == 2.0
    assert cast_ray(0, 0, math.pi, [WALL]) is None
    assert cast_ray(0, 0, 0.0, [WALL], max_range=1.5) is None


def test_beam_sees_the_nearest_point_inside_its_cone() -> None:
    # The wall's perpendicular foot is inside the cone: the range is 2.
    assert math.isclose(beam_range(0, 0, 0.05, math.radians(10), [WALL]) or 0, 2.0)
    # A post just outside a narrow cone is not heard; a wider cone hears it.
    post = Segment(1.0, 0.5, 1.0, 0.5 + 1e-9)
    assert beam_range(0, 0, 0.0, math.radians(10), [post]) is None
    assert beam_range(0, 0, 0.0, math.radians(30), [post]) is not None


def test_beam_hears_a_disc_and_clips_to_max_range() -> None:
    disc = Circle(1.0, 0.0, 0.2)
    assert math.isclose(beam_range(0, 0, 0.0, 0.1, [], [disc]) or 0, 0.8)
    assert beam_range(0, 0, 0.0, 0.1, [], [disc], max_range=0.5) is None
    # The disc's centre is outside the cone, its edge inside: heard along the edge.
    side = Circle(1.0, 0.25, 0.2)
    r = beam_range(0, 0, 0.0, math.radians(5), [], [side])
    assert r is not None and 0.8 < r < 1.1


def test_straight_contact_is_one_radius_before_the_wall() -> None:
    s = first_contact(Path(0, 0, 0.0, math.inf), 0.2, [WALL])
    assert s is not None and math.isclose(s, 1.8)
    assert first_contact(Path(0, 0, math.pi, math.inf), 0.2, [WALL]) is None
    assert first_contact(Path(0, 0, 0.0, 1.0), 0.2, [WALL]) is None  # stops short


def test_a_disc_at_contact_may_leave_but_not_enter() -> None:
    assert first_contact(Path(1.8, 0, math.pi, 1.0), 0.2, [WALL]) is None
    s = first_contact(Path(1.8, 0, 0.0, 1.0), 0.2, [WALL])
    assert s is not None and s < 1e-6


def test_arc_contact_touches_the_end_cap() -> None:
    # A left arc of radius 1 from the origin heading +x ends at (0, 2); a post at (1, 1).
    post = Segment(1.0, 1.0, 1.0, 1.0)
    path = Path(0, 0, 0.0, math.pi, radius=1.0, sigma=1)
    s = first_contact(path, 0.2, [post])
    assert s is not None
    x, y, _ = path.point(s)
    assert math.isclose(math.hypot(x - 1, y - 1), 0.2, abs_tol=1e-9)


def test_first_entry_into_a_circle() -> None:
    s = first_entry(Path(0, 0, 0.0, math.inf), Circle(5, 0, 1))
    assert s is not None and math.isclose(s, 4.0)
    assert first_entry(Path(0, 0, 0.0, 3.0), Circle(5, 0, 1)) is None


coords = st.floats(-3, 3, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    coords,
    coords,
    st.floats(-math.pi, math.pi),
    coords,
    coords,
    coords,
    coords,
    st.sampled_from([math.inf, 0.5, 1.0, 2.5]),
    st.sampled_from([1, -1]),
)
def test_the_swept_disc_never_overlaps_a_wall_before_contact(
    x: float,
    y: float,
    th: float,
    x1: float,
    y1: float,
    x2: float,
    y2: float,
    radius: float,
    sigma: int,
) -> None:
    """Up to the contact the disc stays outside the wall; at it, it touches."""
    r = 0.2
    wall = Segment(x1, y1, x2, y2)
    if segment_distance(x, y, wall) <= r + 1e-6:
        return
    length = 2 * math.pi * radius if not math.isinf(radius) else 8.0
    path = Path(x, y, th, length, radius=radius, sigma=sigma)
    s = first_contact(path, r, [wall])
    end = length if s is None else s
    for k in range(201):
        px, py, _ = path.point(end * k / 200)
        assert segment_distance(px, py, wall) >= r - 1e-7
    if s is not None:
        px, py, _ = path.point(s)
        assert math.isclose(segment_distance(px, py, wall), r, abs_tol=1e-6)
