"""Properties over the simulator's ``/sim/*`` channels are checked on every explored run.

A property on ``/sim/pose`` (the robot's clearance to the walls) needs the
simulator's samples, which a recorded log carries on its channels: the explorer
keeps them during each run, so the verdict is the recorded log's.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.cli.test_explore_cli import run_main
from yamabico.explore import run_once
from yamabico.explore.scenario import scenario_target
from yamabico.props import check, parse
from yamabico.sim.builtins import load
from yamabico.sim.recording import record

DURATION_US = 2_000_000


def _clearance(below_m: float) -> str:
    return f"# id: near-wall\nglobally: no /sim/pose {{clearance < {below_m}}}\n"


@pytest.mark.parametrize(("below_m", "fails"), [(10.0, True), (-1.0, False)])
def test_a_pose_property_has_the_verdict_of_the_recorded_log(
    tmp_path: Path, below_m: float, fails: bool
) -> None:
    props = parse(_clearance(below_m))
    maze = load("maze")
    out = run_once(scenario_target(maze, 0, DURATION_US, props), [], lambda c, i: 0)
    log = tmp_path / "maze.mcap"
    record(maze, 0, log, duration_us=DURATION_US, foxglove=False)
    recorded = check(log, props)
    assert ("property:near-wall" in out.failed) == fails
    assert ("near-wall" in recorded.failed) == fails


def test_explore_fails_on_a_planted_clearance_violation(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    planted = tmp_path / "near.props"
    planted.write_text(_clearance(10.0), encoding="utf-8")  # the robot is never 10 m clear
    repaired = tmp_path / "far.props"
    repaired.write_text(_clearance(-1.0), encoding="utf-8")
    base = ["explore", "maze", "--duration", "2", "--max-deviations", "1", "--max-runs", "3"]
    args = [*base, "--props", str(planted), "--out", str(tmp_path / "ce"), "--json"]
    code, out, _ = run_main(args, capsys)
    assert code == 1, out
    ce = json.loads(out)["counterexample"]
    assert ce["failed"] == ["property:near-wall"]
    code, out, _ = run_main(
        [*base, "--props", str(repaired), "--out", str(tmp_path), "--json"], capsys
    )
    assert code == 0, out
    assert json.loads(out)["runs"] == 3  # every run checked, none failed
