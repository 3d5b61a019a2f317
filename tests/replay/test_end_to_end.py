"""Built-in scenarios recorded and replayed to ``.rrd``: accepted, pinned paths, right content."""

from __future__ import annotations

import math
import re
from datetime import timedelta
from pathlib import Path
from typing import Any

import msgspec
import pytest

from tests.replay.helpers import Rrd, read_rrd, record_scenario, rerun_cli, small_machine
from yamabico.replay import SaveTarget, replay_log
from yamabico.replay.core import ReplayResult
from yamabico.replay.rcs import LEVELS
from yamabico.trace import ListSink
from yamabico.trace.events import Proc, State
from yamabico.trace.reader import open_log
from yamabico.trace.writer import McapWriter

PROCESSES = {
    "brain": ["WALW", "FLW", "MF", "CD"],
    "sonar": ["SONAR"],
    "leg": ["LEG"],
}


def pinned(pus: dict[str, list[str]]) -> dict[str, set[str]]:
    """Each pinned entity path and components it must have."""
    out = {
        "/world/walls": {"LineStrips2D:strips"},
        "/world/robot": {"Points2D:positions", "Points2D:radii", "Arrows2D:vectors"},
        "/world/trail": {"LineStrips2D:strips"},
        "/world/sonar": {"Arrows2D:origins", "Arrows2D:vectors", "Arrows2D:colors"},
        "/rcs/log": {"TextLog:text", "TextLog:level"},
        "/rcs/graph": {"GraphNodes:node_ids", "GraphNodes:labels", "GraphEdges:edges"},
        "/verify/summary": {"TextDocument:text"},
    }
    for pu, names in pus.items():
        out[f"/rcs/{pu}/occupancy"] = {"Scalars:scalars"}
        out[f"/rcs/{pu}/buffers"] = {"Scalars:scalars"}
        for name in names:
            out[f"/rcs/{pu}/{name}/state"] = {"StateChange:state", "Scalars:scalars"}
    return out


def printed(rrd: Path) -> dict[str, set[str]]:
    """Entity path -> components, as ``rerun rrd print`` lists the chunks."""
    run = rerun_cli("rrd", "print", str(rrd))
    assert run.returncode == 0, run.stderr
    out: dict[str, set[str]] = {}
    for m in re.finditer(r" - (/\S*) - data columns: \[([^\]]*)\]", run.stdout):
        out.setdefault(m.group(1), set()).update(m.group(2).split())
    return out


@pytest.fixture(scope="module")
def corridor(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, ReplayResult]:
    folder = tmp_path_factory.mktemp("corridor")
    log = record_scenario("corridor", folder / "corridor-s0.mcap", duration_s=12)
    rrd = folder / "corridor-s0.rrd"
    return log, rrd, replay_log(log, SaveTarget(rrd))


def test_rerun_accepts_the_file(corridor: tuple[Path, Path, ReplayResult]) -> None:
    run = rerun_cli("rrd", "verify", str(corridor[1]))
    assert run.returncode == 0, run.stderr


def test_rrd_print_shows_the_pinned_entity_paths(
    corridor: tuple[Path, Path, ReplayResult],
) -> None:
    got = printed(corridor[1])
    for entity, components in pinned(PROCESSES).items():
        assert components <= got.get(entity, set()), entity
    assert "Ellipses2D:centers" in got["/world/exit"]


def test_robot_positions_are_the_logged_poses(corridor: tuple[Path, Path, ReplayResult]) -> None:
    log, rrd, _ = corridor
    with open_log(log) as reader:
        poses = [(t, obj) for _, t, obj in reader.channel_messages(["/sim/pose"])]
    rows = read_rrd(rrd).entity("/world/robot")
    assert len(rows) == len(poses) > 50
    for row, (t, obj) in zip(rows, poses, strict=True):
        assert row["sim_time"] == timedelta(microseconds=t)
        assert row["Points2D:positions"][0] == pytest.approx([obj["x"], obj["y"]], abs=1e-5)
        heading = math.atan2(row["Arrows2D:vectors"][0][1], row["Arrows2D:vectors"][0][0])
        assert math.cos(heading - obj["theta"]) == pytest.approx(1.0, abs=1e-6)


def test_process_states_are_the_logged_transitions(
    corridor: tuple[Path, Path, ReplayResult],
) -> None:
    log, rrd, _ = corridor
    with open_log(log) as reader:
        events = list(reader.events())
    names = {(e.pu, e.pid): e.name for e in events if isinstance(e, Proc)}
    back: Rrd = read_rrd(rrd)
    for (pu, pid), name in names.items():
        want = [
            (e.seq, e.to, LEVELS[e.to])
            for e in events
            if isinstance(e, State) and (e.pu, e.pid) == (pu, pid)
        ]
        rows = back.entity(f"/rcs/{pu}/{name}/state")
        got = [(r["seq"], r["StateChange:state"][0], r["Scalars:scalars"][0]) for r in rows]
        assert got == want, name


def test_a_recorded_scenario_is_clean(corridor: tuple[Path, Path, ReplayResult]) -> None:
    _, rrd, result = corridor
    assert result.complete and result.report is not None and result.report.ok
    assert result.violations == 0
    assert read_rrd(rrd).entity("/verify/violations") == []


def test_moving_obstacles_are_under_world_obstacles(tmp_path: Path) -> None:
    log = record_scenario("crossing", tmp_path / "crossing-s0.mcap", duration_s=12)
    rrd = tmp_path / "crossing.rrd"
    replay_log(log, SaveTarget(rrd), check=False)
    with open_log(log) as reader:
        centres = [obj["centres"][0] for _, _, obj in reader.channel_messages(["/sim/obstacles"])]
    rows = read_rrd(rrd).entity("/world/obstacles/0")
    assert [r["Points2D:positions"][0] for r in rows] == [
        pytest.approx(c, abs=1e-5) for c in centres
    ]
    assert "Points2D:positions" in printed(rrd)["/world/obstacles/0"]


def test_a_planted_violation_in_a_log_shows_under_verify_violations(tmp_path: Path) -> None:
    sink = ListSink()
    small_machine(sink).run(20_000)
    i, ev = next(
        (i, e) for i, e in enumerate(sink.events) if isinstance(e, State) and e.cause == "wait"
    )
    bad = msgspec.structs.replace(ev, to="active")  # running -> active "because of a wait"
    log = tmp_path / "planted.mcap"
    with McapWriter(log, scenario_name="planted", seed=0) as writer:
        writer.add_channel("/sim/pose", {"title": "pose", "type": "object"})
        for e in [*sink.events[:i], bad, *sink.events[i + 1 :]]:
            writer.emit(e)
        for t in (0, 20_000):
            pose: dict[str, Any] = {"t": t, "x": t / 10_000, "y": 0.5, "theta": 0.0}
            writer.write_channel("/sim/pose", t, pose)
    rrd = tmp_path / "planted.rrd"
    result = replay_log(log, SaveTarget(rrd))
    assert result.report is not None and not result.report.ok
    rows = read_rrd(rrd).entity("/verify/violations")
    assert bad.seq in [r["seq"] for r in rows]
    row = next(r for r in rows if r["seq"] == bad.seq)
    assert row["TextLog:level"] == ["ERROR"]
    assert row["Points2D:positions"][0] == pytest.approx([bad.t / 10_000, 0.5])
    got = printed(rrd)["/verify/violations"]
    assert {"TextLog:text", "TextLog:level", "Points2D:positions"} <= got


def test_a_log_cut_short_replays_up_to_where_it_ends(
    corridor: tuple[Path, Path, ReplayResult], tmp_path: Path
) -> None:
    whole = corridor[0].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(whole[: len(whole) // 2])  # a hard kill in the middle of the run
    rrd = tmp_path / "cut.rrd"
    result = replay_log(cut, SaveTarget(rrd))
    assert not result.complete and result.problem is not None and "cut short" in result.problem
    assert 0 < result.events < corridor[2].events
    assert rerun_cli("rrd", "verify", str(rrd)).returncode == 0
    back = read_rrd(rrd)
    warning = back.entity("/rcs/log")[-1]
    assert warning["TextLog:level"] == ["WARN"]
    assert warning["TextLog:text"][0].startswith("incomplete log, replayed up to seq ")
    assert result.problem in warning["TextLog:text"][0]
    assert back.entity("/world/robot")  # the robot too, as far as the log goes
    assert result.report is not None and "log-complete" in result.report.failed
