"""Per-PU occupancy and buffers, per-process state tracks: read back and compared with the trace."""

from __future__ import annotations

from datetime import timedelta
from pathlib import Path

import msgspec
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.replay.helpers import kernel_events, read_rrd, replay_to
from yamabico.kernel import Alarm, Compute, Machine, Wait
from yamabico.replay.rcs import LEVELS, SAMPLES_PER_WINDOW, STATE_COLORS
from yamabico.replay.violations import MARKER_COLOR
from yamabico.replay.world import EXIT_COLOR
from yamabico.trace import ListSink
from yamabico.trace.events import RUNNING, BufAlloc, BufFree, Event, Fault, State

NAMES = {("brain", 1): "WALW", ("brain", 2): "FLW", ("sonar", 1): "SONAR"}


def _us(td: timedelta) -> int:
    return td // timedelta(microseconds=1)


def expected_buffers(events: list[Event], pu: str) -> list[tuple[int, float]]:
    """(seq, bytes in use on ``pu``) after every buffer event of that PU's pool."""
    held: dict[int, tuple[str, int]] = {}
    used = {pu: 0}
    out = []
    for ev in events:
        if isinstance(ev, BufAlloc):
            held[ev.buf] = (ev.pu, ev.size)
            used[ev.pu] = used.get(ev.pu, 0) + ev.size
            if ev.pu == pu:
                out.append((ev.seq, float(used[pu])))
        elif isinstance(ev, BufFree) and ev.buf in held:
            owner, size = held.pop(ev.buf)
            used[owner] -= size
            if owner == pu:
                out.append((ev.seq, float(used[pu])))
    return out


def expected_occupancy(events: list[Event], pu: str, window_us: int) -> list[tuple[int, float]]:
    """(t, busy fraction of the window ending at t), computed from the running intervals."""
    intervals: list[tuple[int, int]] = []
    since: int | None = None
    t_end = events[-1].t
    for ev in events:
        if isinstance(ev, State) and ev.pu == pu:
            if ev.to == RUNNING:
                since = ev.t
            elif ev.from_ == RUNNING and since is not None:
                intervals.append((since, ev.t))
                since = None
    if since is not None:
        intervals.append((since, t_end))
    step = window_us // SAMPLES_PER_WINDOW
    grid = list(range(step, t_end + 1, step))
    out = []
    for t in grid:  # every tenth of a window: the window ending there
        lo = max(0, t - SAMPLES_PER_WINDOW * step)
        out.append((t, _busy(intervals, lo, t) / (t - lo)))
    if grid[-1] != t_end:  # the end of the run: from the last grid window's start
        lo = max(0, grid[-1] - (SAMPLES_PER_WINDOW - 1) * step)
        out.append((t_end, _busy(intervals, lo, t_end) / (t_end - lo)))
    return out


def _busy(intervals: list[tuple[int, int]], lo: int, hi: int) -> int:
    return sum(max(0, min(b, hi) - max(a, lo)) for a, b in intervals)


@pytest.fixture(scope="module")
def replayed(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[Event], Path]:
    events = kernel_events(until_us=50_000)
    path = tmp_path_factory.mktemp("rcs") / "run.rrd"
    replay_to(path, events, window_ms=10)
    return events, path


def test_every_state_event_is_one_row_of_its_process_track(
    replayed: tuple[list[Event], Path],
) -> None:
    events, path = replayed
    rrd = read_rrd(path)
    for (pu, pid), name in NAMES.items():
        want = [
            (e.seq, timedelta(microseconds=e.t), e.to, LEVELS[e.to])
            for e in events
            if isinstance(e, State) and (e.pu, e.pid) == (pu, pid)
        ]
        rows = rrd.entity(f"/rcs/{pu}/{name}/state")
        got = [
            (r["seq"], r["sim_time"], r["StateChange:state"][0], r["Scalars:scalars"][0])
            for r in rows
        ]
        assert got == want
        assert want  # the run did exercise every process


def test_state_lanes_are_styled_running_active_wait_fault(
    replayed: tuple[list[Event], Path],
) -> None:
    static = read_rrd(replayed[1]).static["/rcs/brain/WALW/state"]
    assert static["StateConfiguration:values"] == ["running", "active", "wait", "fault"]
    assert static["StateConfiguration:labels"] == static["StateConfiguration:values"]
    assert static["StateConfiguration:colors"] == list(STATE_COLORS.values())


def test_state_colours_agree_with_the_rest_of_the_blueprint() -> None:
    # running is the exit's green (where the walk succeeds), fault the violations' red.
    def rgba(c: tuple[int, int, int, int]) -> int:
        return int.from_bytes(bytes(c), "big")

    assert STATE_COLORS["running"] == rgba(EXIT_COLOR)
    assert STATE_COLORS["fault"] == rgba(MARKER_COLOR)


def test_buffers_track_the_bytes_in_use_of_each_pool(replayed: tuple[list[Event], Path]) -> None:
    events, path = replayed
    rrd = read_rrd(path)
    for pu in ("brain", "sonar"):
        got = [(r["seq"], r["Scalars:scalars"][0]) for r in rrd.entity(f"/rcs/{pu}/buffers")]
        assert got == expected_buffers(events, pu)
        assert max(v for _, v in got) > 0


def test_occupancy_is_the_busy_fraction_of_the_sliding_window(
    replayed: tuple[list[Event], Path],
) -> None:
    events, path = replayed
    rrd = read_rrd(path)
    for pu in ("brain", "sonar"):
        rows = rrd.entity(f"/rcs/{pu}/occupancy")
        got = [(_us(r["sim_time"]), r["Scalars:scalars"][0]) for r in rows]
        want = expected_occupancy(events, pu, window_us=10_000)
        assert [t for t, _ in got] == [t for t, _ in want]
        assert [v for _, v in got] == pytest.approx([v for _, v in want])
        assert all(0.0 <= v <= 1.0 for _, v in got)


def test_occupancy_rows_carry_the_seq_of_the_last_event_before_them(
    replayed: tuple[list[Event], Path],
) -> None:
    events, path = replayed
    for row in read_rrd(path).entity("/rcs/brain/occupancy")[:-1]:
        t = _us(row["sim_time"])
        before = [e.seq for e in events if e.t < t]
        assert row["seq"] == (before[-1] if before else 0)


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 1000), until_us=st.integers(5_000, 40_000))
def test_occupancy_matches_the_trace_for_any_run(
    tmp_path_factory: pytest.TempPathFactory, seed: int, until_us: int
) -> None:
    events = kernel_events(until_us=until_us, seed=seed)
    path = tmp_path_factory.mktemp("occ") / "run.rrd"
    replay_to(path, events, window_ms=5, check=False)
    rows = read_rrd(path).entity("/rcs/brain/occupancy")
    got = [r["Scalars:scalars"][0] for r in rows]
    assert got == pytest.approx([v for _, v in expected_occupancy(events, "brain", 5_000)])


def _crash(ctx: object) -> object:
    yield Compute(50)
    raise ZeroDivisionError("division by zero")


def _ticking(ctx: object) -> object:
    while True:
        yield Alarm(2_000)
        yield Wait()


def test_a_faulted_process_leaves_the_processor_and_shows_the_fault_level(
    tmp_path: Path,
) -> None:
    sink = ListSink()
    m = Machine(sink=sink)
    m.add_pu("brain")
    m.add_process("brain", 1, "CD", _crash, priority=10)  # type: ignore[arg-type]
    m.add_process("brain", 2, "MF", _ticking, priority=5)  # type: ignore[arg-type]
    m.run(20_000)
    fault = next(e for e in sink.events if isinstance(e, Fault))
    path = tmp_path / "fault.rrd"
    replay_to(path, sink.events, window_ms=10)
    rrd = read_rrd(path)
    last = rrd.entity("/rcs/brain/CD/state")[-1]
    assert (last["seq"], last["StateChange:state"], last["Scalars:scalars"]) == (
        fault.seq,
        ["fault"],
        [-1.0],
    )
    # After the fault only MF's short ticks count: the crashed CD no longer holds the PU.
    occupancy = [r["Scalars:scalars"][0] for r in rrd.entity("/rcs/brain/occupancy")]
    assert len(occupancy) == 2 * SAMPLES_PER_WINDOW
    assert max(occupancy[SAMPLES_PER_WINDOW:]) < 0.1
    lines = [
        (r["seq"], r["TextLog:level"][0], r["TextLog:text"][0]) for r in rrd.entity("/rcs/log")
    ]
    assert (fault.seq, "ERROR", "brain/CD fault: ZeroDivisionError: division by zero") in lines


def test_occupancy_samples_are_bounded_by_the_events_not_the_time_span(tmp_path: Path) -> None:
    # A run that ends after a long silence (10^9 us = 100,000 windows of 10 ms): past the
    # first window of the silence every sample has the same value, so one per silence.
    events = kernel_events(until_us=50_000)
    end = events[-1]
    assert end.t <= 50_000
    t_end = 10**9
    events[-1] = msgspec.structs.replace(end, t=t_end, t_end=t_end)
    path = tmp_path / "silence.rrd"
    replay_to(path, events, window_ms=10)
    rows = read_rrd(path).entity("/rcs/brain/occupancy")
    assert len(rows) < 50_000 // 1000 + 4 * SAMPLES_PER_WINDOW
    got = [(_us(r["sim_time"]), r["Scalars:scalars"][0]) for r in rows]
    assert got[-1][0] == t_end
    # The samples kept are those of the full grid at their times (a few checked exactly).
    intervals = _running_intervals(events, "brain")
    step = 10_000 // SAMPLES_PER_WINDOW
    for t, value in got:
        lo = max(0, t - SAMPLES_PER_WINDOW * step) if t % step == 0 else None
        if lo is not None:
            assert value == pytest.approx(_busy(intervals, lo, t) / (t - lo))


def _running_intervals(events: list[Event], pu: str) -> list[tuple[int, int]]:
    intervals: list[tuple[int, int]] = []
    since: int | None = None
    for ev in events:
        if isinstance(ev, State) and ev.pu == pu:
            if ev.to == RUNNING:
                since = ev.t
            elif ev.from_ == RUNNING and since is not None:
                intervals.append((since, ev.t))
                since = None
    if since is not None:
        intervals.append((since, events[-1].t))
    return intervals
