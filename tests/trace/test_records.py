"""Compact records and batch sinks: every record code builds the event it stands for."""

from __future__ import annotations

from typing import Any

import pytest

from yamabico.kernel import Alarm, Compute, Context, Io, IoResult, Machine, Send, Wait
from yamabico.kernel.device import DeviceCall
from yamabico.trace import records as rec
from yamabico.trace.events import Event, State, Svc, encode
from yamabico.trace.sink import EventAdapter, ListSink, NullSink, as_batch_sink


class _Keep:
    """An emit-only sink (the protocol of earlier versions)."""

    def __init__(self) -> None:
        self.events: list[Event] = []

    def emit(self, event: Event) -> None:
        self.events.append(event)


class _Batches:
    def __init__(self) -> None:
        self.batches: list[tuple[int, list[Any]]] = []

    def emit_batch(self, seq: int, records: list[Any]) -> None:
        self.batches.append((seq, records))


def _echo(call: DeviceCall) -> IoResult:
    return IoResult("ok", call.data[::-1])


def _busy_machine(sink: Any) -> Machine:
    """Two PUs, a link, an alarm, a device, a bad call and a fault: every record code."""

    def parent(ctx: Context) -> Any:
        yield Send(("b", 1), b"\x00hi")
        yield Send(3, b"")  # ENOPROC: the general send record
        yield Alarm(100, b"\xa0")
        yield Io("echo", b"ab")
        yield Compute(-1)  # EINVAL
        while True:
            yield Wait()
            yield Compute(10)

    def child(ctx: Context) -> Any:
        msg = yield Wait()
        yield Send(msg.sender, b"\x01")
        raise RuntimeError("done")

    m = Machine(sink=sink)
    m.add_pu("a")
    m.add_pu("b")
    m.add_link("a", "b")
    m.add_device("a", "echo", _echo)
    m.add_process("a", 1, "parent", parent, priority=2, children=[("b", 1)])
    m.add_process("b", 1, "child", child, priority=1)
    m.run(50_000)
    return m


def test_every_record_code_is_built_and_encoded_like_the_struct() -> None:
    batches = _Batches()
    m = _busy_machine(batches)
    built = [e for seq, records in batches.batches for e in rec.events(seq, records)]
    assert [e.seq for e in built] == list(range(m.events_emitted))
    codes = {r[i] for _, r in batches.batches for i in _offsets(r)}
    assert codes == set(range(len(rec.WIDTH)))  # R_SVC: the io call
    kinds = {type(e).__name__ for e in built}
    assert {"Proc", "State", "Svc", "MsgSend", "LinkTx", "LinkRx", "Fault", "RunEnd"} <= kinds
    # The same run through an emit-only sink gives equal Structs and the same JSON.
    keep = _Keep()
    _busy_machine(keep)
    assert keep.events == built
    assert [encode(e) for e in keep.events] == [encode(e) for e in built]


def _offsets(records: list[Any]) -> list[int]:
    out, i = [], 0
    while i < len(records):
        out.append(i)
        i += rec.WIDTH[records[i]]
    return out


def test_count_and_iter_events_agree_with_events() -> None:
    batches = _Batches()
    _busy_machine(batches)
    for seq, records in batches.batches:
        assert rec.count(records) == len(rec.events(seq, records))
        assert list(rec.iter_events(seq, records)) == rec.events(seq, records)


def test_a_list_sink_gives_structs_and_takes_events_too() -> None:
    sink = ListSink()
    m = _busy_machine(sink)
    assert sink.batches()  # kept as records until read
    events = sink.events
    assert len(events) == m.events_emitted and not sink.batches()
    extra = State(seq=len(events), t=0, pu="a", pid=1, from_=None, to="active", cause="boot")
    sink.emit(extra)
    assert sink.events[-1] is extra


def test_an_emit_only_sink_is_adapted_and_a_batch_sink_is_not() -> None:
    keep, batches = _Keep(), _Batches()
    assert isinstance(as_batch_sink(keep), EventAdapter)
    assert as_batch_sink(batches) is batches
    assert as_batch_sink(None) is None
    assert as_batch_sink(NullSink()) is not None


def test_tracing_off_counts_every_event_and_builds_none() -> None:
    sink = ListSink()
    traced = _busy_machine(sink)
    off = _busy_machine(None)
    assert off.events_emitted == traced.events_emitted == len(sink.events)
    assert off.messages_sent == traced.messages_sent
    assert off._buf == []
    assert (off.now_us, off.occupancy()) == (traced.now_us, traced.occupancy())


def test_tracing_off_with_a_sink_is_refused() -> None:
    from yamabico.errors import MachineError

    with pytest.raises(MachineError, match="trace=False"):
        Machine(sink=ListSink(), trace=False)


def test_events_emitted_does_not_disturb_the_seq_numbers() -> None:
    sink = ListSink()

    def chatty(ctx: Context) -> Any:
        while True:
            yield Compute(10)

    m = Machine(sink=sink)
    m.add_pu("a")
    m.add_process("a", 1, "c", chatty, priority=1)
    peeks: list[int] = []
    for t in range(1, 6):
        m.call_at(t * 100, lambda: peeks.append(m.events_emitted))
    m.run(1_000, max_events=20)
    assert [e.seq for e in sink.events] == list(range(len(sink.events)))
    assert peeks == sorted(peeks) and m.events_emitted == len(sink.events)
    assert sink.events[-1].reason == "max_events"  # type: ignore[union-attr]
    assert len(sink.events) == 21  # the budget, then run_end


def test_events_reach_the_sink_before_code_outside_the_kernel_runs() -> None:
    sink = ListSink()
    seen: list[int] = []

    def worker(ctx: Context) -> Any:
        while True:
            yield Compute(10)

    m = Machine(sink=sink)
    m.add_pu("a")
    m.add_process("a", 1, "w", worker, priority=1)
    m.call_at(500, lambda: seen.append(len(sink.events)))
    m.run(1_000)
    assert seen == [m.events_emitted - sum(1 for e in sink.events if e.t >= 500)]


def test_a_general_send_record_keeps_its_odd_destination() -> None:
    sink = ListSink()

    def odd(ctx: Context) -> Any:
        yield Send("nowhere", b"x")  # type: ignore[arg-type]
        while True:
            yield Wait()

    m = Machine(sink=sink)
    m.add_pu("a")
    m.add_process("a", 1, "odd", odd, priority=1)
    m.run(1_000)
    send = next(e for e in sink.events if isinstance(e, Svc) and e.svc == "send")
    assert send.args == {"dst": "'nowhere'", "len": 1, "key": 120} and send.status == "EINVAL"
