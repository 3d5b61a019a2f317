"""Analytic locomotion: straight lines and arcs, exact turns, contact stops."""

from __future__ import annotations

import math

from yamabico.sim.geometry import Segment
from yamabico.sim.locomotion import (
    ROBOT_RADIUS_M,
    Pose,
    contact_time_us,
    pose_at,
    straight,
    turn,
)

START = Pose(0.0, 0.0, 0.0)


def test_straight_walk_is_exact() -> None:
    p = pose_at(START, straight(0.3, None), 2_000_000)
    assert math.isclose(p.x, 0.6) and p.y == 0.0 and p.theta == 0.0


def test_finite_commands_stop_at_their_end() -> None:
    p = pose_at(START, straight(0.3, 1.0), 10_000_000)
    assert math.isclose(p.x, 1.0, abs_tol=1e-6)


def test_turn_changes_the_heading_by_exactly_the_angle() -> None:
    for angle in (math.pi / 2, -math.pi / 2, math.pi, math.radians(7.3)):
        for radius in (0.0, 0.5):
            m = turn(angle, radius, 0.3)
            assert m.duration_us is not None
            end = pose_at(START, m, m.duration_us)
            assert math.isclose(end.theta, math.remainder(angle, 2 * math.pi), abs_tol=1e-12) or (
                math.isclose(abs(end.theta), math.pi) and math.isclose(abs(angle), math.pi)
            )


def test_an_arc_ends_where_the_circle_says() -> None:
    m = turn(math.pi / 2, 1.0, 0.3)
    end = pose_at(START, m, m.duration_us or 0)
    assert math.isclose(end.x, 1.0, abs_tol=1e-9) and math.isclose(end.y, 1.0, abs_tol=1e-9)


def test_a_spin_on_the_spot_does_not_move_the_centre() -> None:
    m = turn(math.pi, 0.0, 0.3)
    end = pose_at(Pose(1.0, 2.0, 0.3), m, 500_000)
    assert (end.x, end.y) == (1.0, 2.0)


def test_contact_stops_the_robot_at_its_radius_from_the_wall() -> None:
    wall = [Segment(2.0, -1.0, 2.0, 1.0)]
    m = straight(0.3, None)
    t = contact_time_us(START, m, wall)
    assert t is not None
    stop = pose_at(START, m, t)
    assert 0 <= (2.0 - stop.x) - ROBOT_RADIUS_M < 1e-6  # touching, never through
    assert contact_time_us(START, straight(0.3, 1.0), wall) is None  # stops short
    assert contact_time_us(START, turn(math.pi, 0.0, 0.3), wall) is None  # spins in place
