"""The fast path changes nothing: the same machines give the same events both ways.

The fast SVC handlers (``yamabico.kernel.fast``) and run-ahead in the event loop are
an optimisation of the general handlers and the plain loop; ``Machine.fast = False``
turns both off. On generated machines (the fuzzer's, with links, alarms, jobs,
devices, bad calls and faults) both runs must hand their sinks exactly the same
records in the same batches, and a run with tracing off must count as many
events and end at the same time with the same reason.
"""

from __future__ import annotations

from typing import Any

from hypothesis import HealthCheck, given, settings

from yamabico.fuzz.scenario import FuzzScenario, build_machine
from yamabico.fuzz.strategies import machines as fuzz_machines
from yamabico.kernel import Alarm, Compute, Context, CostModel, Machine, Send, Wait, burst
from yamabico.trace import ListSink


class _Batches:
    """A sink keeping the raw batches, to compare records and batch boundaries."""

    def __init__(self) -> None:
        self.batches: list[tuple[int, list[Any]]] = []

    def emit_batch(self, seq: int, records: list[Any]) -> None:
        self.batches.append((seq, records))


def final_state(m: Machine) -> tuple[Any, ...]:
    """What a run leaves behind besides its events: counters, clocks, every descriptor."""
    procs: list[tuple[Any, ...]] = []
    for name, pu in m.pus.items():
        procs.append((name, pu.pool.used, dict(pu.pool.held), pu.busy_us, list(pu.backlog)))
        for pid, p in pu.procs.items():
            procs.append((name, pid, p.state, p.faulted, list(p.queue), p.current_buf))
            procs.append((p.remaining_us, p.receiving, p.busy_us, p.act_seq, p.token))
    links = [
        (d.name, d.src_pu, list(d.queue), d.on_wire, d.arrived) for _, *ds in m.links for d in ds
    ]
    return (
        m.now_us,
        m.events_emitted,
        m.messages_sent,
        m._n,
        m._act,
        m._next_buf,
        sorted(m.process_busy_us().items()),
        procs,
        links,
    )


def _run(scenario: FuzzScenario, *, fast: bool, trace: bool = True) -> tuple[Any, ...]:
    sink = _Batches()
    m = build_machine(scenario, sink=sink if trace else None)
    m.fast = fast
    reason = m.run(scenario.until_us, max_events=scenario.max_events or 3_000)
    return reason, final_state(m), sink.batches


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(fuzz_machines())
def test_generated_machines_give_the_same_records_fast_or_not(scenario: FuzzScenario) -> None:
    fast, general = _run(scenario, fast=True), _run(scenario, fast=False)
    assert fast == general
    reason, state, _ = _run(scenario, fast=True, trace=False)
    assert (reason, state) == fast[:2]  # tracing off: the same run, counted the same


def test_a_preempted_busy_period_is_not_run_ahead() -> None:
    """A higher-priority process woken at the end of a busy period runs first."""

    def low(ctx: Context) -> Any:
        while True:
            yield Compute(500)

    def high(ctx: Context) -> Any:
        while True:
            yield Wait()
            yield Send(1, b"")

    streams = []
    for fast in (True, False):
        sink = ListSink()
        m = Machine(sink=sink)
        m.fast = fast
        m.add_pu("a")
        m.add_process("a", 1, "low", low, priority=1)
        m.add_process("a", 2, "high", high, priority=5)
        m.job(1_234, ("a", 2), b"\x00")
        m.run(5_000)
        streams.append(sink.events)
    assert streams[0] == streams[1]
    preempts = [e for e in streams[0] if getattr(e, "cause", None) == "preempt"]
    assert preempts and preempts[0].t == 1_234


def test_equal_instants_on_two_pus_keep_their_insertion_order() -> None:
    """Busy periods ending at the same instant on two PUs alternate as on the heap."""

    def worker(ctx: Context) -> Any:
        while True:
            yield Compute(100)

    streams = []
    for fast in (True, False):
        sink = ListSink()
        m = Machine(sink=sink)
        m.fast = fast
        for pu in ("a", "b"):
            m.add_pu(pu)
            m.add_process(pu, 1, "worker", worker, priority=1)
        m.run(2_000)
        streams.append(sink.events)
    assert streams[0] == streams[1]
    svcs = [e.pu for e in streams[0] if e.t > 0 and getattr(e, "svc", None) == "compute"]
    assert svcs[:4] == ["a", "b", "a", "b"]


def _kind(event: Any) -> str:
    return str(type(event).__struct_config__.tag)


def _both_ways(build: Any, until_us: int) -> list[Any]:
    """The events and final state of a machine run fast, general, and fast untraced."""
    runs: list[tuple[Any, ...]] = []
    for fast, trace in ((True, True), (False, True), (True, False)):
        sink = ListSink() if trace else None
        m = Machine(sink=sink, trace=trace)
        m.fast = fast
        build(m)
        reason = m.run(until_us)
        runs.append((reason, final_state(m), sink.events if sink is not None else None))
    assert runs[0] == runs[1]
    assert runs[2][:2] == runs[0][:2]
    events: list[Any] = list(runs[0][2])
    return events


def test_an_alarm_due_with_a_busy_end_comes_first() -> None:
    """An alarm set for the instant the caller's next SVC ends was scheduled first."""

    def caller(ctx: Context) -> Any:
        while True:
            yield Alarm(60, b"\xa0")  # fires when the Wait below has paid its 60 us
            yield Wait()

    def build(m: Machine) -> None:
        m.add_pu("a")
        m.add_process("a", 1, "caller", caller, priority=1)

    events = _both_ways(build, 2_000)
    kinds = [(_kind(e), getattr(e, "svc", None)) for e in events if e.t == 30 + 50 + 60]
    assert kinds[:2] == [("buf_alloc", None), ("msg_send", None)]
    assert ("svc", "wait") in kinds


def test_no_switch_cost_steps_the_dispatched_process_at_once() -> None:
    """With switch_us = 0 a dispatch and a preemption take no time: the general settle."""

    def ping(ctx: Context) -> Any:
        yield Send(2, b"\x00")
        while True:
            msg = yield Wait()
            yield Compute(10)
            yield Send(msg.sender, msg.data)

    def pong(ctx: Context) -> Any:
        while True:
            msg = yield Wait()
            yield Send(msg.sender, msg.data)

    def build(m: Machine) -> None:
        m.add_pu("a", costs=CostModel(switch_us=0))
        m.add_process("a", 1, "ping", ping, priority=2)
        m.add_process("a", 2, "pong", pong, priority=1)

    events = _both_ways(build, 3_000)
    assert [e for e in events if getattr(e, "cause", None) == "preempt"]


def test_a_remote_reply_wakes_its_sender_across_the_link() -> None:
    """Sends to another PU from the burst, their arrival and the woken parent."""

    def parent(ctx: Context) -> Any:
        yield Send(("b", 1), b"\x00abc")
        while True:
            msg = yield Wait()
            yield Compute(5)
            yield Send(msg.sender, msg.data)

    def child(ctx: Context) -> Any:
        while True:
            msg = yield Wait()
            yield Send(msg.sender, msg.data[:2])
            yield Send(("a", 1), b"\x01")  # a second message queues behind on the wire

    def build(m: Machine) -> None:
        m.add_pu("a", pool_bytes=64)
        m.add_pu("b", pool_bytes=24)  # full at times: arrivals wait for a buffer
        m.add_link("a", "b", per_msg_us=40, per_byte_us=3)
        m.add_process("a", 1, "parent", parent, priority=2, children=[("b", 1)])
        m.add_process("b", 1, "child", child, priority=1)

    events = _both_ways(build, 20_000)
    assert [e for e in events if _kind(e) == "link_rx"]


def _pingpong(m: Machine, stop_at: int = 0) -> None:
    """Two processes of one PU bounce a message: one burst runs the whole exchange.

    With ``stop_at``, the sender stops the machine from inside its program at that
    step, as a signal's handler (``interrupt_guard``) would at any moment.
    """

    def ping(ctx: Context) -> Any:
        yield Send(2, b"\x00abc")
        steps = 0
        while True:
            msg = yield Wait()
            yield Compute(100)
            steps += 1
            if steps == stop_at:
                m.stop("interrupted")
            yield Send(msg.sender, msg.data)

    def pong(ctx: Context) -> Any:
        while True:
            msg = yield Wait()
            yield Compute(100)
            yield Send(msg.sender, msg.data)

    m.add_pu("a", pool_bytes=4096)
    m.add_process("a", 1, "ping", ping, priority=2)
    m.add_process("a", 2, "pong", pong, priority=1)


def test_long_bursts_are_cut_into_the_plain_loops_batches() -> None:
    """A burst that runs ahead for ~40,000 events flushes exactly where the plain loop
    does (its budget bounds the record buffer): the same batches, the same count off."""
    runs = []
    for fast, trace in ((True, True), (False, True), (True, False)):
        sink = _Batches() if trace else None
        m = Machine(sink=sink, trace=trace)
        m.fast = fast
        _pingpong(m)
        reason = m.run(400_000)
        runs.append((reason, final_state(m), sink.batches if sink is not None else None))
    assert runs[0] == runs[1]
    assert runs[2][:2] == runs[0][:2]
    batches = runs[0][2]
    assert batches is not None and len(batches) >= 3  # flushed at least twice before its end


def test_a_stop_from_outside_the_run_is_seen_within_a_burst() -> None:
    """A stop that no SVC asks for (a signal's handler) ends even a run that is one
    burst, within ``_LOOK`` events of the moment it was asked."""
    for trace in (True, False):
        m = Machine(sink=ListSink() if trace else None, trace=trace)
        _pingpong(m, stop_at=50)
        assert m.run(10**12, max_events=10**9) == "interrupted"
        assert 50 * 10 < m.events_emitted < 50 * 11 + burst._LOOK
