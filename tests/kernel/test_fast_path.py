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
from yamabico.kernel import Compute, Context, Machine, Send, Wait
from yamabico.trace import ListSink


class _Batches:
    """A sink keeping the raw batches, to compare records and batch boundaries."""

    def __init__(self) -> None:
        self.batches: list[tuple[int, list[Any]]] = []

    def emit_batch(self, seq: int, records: list[Any]) -> None:
        self.batches.append((seq, records))


def _run(scenario: FuzzScenario, *, fast: bool, trace: bool = True) -> tuple[Any, ...]:
    sink = _Batches()
    m = build_machine(scenario, sink=sink if trace else None)
    m.fast = fast
    reason = m.run(scenario.until_us, max_events=scenario.max_events or 3_000)
    return reason, m.now_us, m.events_emitted, sink.batches


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(fuzz_machines())
def test_generated_machines_give_the_same_records_fast_or_not(scenario: FuzzScenario) -> None:
    fast, general = _run(scenario, fast=True), _run(scenario, fast=False)
    assert fast == general
    reason, now, count, _ = _run(scenario, fast=True, trace=False)
    assert (reason, now, count) == fast[:3]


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
