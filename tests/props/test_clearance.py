"""The grid of candidate walls gives exactly the distance of trying every wall."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from yamabico.props.clearance import Walls, nearest_wall, segment

coord = st.floats(-3.0, 3.0, allow_nan=False).map(lambda v: round(v, 3))
wall = st.lists(coord, min_size=4, max_size=4)
# Points on and around the walls, on cell borders (multiples of 0.1) and outside the box.
point = st.one_of(
    st.floats(-4.0, 4.0, allow_nan=False),
    st.integers(-40, 40).map(lambda i: i / 10),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e9]),
)


@settings(max_examples=400, deadline=None)
@given(walls=st.lists(wall, min_size=1, max_size=12), points=st.lists(st.tuples(point, point)))
def test_the_grid_gives_the_same_float_as_every_wall(
    walls: list[list[float]], points: list[tuple[float, float]]
) -> None:
    segs = [segment(w) for w in walls]
    grid = Walls(segs)
    for px, py in points:
        got, want = grid.nearest(px, py), nearest_wall(px, py, segs)
        assert got == want or (math.isnan(got) and math.isnan(want))


def test_a_cell_keeps_every_wall_that_can_be_the_nearest() -> None:
    # Two parallel walls; the cell's centre (5.5, 0.5) is nearer the upper one, the point
    # (5.2, 0.05) the lower one: a cell that kept only the wall nearest its centre would
    # answer 0.13.
    segs = [segment([0, 0, 10, 0]), segment([0, 0.18, 10, 0.18])]
    grid = Walls(segs, cell=1.0)
    assert grid.nearest(5.2, 0.05) == nearest_wall(5.2, 0.05, segs) == 0.05


def test_no_walls_is_infinitely_far() -> None:
    assert Walls([]).nearest(1.0, 2.0) == math.inf
    assert not Walls([])
