"""The corners of docs/invariants.md: one fault, judged as the page says, reported once.

Each test plants one fault in a valid trace and asserts exactly which invariants
fail, at which events. The decisions of "Resynchronising" and of the rules the
trace contract leaves open are tested for the reading chosen and against the
readings rejected.
"""

from __future__ import annotations

from collections.abc import Sequence

import msgspec
import pytest

from tests.verify.builder import TraceBuilder, baseline, find, renumber, replace
from yamabico.trace.events import BufAlloc, BufFree, Event, MsgDeliver, MsgReceive, State, Svc
from yamabico.verify import Report, verify


def assert_only(report: Report, expected: dict[str, list[int]]) -> None:
    """Exactly the invariants of ``expected`` fail, each with violations at its seqs."""
    got = {r.id: [v.seq for v in r.violations] for r in report.invariants if r.count}
    assert got == expected, [str(v) for r in report.invariants for v in r.violations]


@pytest.fixture(scope="module")
def base() -> list[Event]:
    return baseline()


def _at(events: Sequence[Event], i: int, cls: type[Event], **fields: object) -> Event:
    """An event of ``cls`` at the time and PU of event ``i`` (seq fixed by renumber)."""
    e = events[i]
    return cls(seq=0, t=e.t, pu=fields.pop("pu", e.pu), **fields)  # type: ignore[arg-type]


# -- buffers-freed: a local message lives in one buffer --------------------------------------


def test_a_local_message_delivered_in_a_second_buffer_fails_buffers_freed(
    base: list[Event],
) -> None:
    # Message 2 (A/1 -> A/2, local, buffer 2) is queued in a fresh buffer 99; its send
    # buffer is freed at once, before the receipt; buffer 99 is freed after it.
    d = find(base, "msg_deliver", msg=2)
    f = find(base, "buf_free", buf=2)
    out = [
        *base[:d],
        _at(base, d, BufAlloc, buf=99, size=2, msg=2),
        replace(base, d, buf=99)[d],
        _at(base, d, BufFree, buf=2),
        *base[d + 1 : f],
        replace(base, f, buf=99)[f],
        *base[f + 1 :],
    ]
    out = renumber(out)
    assert_only(verify(out), {"buffers-freed": [d + 1]})


# -- pid-range: every pid is looked up -------------------------------------------------------


def test_pid_range_judges_the_receipt_of_an_unknown_message_by_an_undeclared_pid(
    base: list[Event],
) -> None:
    i = find(base, "svc", svc="compute")
    out = renumber([*base[:i], _at(base, i, MsgReceive, msg=99, pid=9), *base[i:]])
    assert_only(verify(out), {"exactly-once-delivery": [i], "pid-range": [i]})


def test_pid_range_judges_the_delivery_of_an_unknown_message_to_an_undeclared_pid(
    base: list[Event],
) -> None:
    i = find(base, "svc", svc="compute")
    out = renumber([*base[:i], _at(base, i, MsgDeliver, msg=99, pid=9, buf=1), *base[i:]])
    assert_only(verify(out), {"exactly-once-delivery": [i], "pid-range": [i]})


# -- single-running: the first runner runs until the log takes it off --------------------------


def _two_runners() -> list[Event]:
    """A/2 runs; A/1 is dispatched too, then waits; A/2 runs on, A/3 stays active."""
    b = TraceBuilder()
    b.proc("A", 1, "P", 10).proc("A", 2, "Q", 20).proc("A", 3, "R", 5).boot()
    events = list(b.events)  # ... Q (20) runs; P and R are active
    assert isinstance(events[-1], State) and events[-1].pid == 2
    t = 10
    events += [
        State(seq=0, t=0, pu="A", pid=1, from_="active", to="running", cause="dispatch"),
        Svc(seq=0, t=t, pu="A", pid=1, svc="wait", args={}, status="ok"),
        State(seq=0, t=t, pu="A", pid=1, from_="running", to="wait", cause="wait"),
        Svc(seq=0, t=50, pu="A", pid=2, svc="compute", args={"us": 50}, status="ok"),
    ]
    b.events = events
    b.t = 100
    return renumber(b.end())


def test_a_second_runner_leaves_the_first_one_running() -> None:
    events = _two_runners()
    dispatch = find(events, "state", pid=1, to="running")
    # The PU is busy from 0 to the end (Q never leaves the processor): the whole run is
    # busy; Q (20) runs while R (5) is active, which is no priority-dispatch fault.
    assert_only(
        verify(events),
        {"single-running": [dispatch], "occupancy-under-100": [len(events) - 1]},
    )


def test_the_first_runner_leaves_the_processor_when_the_log_takes_it_off() -> None:
    events = _two_runners()
    # Q, too, waits at t=60: the PU is then idle while R is active.
    extra: list[Event] = [
        Svc(seq=0, t=60, pu="A", pid=2, svc="wait", args={}, status="ok"),
        State(seq=0, t=60, pu="A", pid=2, from_="running", to="wait", cause="wait"),
    ]
    out = renumber([*events[:-1], *extra, events[-1]])
    dispatch = find(out, "state", pid=1, to="running")
    assert_only(verify(out), {"single-running": [dispatch], "priority-dispatch": [len(out) - 2]})


# -- wait-by-svc: an event is judged at the current instant ----------------------------------


def test_a_transition_whose_t_steps_back_fails_only_seq_gap_free(base: list[Event]) -> None:
    i = find(base, "state", pid=2, to="wait")  # right after its wait SVC at t=50
    out = replace(base, i, t=base[i].t - 10)
    assert_only(verify(out), {"seq-gap-free": [i]})


def test_an_svc_whose_t_steps_back_is_judged_at_the_current_instant(base: list[Event]) -> None:
    i = find(base, "svc", pu="B", svc="wait")  # the second event at t=50
    out = replace(base, i, t=base[i].t - 10)
    assert_only(verify(out), {"seq-gap-free": [i]})


# -- no-self-wake: only a wake from wait is a wake-up ----------------------------------------


def test_a_preemption_with_cause_message_is_only_a_legal_transitions_matter(
    base: list[Event],
) -> None:
    i = find(base, "state", pid=1, from_="running", to="active")
    assert_only(verify(replace(base, i, cause="message")), {"legal-transitions": [i]})
    out = replace(base, i, cause="message", msg=3)  # a message not queued for it
    assert_only(verify(out), {"legal-transitions": [i]})


# -- exactly-once-delivery: a failed link event still moves the message -----------------------


def test_a_link_rx_from_the_wrong_pu_is_reported_once(base: list[Event]) -> None:
    i = find(base, "link_rx", msg=4)
    assert_only(verify(replace(base, i, from_pu="C")), {"exactly-once-delivery": [i]})


def test_a_link_rx_on_the_wrong_pu_is_reported_once(base: list[Event]) -> None:
    # The arrival is recorded on A, its buffer allocated on B as it should be.
    i = find(base, "link_rx", msg=4)
    assert_only(verify(replace(base, i, pu="A")), {"exactly-once-delivery": [i]})


def test_a_link_tx_to_the_wrong_pu_is_reported_once(base: list[Event]) -> None:
    i = find(base, "link_tx", msg=4)
    assert_only(verify(replace(base, i, to_pu="C")), {"exactly-once-delivery": [i]})


def test_a_link_rx_with_no_link_tx_is_reported_once_and_carries_the_message(
    base: list[Event],
) -> None:
    # Rejected reading: the message is not carried, and the free of its source buffer
    # (and its delivery) would be reported again.
    tx = find(base, "link_tx", msg=4)
    out = renumber([e for j, e in enumerate(base) if j != tx])
    assert_only(verify(out), {"exactly-once-delivery": [find(out, "link_rx", msg=4)]})


# -- exactly-once-delivery: the receiver is whoever the log delivers to -----------------------


def _delivered_to_another() -> tuple[list[Event], int]:
    """P sends to its child Q; the log delivers the message to R, which plays Q's part."""
    b = TraceBuilder().proc("A", 1, "P", 5, children=[("A", 2)])
    b.proc("A", 2, "Q", 1).proc("A", 3, "R", 1).boot()
    b.advance(10).wait("A").advance(10).wait("A").advance(10).wait("A")  # all wait
    b.advance(100).rcs(("A", 1), b"\x00")  # a job command starts P
    b.advance(10).send("A", ("A", 2), b"\x00")
    b.advance(10).wait("A").advance(10).wait("A").advance(10)
    events = b.end()
    assert verify(events).ok
    d = find(events, "msg_deliver", msg=2)
    out = [
        msgspec.structs.replace(e, pid=3) if j >= d and getattr(e, "pid", None) == 2 else e
        for j, e in enumerate(events)
    ]
    return out, d


def test_a_delivery_to_another_declared_process_is_reported_once() -> None:
    # R is woken by the message, receives it and frees its buffer: the log's receiver.
    events, d = _delivered_to_another()
    assert_only(verify(events), {"exactly-once-delivery": [d]})


# -- the readings docs/invariants.md chooses where the contract is silent ----------------------


def test_a_remote_delivery_without_link_rx_fails_buffers_freed_in_either_order(
    base: list[Event],
) -> None:
    # Rejected reading: buffers-freed fails only when the source buffer is freed before
    # the delivery within the instant. The rule: a source buffer may be freed only
    # after a link_rx carried its message, whatever else the log says of the message.
    rx = find(base, "link_rx", msg=4)
    free, deliver = rx + 1, rx + 2
    assert isinstance(base[free], BufFree) and isinstance(base[deliver], MsgDeliver)
    first_free = [e for j, e in enumerate(base) if j != rx]
    first_deliver = [*base[:rx], base[deliver], base[free], *base[deliver + 1 :]]
    for out, free_at, deliver_at in (
        (first_free, rx, rx + 1),
        (first_deliver, rx + 1, rx),
    ):
        out = renumber(out)
        assert_only(
            verify(out),
            {"exactly-once-delivery": [deliver_at], "buffers-freed": [free_at]},
        )


def test_a_remote_delivery_without_link_rx_may_keep_its_source_buffer(
    base: list[Event],
) -> None:
    # ... and a source buffer held to the end is right: the link never carried it.
    rx = find(base, "link_rx", msg=4)
    out = renumber([e for j, e in enumerate(base) if j not in (rx, rx + 1)])
    assert_only(verify(out), {"exactly-once-delivery": [rx]})


def test_a_delivery_to_an_undeclared_pid_counts_as_a_delivery(base: list[Event]) -> None:
    # Rejected reading: the event is ignored, and the message then fails again at the
    # end as never delivered. The alarm (message 6) is delivered to A/9, and nothing
    # else happens to it.
    d = find(base, "msg_deliver", msg=6)
    end = len(base) - 1
    out = renumber([*base[:d], replace(base, d, pid=9)[d], base[end]])
    assert_only(verify(out), {"pid-range": [d], "exactly-once-delivery": [d]})


def test_a_local_message_never_delivered_keeps_its_buffer(base: list[Event]) -> None:
    # Rejected reading: its buffer, held at the end, fails buffers-freed as well. The
    # message is still in its one buffer, unprocessed: holding it is right.
    d = find(base, "msg_deliver", msg=6)
    send = find(base, "msg_send", msg=6)
    out = renumber([*base[:d], base[-1]])
    assert_only(verify(out), {"exactly-once-delivery": [send]})
