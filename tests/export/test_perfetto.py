"""The Perfetto export, read back with Perfetto's own protos: tracks, slices, flows,
instants and counters against the log they came from."""

from __future__ import annotations

import io
import itertools
import tracemalloc
from collections import Counter, defaultdict
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import msgspec
import pytest
from perfetto.protos.perfetto.trace.perfetto_trace_pb2 import Trace, TracePacket, TrackEvent

from tests.trace.strategies import ping_pong
from yamabico.export.perfetto import Mark, PerfettoExport, export_perfetto
from yamabico.sim import builtins
from yamabico.sim.recording import record
from yamabico.trace.events import (
    RUNNING,
    BufAlloc,
    BufFree,
    Event,
    Fault,
    MsgReceive,
    MsgSend,
    Proc,
    State,
)
from yamabico.trace.reader import open_log

US = 1_000_000


class Parsed:
    """A Perfetto trace taken apart."""

    def __init__(self, data: bytes) -> None:
        self.packets = list(Trace.FromString(data).packet)
        self.tracks = {
            p.track_descriptor.uuid: p.track_descriptor
            for p in self.packets
            if p.HasField("track_descriptor")
        }
        self.events = [p for p in self.packets if p.HasField("track_event")]

    def of_type(self, kind: int) -> list[Any]:
        return [p for p in self.events if p.track_event.type == kind]

    def track_name(self, uuid: int) -> str:
        return str(self.tracks[uuid].name)

    def slices(self) -> list[tuple[int, int, int, str]]:
        """(track, begin ns, end ns, name) of every slice: a begin then its end, per track."""
        begins: dict[int, list[tuple[int, str]]] = defaultdict(list)
        out = []
        for p in self.events:
            ev = p.track_event
            if ev.type == TrackEvent.TYPE_SLICE_BEGIN:
                begins[ev.track_uuid].append((p.timestamp, ev.name))
            elif ev.type == TrackEvent.TYPE_SLICE_END:
                t0, name = begins[ev.track_uuid].pop()
                out.append((ev.track_uuid, t0, p.timestamp, name))
        assert not any(begins.values()), "a slice was never closed"
        return out


@pytest.fixture(scope="module")
def maze(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[Event], Parsed, Any]:
    folder = tmp_path_factory.mktemp("pf")
    log = folder / "maze.mcap"
    record(builtins.load("maze"), 0, log, duration_us=20 * US)
    out = io.BytesIO()
    summary = export_perfetto(log, out)
    with open_log(log) as reader:
        events = list(reader.events())
    return events, Parsed(out.getvalue()), summary


def test_the_first_packet_starts_the_sequence(maze: tuple[list[Event], Parsed, Any]) -> None:
    first = maze[1].packets[0]
    assert first.sequence_flags == TracePacket.SEQ_INCREMENTAL_STATE_CLEARED
    assert {p.trusted_packet_sequence_id for p in maze[1].packets} == {1}


def test_a_process_track_per_pu_and_a_thread_track_per_process(
    maze: tuple[list[Event], Parsed, Any],
) -> None:
    events, parsed, summary = maze
    procs = [e for e in events if isinstance(e, Proc)]
    pus = list(dict.fromkeys(e.pu for e in events))
    process_tracks = {u: d for u, d in parsed.tracks.items() if d.HasField("process")}
    thread_tracks = {u: d for u, d in parsed.tracks.items() if d.HasField("thread")}
    assert sorted(d.process.process_name for d in process_tracks.values()) == sorted(pus)
    pid_of = {d.process.process_name: d.process.pid for d in process_tracks.values()}
    got = sorted((d.thread.pid, d.thread.thread_name) for d in thread_tracks.values())
    assert got == sorted((pid_of[p.pu], f"{p.name} (pid {p.pid})") for p in procs)
    assert len({d.thread.tid for d in thread_tracks.values()}) == len(procs)
    assert (summary.process_tracks, summary.thread_tracks) == (len(pus), len(procs))


def test_two_counter_tracks_per_pu(maze: tuple[list[Event], Parsed, Any]) -> None:
    _events, parsed, _summary = maze
    counters = [d for d in parsed.tracks.values() if d.HasField("counter")]
    pus = {u: d.process.process_name for u, d in parsed.tracks.items() if d.HasField("process")}
    names = sorted(d.name for d in counters)
    assert names == sorted(
        f"{pu} {what}" for pu in pus.values() for what in ("buffers", "occupancy")
    )
    assert all(d.parent_uuid in pus for d in counters)


def test_a_slice_per_running_interval_named_by_how_it_ended(
    maze: tuple[list[Event], Parsed, Any],
) -> None:
    events, parsed, summary = maze
    slices = parsed.slices()
    dispatches = [e for e in events if isinstance(e, State) and e.to == RUNNING]
    assert len(slices) == len(dispatches) == summary.slices
    ends = Counter(e.cause for e in events if isinstance(e, State) and e.from_ == RUNNING)
    names = Counter(name for *_, name in slices)
    assert names["preempt"] == ends["preempt"]
    assert names["wait"] + names["running"] == ends["wait"] + (len(dispatches) - sum(ends.values()))
    # Each slice starts at a dispatch of its own process, on its own thread track.
    names_of = {(p.pu, p.pid): p.name for p in events if isinstance(p, Proc)}
    starts = Counter((f"{names_of[(e.pu, e.pid)]} (pid {e.pid})", e.t * 1000) for e in dispatches)
    assert Counter((parsed.track_name(tr), t0) for tr, t0, _t1, _n in slices) == starts


def test_one_pu_runs_one_process_at_a_time(maze: tuple[list[Event], Parsed, Any]) -> None:
    _events, parsed, _summary = maze
    by_pu: dict[int, list[tuple[int, int]]] = defaultdict(list)
    for track, t0, t1, _name in parsed.slices():
        by_pu[parsed.tracks[track].thread.pid].append((t0, t1))
    for intervals in by_pu.values():
        intervals.sort()
        assert all(a1 <= b0 for (_a0, a1), (b0, _b1) in itertools.pairwise(intervals))


def test_a_flow_from_each_send_to_its_receive(maze: tuple[list[Event], Parsed, Any]) -> None:
    events, parsed, summary = maze
    starts = {f: p for p in parsed.events for f in p.track_event.flow_ids}
    ends = {f: p for p in parsed.events for f in p.track_event.terminating_flow_ids}
    sends = {e.msg: e for e in events if isinstance(e, MsgSend)}
    receives = {e.msg: e for e in events if isinstance(e, MsgReceive)}
    assert set(starts) == {m + 1 for m in sends} and set(ends) == {m + 1 for m in receives}
    assert summary.flows == len(sends) and summary.flows_ended == len(receives)
    names = {(p.pu, p.pid): p.name for p in events if isinstance(p, Proc)}
    for msg, rx in receives.items():
        tx = sends[msg]
        out, back = starts[msg + 1], ends[msg + 1]
        assert (out.timestamp, back.timestamp) == (tx.t * 1000, rx.t * 1000)
        want = "RCS" if tx.src_pid == 0 else f"{names[(tx.src_pu, tx.src_pid)]} (pid {tx.src_pid})"
        got = parsed.track_name(out.track_event.track_uuid)
        assert got == (tx.src_pu if tx.src_pid == 0 else want)
        assert (
            parsed.track_name(back.track_event.track_uuid)
            == f"{names[(rx.pu, rx.pid)]} (pid {rx.pid})"
        )
        assert out.track_event.name == f"send <{tx.key}>"


def test_the_buffer_counters_follow_the_pools(maze: tuple[list[Event], Parsed, Any]) -> None:
    events, parsed, _summary = maze
    uuid = {d.name: u for u, d in parsed.tracks.items() if d.HasField("counter")}
    for pu in dict.fromkeys(e.pu for e in events):
        used, want, sizes = 0, [], {}
        for e in events:
            if isinstance(e, BufAlloc) and e.pu == pu:
                sizes[e.buf] = e.size
                used += e.size
                want.append((e.t * 1000, used))
            elif isinstance(e, BufFree) and e.pu == pu:
                used -= sizes.pop(e.buf)
                want.append((e.t * 1000, used))
        got = [
            (p.timestamp, p.track_event.counter_value)
            for p in parsed.of_type(TrackEvent.TYPE_COUNTER)
            if p.track_event.track_uuid == uuid[f"{pu} buffers"]
        ]
        assert got == want


def test_occupancy_is_a_share_sampled_every_tenth_of_a_window(
    maze: tuple[list[Event], Parsed, Any],
) -> None:
    events, parsed, _summary = maze
    uuid = {d.name: u for u, d in parsed.tracks.items() if d.HasField("counter")}
    samples = [
        (p.timestamp, p.track_event.double_counter_value)
        for p in parsed.of_type(TrackEvent.TYPE_COUNTER)
        if p.track_event.track_uuid == uuid["brain occupancy"]
    ]
    t_end = events[-1].t * 1000
    # From the first step after the PU appears (at t = 0) to the end of the run; in a
    # silence (no event) past its first window every sample is the same, so only the
    # last one before the next event is kept: the samples are bounded by the events.
    grid = list(range(100_000_000, t_end + 1, 100_000_000))
    kept = [t for t, _ in samples]
    assert set(kept) <= set(grid) and kept[-1] == grid[-1]
    times = sorted({e.t * 1000 for e in events})
    window_ns = 1_000_000_000
    for g in sorted(set(grid) - set(kept)):
        before = max(t for t in times if t < g)
        assert g - before > window_ns, g  # skipped only where a whole window is silent
    assert all(0.0 <= v <= 100.0 for _, v in samples) and max(v for _, v in samples) > 0


def _export(events: list[Event], marks: list[Mark] | None = None) -> Parsed:
    out = io.BytesIO()
    exporter = PerfettoExport(out)
    exporter.feed(events)
    exporter.marks(marks or [])
    exporter.finish()
    return Parsed(out.getvalue())


def test_a_fault_ends_the_slice_and_is_an_instant_and_marks_are_instants() -> None:
    events = ping_pong(1, run_end=False)
    running = next(i for i, e in enumerate(events) if isinstance(e, State) and e.to == RUNNING)
    ev = events[running]
    assert isinstance(ev, State)
    fault = Fault(seq=ev.seq, t=ev.t + 5, pu=ev.pu, pid=ev.pid, error="ZeroDivisionError")
    planted = [*events[: running + 1], fault]
    parsed = _export(planted, [Mark(ev.t + 7, ev.pu, ev.pid, "[state-machine] x: y")])
    instants = parsed.of_type(TrackEvent.TYPE_INSTANT)
    named = {p.track_event.name: p for p in instants}
    assert named["fault: ZeroDivisionError"].timestamp == (ev.t + 5) * 1000
    assert named["[state-machine] x: y"].timestamp == (ev.t + 7) * 1000
    faulted = [s for s in parsed.slices() if s[3] == "fault"]
    assert len(faulted) == 1 and faulted[0][1:3] == (ev.t * 1000, (ev.t + 5) * 1000)
    # The same log without the fault: the slice runs on to the end, no instant.
    parsed = _export(planted[:-1])
    assert parsed.of_type(TrackEvent.TYPE_INSTANT) == []
    assert [s[3] for s in parsed.slices()] == ["running"]


def _many(rounds: int) -> Iterator[list[Event]]:
    base = ping_pong(3, run_end=False)
    span = base[-1].t + 10
    step = len(base)
    for r in range(rounds):
        yield [msgspec.structs.replace(e, seq=e.seq + r * step, t=e.t + r * span) for e in base]


class _Discard(io.RawIOBase):
    def __init__(self) -> None:
        self.written = 0

    def writable(self) -> bool:
        return True

    def write(self, b: Any) -> int:
        self.written += len(b)
        return len(b)


def _peak(rounds: int) -> tuple[int, int]:
    sink = _Discard()
    exporter = PerfettoExport(sink)  # type: ignore[arg-type]
    tracemalloc.start()
    try:
        for batch in _many(rounds):
            exporter.feed(batch)
        written_before_end = sink.written
        exporter.finish()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert 0 < written_before_end < sink.written  # written as it goes, not at the end
    return peak, sink.written


def test_memory_stays_flat_as_the_log_grows() -> None:
    small, small_out = _peak(1000)
    large, large_out = _peak(4000)
    assert large_out > 3 * small_out
    assert large < 1.5 * small + 64 * 1024


def test_the_same_log_gives_the_same_bytes(tmp_path: Path) -> None:
    log = tmp_path / "relay.mcap"
    record(builtins.load("relay"), 0, log, duration_us=US)
    a, b = io.BytesIO(), io.BytesIO()
    export_perfetto(log, a)
    export_perfetto(log, b)
    assert a.getvalue() == b.getvalue() and len(a.getvalue()) > 1000
