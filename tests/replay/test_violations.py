"""``/verify/violations``: a planted violation shows at its seq, on the map where the robot was."""

from __future__ import annotations

from datetime import timedelta
from pathlib import Path

import msgspec
import pytest

from tests.replay.helpers import kernel_events, read_rrd, replay_to
from yamabico.trace.events import Event, State

POSES = [
    ("/sim/pose", 0, {"t": 0, "x": 0.0, "y": 1.0, "theta": 0.0}),
    ("/sim/pose", 20_000, {"t": 20_000, "x": 2.0, "y": 1.0, "theta": 0.0}),
]


def planted(events: list[Event]) -> tuple[list[Event], State]:
    """The trace with one wait→active transition claiming to come from running."""
    i, ev = next(
        (i, e)
        for i, e in enumerate(events)
        if isinstance(e, State) and e.cause == "message" and e.t > 5_000
    )
    bad = msgspec.structs.replace(ev, from_="running")
    return [*events[:i], bad, *events[i + 1 :]], bad


@pytest.fixture(scope="module")
def events() -> list[Event]:
    return kernel_events(until_us=20_000)


def test_a_planted_violation_shows_at_its_seq_and_where_the_robot_was(
    tmp_path: Path, events: list[Event]
) -> None:
    trace, bad = planted(events)
    path = tmp_path / "planted.rrd"
    result = replay_to(path, trace, POSES)
    assert result.report is not None and "legal-transitions" in result.report.failed
    rows = read_rrd(path).entity("/verify/violations")
    ours = [r for r in rows if "[legal-transitions]" in r["TextLog:text"][0]]
    assert [r["seq"] for r in ours] == [bad.seq]
    row = ours[0]
    assert row["sim_time"] == timedelta(microseconds=bad.t)
    assert row["TextLog:level"] == ["ERROR"]
    assert row["TextLog:text"][0].startswith(f"[legal-transitions] brain/{bad.pid}: ")
    x, y = row["Points2D:positions"][0]
    assert (x, y) == pytest.approx((2.0 * bad.t / 20_000, 1.0))
    assert row["Points2D:labels"] == ["legal-transitions"]
    # Every line is the verifier's own sentence, at the violation's seq and time.
    want = sorted(
        (v.seq, v.t, f"[{r.id}] {v.pu if v.pid is None else f'{v.pu}/{v.pid}'}: {v.message}")
        for r in result.report.invariants
        for v in r.violations
    )
    got = sorted(
        (r["seq"], r["sim_time"] // timedelta(microseconds=1), r["TextLog:text"][0]) for r in rows
    )
    assert got == want
    assert result.violations == len(rows)


def test_the_repaired_trace_shows_no_violation(tmp_path: Path, events: list[Event]) -> None:
    path = tmp_path / "repaired.rrd"
    result = replay_to(path, events, POSES)
    assert result.report is not None and result.report.ok
    rrd = read_rrd(path)
    assert rrd.entity("/verify/violations") == []
    assert "every invariant holds" in rrd.static["/verify/summary"]["TextDocument:text"][0]


def test_without_poses_a_violation_has_its_line_but_no_marker(
    tmp_path: Path, events: list[Event]
) -> None:
    trace, bad = planted(events)
    path = tmp_path / "nopose.rrd"
    replay_to(path, trace)
    rows = read_rrd(path).entity("/verify/violations")
    assert bad.seq in [r["seq"] for r in rows]
    assert all(not r.get("Points2D:positions") for r in rows)


def test_no_verify_means_no_violations_entity(tmp_path: Path, events: list[Event]) -> None:
    trace, _ = planted(events)
    path = tmp_path / "unchecked.rrd"
    result = replay_to(path, trace, POSES, check=False)
    assert result.report is None
    rrd = read_rrd(path)
    assert rrd.entity("/verify/violations") == []
    assert "/verify/summary" not in rrd.static
