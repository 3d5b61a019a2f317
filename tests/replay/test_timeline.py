"""The one pass: events and the simulator's messages on one clock; incomplete logs."""

from __future__ import annotations

from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path

import pytest

from tests.replay.helpers import kernel_events, read_rrd, replay_to
from yamabico.errors import NotALogError
from yamabico.replay import SaveTarget, replay_events
from yamabico.trace.events import Event


def pose(t_us: int, x: float) -> tuple[str, int, dict[str, float | int]]:
    return ("/sim/pose", t_us, {"t": t_us, "x": x, "y": 1.0, "theta": 0.0})


def test_a_message_carries_the_seq_of_the_last_event_up_to_its_time(tmp_path: Path) -> None:
    events = kernel_events(until_us=10_000)
    times = sorted({e.t for e in events})
    # At an event's time, between two, before the first and after the last one.
    stamps = [0, times[5], times[5] + 1, times[-1] + 100]
    path = tmp_path / "merge.rrd"
    replay_to(path, events, [pose(t, float(i)) for i, t in enumerate(stamps)], check=False)
    rows = read_rrd(path).entity("/world/robot")
    want = [max((e.seq for e in events if e.t <= t), default=0) for t in stamps]
    assert [r["seq"] for r in rows] == want
    assert [r["sim_time"] for r in rows] == [timedelta(microseconds=t) for t in stamps]
    assert [r["Points2D:positions"][0][0] for r in rows] == [0.0, 1.0, 2.0, 3.0]


def test_a_log_without_run_end_replays_up_to_where_it_ends(tmp_path: Path) -> None:
    events = kernel_events(until_us=10_000)
    cut = events[: len(events) // 2]
    path = tmp_path / "cut.rrd"
    result = replay_to(path, cut)
    assert not result.complete
    assert result.events == len(cut)
    log = read_rrd(path).entity("/rcs/log")
    last = log[-1]
    assert last["TextLog:level"] == ["WARN"]
    assert last["seq"] == cut[-1].seq
    assert last["TextLog:text"][0].startswith(f"incomplete log, replayed up to seq {cut[-1].seq}")
    assert result.report is not None and not result.report.complete
    assert "log-complete" in result.report.failed


def test_the_whole_log_has_no_warning(tmp_path: Path) -> None:
    path = tmp_path / "whole.rrd"
    result = replay_to(path, kernel_events(until_us=10_000))
    assert result.complete and result.problem is None
    levels = {r["TextLog:level"][0] for r in read_rrd(path).entity("/rcs/log")}
    assert "WARN" not in levels


def test_a_source_failing_midway_is_refused_as_every_command_refuses_it(tmp_path: Path) -> None:
    # (a cut log is replayed up to its cut; an unreadable one is bad input: exit 2)
    events = kernel_events(until_us=10_000)

    def failing() -> Iterator[Event]:
        yield from events[:100]
        raise NotALogError("run.mcap: the record at byte 4096 is corrupt: its CRC does not match")

    with pytest.raises(NotALogError, match="CRC does not match"):
        replay_events(failing, [], SaveTarget(tmp_path / "corrupt.rrd"))
