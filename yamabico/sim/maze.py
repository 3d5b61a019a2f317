"""Simply connected mazes of axis-aligned walls on a square grid (2 m by default).

A maze is a random spanning tree of its cells (a recursive backtracker driven by
a ``random.Random``): every cell is reachable by exactly one path, and every wall
is connected to the outer wall, so a robot that follows one wall with its left
hand visits every cell.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

Cell = tuple[int, int]


@dataclass(frozen=True, slots=True)
class Maze:
    """A maze of ``cols`` x ``rows`` cells of ``cell_m`` metres; ``open`` holds the passages."""

    cols: int
    rows: int
    passages: frozenset[tuple[Cell, Cell]]
    cell_m: float = 2.0

    def centre(self, cell: Cell) -> tuple[float, float]:
        """The centre of a cell [m]."""
        return ((cell[0] + 0.5) * self.cell_m, (cell[1] + 0.5) * self.cell_m)

    def is_open(self, a: Cell, b: Cell) -> bool:
        """True when neighbouring cells ``a`` and ``b`` are joined."""
        return (min(a, b), max(a, b)) in self.passages

    def walls(self) -> list[list[float]]:
        """Wall segments [x1, y1, x2, y2], collinear pieces merged."""
        c = self.cell_m
        out: list[list[float]] = []
        # Horizontal grid lines y = j: a wall piece below cell (i, j) unless open to (i, j-1).
        for j in range(self.rows + 1):
            run: int | None = None
            for i in range(self.cols + 1):
                wall = i < self.cols and (
                    j in (0, self.rows) or not self.is_open((i, j - 1), (i, j))
                )
                if wall and run is None:
                    run = i
                elif not wall and run is not None:
                    out.append([run * c, j * c, i * c, j * c])
                    run = None
        for i in range(self.cols + 1):
            run = None
            for j in range(self.rows + 1):
                wall = j < self.rows and (
                    i in (0, self.cols) or not self.is_open((i - 1, j), (i, j))
                )
                if wall and run is None:
                    run = j
                elif not wall and run is not None:
                    out.append([i * c, run * c, i * c, j * c])
                    run = None
        return out


def generate(cols: int, rows: int, rng: random.Random, cell_m: float = 2.0) -> Maze:
    """A random simply connected maze (recursive backtracker, iterative)."""
    seen = {(0, 0)}
    stack = [(0, 0)]
    passages: set[tuple[Cell, Cell]] = set()
    while stack:
        x, y = stack[-1]
        options = [
            (x + dx, y + dy)
            for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))
            if 0 <= x + dx < cols and 0 <= y + dy < rows and (x + dx, y + dy) not in seen
        ]
        if not options:
            stack.pop()
            continue
        nxt = options[rng.randrange(len(options))]
        passages.add((min((x, y), nxt), max((x, y), nxt)))
        seen.add(nxt)
        stack.append(nxt)
    return Maze(cols, rows, frozenset(passages), cell_m)


def scenario_text(
    maze: Maze,
    *,
    name: str,
    start: Cell,
    exit_cell: Cell,
    heading_deg: float,
    duration_s: float,
    offset: tuple[float, float] = (0.0, 0.0),
    description: str = "",
) -> str:
    """A scenario TOML for ``maze``: start in one cell, the exit circle in another."""
    sx, sy = maze.centre(start)
    ex, ey = maze.centre(exit_cell)
    walls = ",\n".join(f"  [{w[0]:g}, {w[1]:g}, {w[2]:g}, {w[3]:g}]" for w in maze.walls())
    desc = description or f"A {maze.cols} x {maze.rows} maze of 2 m corridors"
    return (
        f'name = "{name}"\n'
        f'description = "{desc}"\n\n'
        f"[run]\nduration_s = {duration_s:g}\n\n"
        f"[world]\nwalls = [\n{walls},\n]\nexit = [{ex:g}, {ey:g}, 0.6]\n\n"
        f"[robot]\nstart = [{sx + offset[0]:g}, {sy + offset[1]:g}, {heading_deg:g}]\n"
    )
