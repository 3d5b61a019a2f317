"""WALW escapes any simply connected maze on the 2 m grid without touching a wall."""

from __future__ import annotations

import random

from hypothesis import HealthCheck, given, settings

from tests.sim.helpers import run_scenario
from tests.sim.strategies import maze_scenarios
from yamabico.sim.maze import generate, scenario_text
from yamabico.sim.scenario import load_text

CLEARANCE_M = 0.45  # centre to wall: the radius (0.2 m) plus a margin of 25 cm


def test_generated_mazes_are_spanning_trees() -> None:
    m = generate(5, 4, random.Random(3))
    assert len(m.passages) == 5 * 4 - 1  # a tree: cells - 1 passages
    seen, todo = {(0, 0)}, [(0, 0)]
    while todo:
        a = todo.pop()
        for b in [(a[0] + 1, a[1]), (a[0] - 1, a[1]), (a[0], a[1] + 1), (a[0], a[1] - 1)]:
            if b not in seen and m.is_open(a, b):
                seen.add(b)
                todo.append(b)
    assert len(seen) == 20


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(maze_scenarios())
def test_walw_escapes_generated_mazes_without_touching_a_wall(text: str) -> None:
    result = run_scenario(load_text(text, "generated maze"))
    assert result.reason == "exit"
    assert not [m for m in result.motions() if m.command == "contact"]
    assert result.min_clearance() > CLEARANCE_M


def test_the_clearance_check_fails_on_a_robot_told_to_hug_the_wall() -> None:
    """Planted fault: WALW told to keep 10 cm from the left wall and turn 5 cm from the front."""
    text = scenario_text(
        generate(3, 3, random.Random(0)),
        name="planted",
        start=(0, 0),
        exit_cell=(2, 2),
        heading_deg=90,
        duration_s=120,
    )
    text += "\n[processes.WALW]\nparams = { wall_cm = 10, front_cm = 5 }\n"
    result = run_scenario(load_text(text, "planted"))
    contacts = [m for m in result.motions() if m.command == "contact"]
    assert contacts or result.min_clearance() <= CLEARANCE_M
