"""Hypothesis strategies for simply connected mazes on the 2 m grid."""

from __future__ import annotations

import random

from hypothesis import strategies as st

from yamabico.sim.maze import generate, scenario_text


@st.composite
def maze_scenarios(draw: st.DrawFn, max_cells: int = 5) -> str:
    """A scenario TOML: a random spanning-tree maze, start and exit in different cells."""
    cols = draw(st.integers(2, max_cells))
    rows = draw(st.integers(2, max_cells))
    maze = generate(cols, rows, random.Random(draw(st.integers(0, 2**32 - 1))))
    cells = [(i, j) for i in range(cols) for j in range(rows)]
    start = draw(st.sampled_from(cells))
    exit_cell = draw(st.sampled_from([c for c in cells if c != start]))
    heading = draw(st.floats(-180, 180, allow_nan=False))
    dx = draw(st.floats(-0.15, 0.15, allow_nan=False))
    dy = draw(st.floats(-0.15, 0.15, allow_nan=False))
    return scenario_text(
        maze,
        name="generated",
        start=start,
        exit_cell=exit_cell,
        heading_deg=heading,
        duration_s=3000,
        offset=(dx, dy),
    )
