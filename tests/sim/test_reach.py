"""The robot's disc through the corridors: reachability decided by geometry alone."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from yamabico.sim import builtins
from yamabico.sim.geometry import Circle, Segment
from yamabico.sim.reach import reach

BOX = (Segment(0, 0, 6, 0), Segment(6, 0, 6, 6), Segment(6, 6, 0, 6), Segment(0, 6, 0, 0))
EXIT = Circle(5.0, 5.0, 0.6)


def divider(gap_m: float) -> tuple[Segment, ...]:
    """A wall across the box at x = 3, leaving a gap of ``gap_m`` at the top."""
    return (Segment(3, 0, 3, 6 - gap_m),)


def test_an_open_box_lets_the_robot_reach_the_exit() -> None:
    r = reach(BOX, (1.0, 1.0), 0.2, EXIT)
    assert r.start_free and r.exit_reachable


def test_a_wall_that_closes_the_exit_off_is_found() -> None:
    assert reach(BOX + divider(0.0), (1.0, 1.0), 0.2, EXIT).exit_reachable is False


@pytest.mark.parametrize(("gap", "reachable"), [(0.3, False), (0.39, False), (0.5, True)])
def test_a_gap_narrower_than_the_robot_is_closed(gap: float, reachable: bool) -> None:
    # The disc of radius 0.2 needs a gap of 0.4 m (plus the grid's step).
    assert reach(BOX + divider(gap), (1.0, 1.0), 0.2, EXIT).exit_reachable is reachable


def test_no_exit_means_no_verdict() -> None:
    assert reach(BOX, (1.0, 1.0), 0.2).exit_reachable is None


def test_a_start_touching_a_wall_is_not_free() -> None:
    assert not reach(BOX, (0.1, 3.0), 0.2, EXIT).start_free


def test_every_built_in_exit_is_reachable() -> None:
    for name in builtins.names():
        sc = builtins.load(name)
        if sc.world is None or sc.world.exit is None or sc.start is None:
            continue
        r = reach(sc.world.walls, (sc.start.x, sc.start.y), sc.robot_radius, sc.world.exit)
        assert r.exit_reachable, name


@settings(max_examples=10, deadline=None)
@given(st.floats(0.6, 5.4), st.floats(0.6, 5.4))
def test_in_an_empty_box_every_exit_is_reachable(x: float, y: float) -> None:
    assert reach(BOX, (1.0, 1.0), 0.2, Circle(x, y, 0.3)).exit_reachable


@settings(max_examples=10, deadline=None)
@given(st.floats(3.3, 5.4), st.floats(0.6, 5.4))
def test_behind_a_closed_divider_no_exit_is_reachable(x: float, y: float) -> None:
    assert not reach(BOX + divider(0.0), (1.0, 1.0), 0.2, Circle(x, y, 0.3)).exit_reachable
