"""User properties in the replay: their violations beside the invariants' at their seq,
with a marker where the robot was, and a pass/fail track per property."""

from __future__ import annotations

from datetime import timedelta
from pathlib import Path

from tests.replay.helpers import kernel_events, read_rrd, replay_to
from yamabico.props import check

POSES = [
    ("/sim/pose", 0, {"t": 0, "x": 0.0, "y": 1.0, "theta": 0.0}),
    ("/sim/pose", 20_000, {"t": 20_000, "x": 2.0, "y": 1.0, "theta": 0.0}),
]
PROPS = (
    "# id: no-sends\nglobally: no msg_send\n"
    "# id: short\nglobally: no msg_send {len > 255}\n"
    "# id: no-sonar\nglobally: no /sim/sonar\n"
)


def test_property_violations_and_tracks(tmp_path: Path) -> None:
    events = kernel_events(until_us=20_000)
    report = check(events, PROPS)
    assert report.failed == ["no-sends"]
    first = report.result("no-sends").violations[0]
    path = tmp_path / "props.rrd"
    replay_to(path, events, POSES, props_from=lambda: report)
    rrd = read_rrd(path)
    rows = [r for r in rrd.entity("/verify/violations") if "[no-sends]" in r["TextLog:text"][0]]
    assert rows and rows[0]["seq"] == first.seq
    assert rows[0]["sim_time"] == timedelta(microseconds=first.t)
    assert rows[0]["Points2D:labels"] == ["no-sends"]
    track = rrd.column("/props/no-sends", "StateChange:state")
    assert [s[0] for s in track] == ["pass", "FAIL"]
    assert [s[0] for s in rrd.column("/props/short", "StateChange:state")] == ["pass"]
    assert [s[0] for s in rrd.column("/props/no-sonar", "StateChange:state")] == ["vacuous"]


def test_no_properties_no_rows(tmp_path: Path) -> None:
    events = kernel_events(until_us=20_000)
    path = tmp_path / "none.rrd"
    replay_to(path, events, POSES)
    assert read_rrd(path).entity("/props/no-sends") == []
