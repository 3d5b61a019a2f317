"""Scenario findings: what parses but cannot work, each planted and repaired."""

from __future__ import annotations

from yamabico.sim import builtins
from yamabico.sim.sanity import check_scenario
from yamabico.sim.scenario import load_text

OPEN = """
[world]
walls = [[0, 0, 6, 0], [6, 0, 6, 6], [6, 6, 0, 6], [0, 6, 0, 0], [3, 0, 3, 4]]
exit = [5.0, 5.0, 0.6]
[robot]
start = [1.0, 1.0, 90]
"""


def findings(text: str) -> list[str]:
    return check_scenario(load_text(text, "s.toml"))


def test_a_scenario_that_can_work_has_no_finding() -> None:
    assert findings(OPEN) == []
    for name in builtins.names():
        assert check_scenario(builtins.load(name)) == [], name


def test_an_exit_closed_off_by_the_walls() -> None:
    closed = OPEN.replace("[3, 0, 3, 4]", "[3, 0, 3, 6]")
    (finding,) = findings(closed)
    assert "the exit at (5, 5) cannot be reached from the start" in finding
    assert "radius 0.2 m" in finding


def test_the_robot_outside_the_walls() -> None:
    outside = OPEN.replace("start = [1.0, 1.0, 90]", "start = [20.0, 1.0, 90]")
    found = findings(outside)
    assert any("outside the walls" in f and "x 0..6, y 0..6" in f for f in found)


def test_a_pool_of_0_bytes_with_senders() -> None:
    (finding,) = findings(OPEN + "[pus.sonar]\npool_bytes = 0\n")
    assert finding.startswith("pus.sonar.pool_bytes = 0, but SONAR sends from sonar")
    assert "ENOBUF" in finding
    relay = '[kernel]\ndemo = "relay"\n[pus.brain]\npool_bytes = 0\n'
    (finding,) = findings(relay)
    assert "PARENT, LOCAL send from brain" in finding
    assert findings('[kernel]\ndemo = "relay"\n[pus.brain]\npool_bytes = 16\n') == []
