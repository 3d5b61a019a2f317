"""What the explorer reads off the kernel's flat records equals what the events say.

``yamabico.explore.trail`` reads footprints, findings and the final state off the
records, never building an event Struct; here each is compared, on generated
machines, with the same thing computed from the events (the reference, as the
explorer computed it before it read records).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from itertools import pairwise

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from yamabico.explore.trail import final_state, footprints
from yamabico.fuzz.scenario import FuzzScenario, build_machine
from yamabico.fuzz.strategies import GenConfig, machines
from yamabico.kernel import Machine
from yamabico.kernel.choice import WORLD, ScheduleChooser
from yamabico.trace.events import Event, Fault, MsgReceive, MsgSend, RunEnd, Svc
from yamabico.trace.records import events as to_events
from yamabico.trace.sink import ListSink

SMALL = GenConfig(max_pus=3, max_processes=4, max_ops=8, max_jobs=2)


def _run(scenario: FuzzScenario) -> tuple[Machine, list[tuple[int, list[object]]], list[Event]]:
    sink = ListSink()
    m = build_machine(scenario, seed=0, sink=sink)
    m.chooser = ScheduleChooser(())  # the choice loop, as an explored run takes
    m.run(20_000, max_events=5_000)
    batches = list(sink.batches())
    events = [e for seq, records in batches for e in to_events(seq, records)]
    return m, batches, events


def _footprint_of(events: Sequence[Event]) -> set[str]:
    out = {e.pu for e in events}
    return out | {WORLD} if any(type(e) is Svc and e.svc == "io" for e in events) else out


def _final_state_of(machine: Machine, events: Sequence[Event]) -> str:
    sends: dict[int, MsgSend] = {}
    received: dict[str, list[object]] = {}
    sent: dict[str, list[object]] = {}
    end = ""
    for e in events:
        if isinstance(e, MsgSend):
            sends[e.msg] = e
            sent.setdefault(f"{e.src_pu}/{e.src_pid}", []).append([e.dst_pu, e.dst_pid, e.data])
        elif isinstance(e, MsgReceive):
            s = sends[e.msg]
            received.setdefault(f"{e.pu}/{e.pid}", []).append([s.src_pu, s.src_pid, s.data])
        elif isinstance(e, RunEnd):
            end = e.reason
    procs = {}
    for name, pu in machine.pus.items():
        for pid, proc in pu.procs.items():
            queue = [[q[1][0], q[1][1], q[2].hex()] for q in proc.queue]
            procs[f"{name}/{pid}"] = [proc.state, proc.faulted, queue]
    pools = {name: pu.pool.used for name, pu in machine.pus.items()}
    blob = json.dumps([procs, pools, received, sent, end], sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(machines(SMALL), st.data())
def test_footprints_of_any_stretches_are_the_events(
    scenario: FuzzScenario, data: st.DataObject
) -> None:
    _, batches, events = _run(scenario)
    n = len(events)
    marks = sorted(data.draw(st.sets(st.integers(0, n - 1), max_size=8)))
    first = data.draw(st.integers(0, len(batches)))
    skipped = sum(len(to_events(0, r)) for _, r in batches[:first])  # events before batch first
    got = footprints(batches, first, marks)
    bounds = [*marks, n]
    want = [_footprint_of(events[max(a, skipped) : max(b, skipped)]) for a, b in pairwise(bounds)]
    assert got == want


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(machines(SMALL))
def test_the_final_state_and_findings_are_the_events(scenario: FuzzScenario) -> None:
    machine, batches, events = _run(scenario)
    state, faults = final_state(machine, batches, "injected fault")
    assert state == _final_state_of(machine, events)
    assert faults == [(e.pu, e.pid, e.error) for e in events if isinstance(e, Fault)]


def test_a_finding_is_told_from_an_injected_fault() -> None:
    m = Machine(sink=None, trace=False)  # only its PUs are read: none here
    batches = [(0, [13, 5, "a", 1, "injected fault: halt", 13, 6, "b", 2, "ValueError: x"])]
    state, faults = final_state(m, batches, "injected fault")
    assert faults == [("b", 2, "ValueError: x")]
    assert len(state) == 16
