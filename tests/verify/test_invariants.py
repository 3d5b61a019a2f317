"""One planted fault per invariant: it fails exactly that invariant at the right seq,
and the same trace repaired (the valid baseline) passes every invariant."""

from __future__ import annotations

from collections.abc import Sequence

import msgspec
import pytest

from tests.verify.builder import (
    TraceBuilder,
    baseline,
    delete,
    find,
    insert,
    renumber,
    replace,
)
from yamabico.trace.events import Event, Proc, RunEnd, State, Svc
from yamabico.verify import IDS, Report, verify


def failing(events: Sequence[Event], **kw: object) -> Report:
    """Verify and return the report (for asserts on its failures)."""
    return verify(events, **kw)  # type: ignore[arg-type]


def assert_only(report: Report, invariant: str, seqs: list[int]) -> None:
    """Exactly ``invariant`` fails, with violations at ``seqs`` (in order)."""
    assert report.failed == [invariant], [str(v) for r in report.invariants for v in r.violations]
    got = [v.seq for v in report.result(invariant).violations]
    assert got == seqs, [str(v) for v in report.result(invariant).violations]


@pytest.fixture(scope="module")
def base() -> list[Event]:
    return baseline()


def test_baseline_passes_every_invariant(base: list[Event]) -> None:
    report = verify(base)
    assert report.ok, report.failed
    assert [r.id for r in report.invariants] == list(IDS)
    assert report.complete and report.events == len(base)


# -- log-complete --------------------------------------------------------------------------


def test_log_complete_fails_without_run_end(base: list[Event]) -> None:
    cut = base[:-1]
    report = verify(cut)
    assert_only(report, "log-complete", [cut[-1].seq])
    assert not report.complete


def test_log_complete_fails_on_an_event_after_run_end(base: list[Event]) -> None:
    end = base[-1]
    assert isinstance(end, RunEnd)
    extra = msgspec.structs.replace(end, seq=end.seq + 1)
    assert_only(verify([*base, extra]), "log-complete", [end.seq + 1])


def test_log_complete_fails_when_the_source_says_it_is_cut(base: list[Event]) -> None:
    report = verify(base, problem="the file is cut short at byte 100")
    assert_only(report, "log-complete", [base[-1].seq])
    assert "cut short" in report.result("log-complete").violations[0].message


def test_log_complete_fails_on_an_empty_log() -> None:
    report = verify([])
    assert report.failed == ["log-complete"]


# -- seq-gap-free --------------------------------------------------------------------------


def test_seq_gap_free_fails_on_a_missing_event(base: list[Event]) -> None:
    i = find(base, "svc", svc="compute")
    gapped = [e for j, e in enumerate(base) if j != i]  # not renumbered
    assert_only(verify(gapped), "seq-gap-free", [i + 1])


def test_seq_gap_free_fails_on_a_repeated_seq(base: list[Event]) -> None:
    i = find(base, "svc", svc="compute")
    repeated = replace(base, i, seq=i - 1)
    assert_only(verify(repeated), "seq-gap-free", [i - 1, i + 1])


def test_seq_gap_free_fails_when_t_goes_back(base: list[Event]) -> None:
    i = find(base, "svc", svc="compute")
    back = replace(base, i, t=base[i - 1].t - 10)
    assert_only(verify(back), "seq-gap-free", [i])


def test_seq_gap_free_fails_when_the_first_seq_is_not_zero(base: list[Event]) -> None:
    shifted = [msgspec.structs.replace(e, seq=e.seq + 5) for e in base]
    assert_only(verify(shifted), "seq-gap-free", [5])


# -- pid-range -----------------------------------------------------------------------------


def test_pid_range_fails_on_an_undeclared_pid(base: list[Event]) -> None:
    i = find(base, "svc", svc="compute")
    assert_only(verify(replace(base, i, pid=9)), "pid-range", [i])


def test_pid_range_fails_on_a_pid_over_255(base: list[Event]) -> None:
    extra = Proc(seq=0, t=0, pu="B", pid=256, name="BIG", priority=1, program="big")
    assert_only(verify(insert(base, 3, extra)), "pid-range", [3])


def test_pid_range_fails_on_a_duplicate_pid(base: list[Event]) -> None:
    extra = Proc(seq=0, t=0, pu="A", pid=2, name="TWIN", priority=1, program="twin")
    assert_only(verify(insert(base, 3, extra)), "pid-range", [3])


def test_pid_range_fails_on_an_undeclared_child(base: list[Event]) -> None:
    bad = replace(base, 0, children=[("A", 2), ("B", 1), ("B", 7)])
    assert_only(verify(bad), "pid-range", [0])


def test_pid_range_fails_on_an_svc_of_pid_0(base: list[Event]) -> None:
    i = find(base, "svc", svc="compute")
    assert_only(verify(replace(base, i, pid=0)), "pid-range", [i])


def test_pid_range_fails_on_a_message_to_pid_0(base: list[Event]) -> None:
    # The alarm at the end, re-addressed to RCS itself: nothing else is touched by it
    # except its delivery, so drop the delivery, wake and the rest of the run.
    i = find(base, "msg_send", src_pid=0, key=7)
    cut = [*base[:i], msgspec.structs.replace(base[i], dst_pid=0)]
    end = RunEnd(seq=0, t=base[i].t, pu="A", reason="duration", t_end=base[i].t)
    report = verify(renumber([*cut, end]))
    # It can never be delivered either: exactly-once-delivery fails with it.
    assert report.failed == ["pid-range", "exactly-once-delivery"]
    assert report.result("pid-range").violations[0].seq == i


# -- no-dynamic-processes ------------------------------------------------------------------


def test_no_dynamic_processes_fails_on_a_late_proc(base: list[Event]) -> None:
    i = find(base, "msg_send", msg=1)
    late = Proc(seq=0, t=base[i].t, pu="B", pid=2, name="LATE", priority=1, program="late")
    assert_only(verify(insert(base, i, late)), "no-dynamic-processes", [i])


def test_no_dynamic_processes_fails_on_a_late_boot(base: list[Event]) -> None:
    # Declared at power-on, but booted only after B has begun running.
    extra = Proc(seq=0, t=0, pu="B", pid=2, name="LATE", priority=1, program="late")
    with_proc = insert(base, 3, extra)
    i = find(with_proc, "svc", pu="B")
    boot = State(seq=0, t=with_proc[i].t, pu="B", pid=2, from_=None, to="active", cause="boot")
    # It boots just as S starts waiting, and is dispatched at once.
    j = find(with_proc, "state", pu="B", to="wait")
    dispatch = State(
        seq=0, t=with_proc[j].t, pu="B", pid=2, from_="active", to="running", cause="dispatch"
    )
    wait_svc = msgspec.structs.replace(with_proc[i], pid=2, t=with_proc[j].t + 10)
    sleep = State(
        seq=0, t=with_proc[j].t + 10, pu="B", pid=2, from_="running", to="wait", cause="wait"
    )
    out = list(with_proc)
    out[j + 1 : j + 1] = [boot, dispatch, wait_svc, sleep]
    out = renumber(sorted(out, key=lambda e: e.t))  # keep time order (stable)
    k = find(out, "state", pid=2, pu="B", cause="boot")
    assert_only(verify(out), "no-dynamic-processes", [k])


# -- legal-transitions ---------------------------------------------------------------------


def test_legal_transitions_fails_on_a_wrong_cause(base: list[Event]) -> None:
    i = find(base, "state", cause="preempt")
    assert_only(verify(replace(base, i, cause="wait")), "legal-transitions", [i])


def test_legal_transitions_fails_on_a_from_that_is_not_the_tracked_state(
    base: list[Event],
) -> None:
    i = find(base, "state", pid=1, pu="A", cause="dispatch", nth=1)
    assert_only(verify(replace(base, i, from_="wait")), "legal-transitions", [i])


def test_legal_transitions_fails_on_an_edge_not_in_figure_4(base: list[Event]) -> None:
    b = TraceBuilder().proc("A", 1, "P", 1).boot()
    b.advance(10).wait("A").advance(10)
    events = b.end()
    # wait -> running directly (skipping active): not an edge of Figure 4.
    i = find(events, "run_end")
    bad = State(seq=0, t=events[i].t, pu="A", pid=1, from_="wait", to="running", cause="message")
    assert_only(verify(insert(events, i, bad)), "legal-transitions", [i])


def test_legal_transitions_fails_when_a_faulted_process_runs_again() -> None:
    b = TraceBuilder().proc("A", 1, "P", 1).boot()
    b.advance(10).fault("A").advance(10)
    events = b.end()
    i = find(events, "run_end")
    again = State(
        seq=0, t=events[i].t, pu="A", pid=1, from_="active", to="running", cause="dispatch"
    )
    t = events[i].t
    wait_svc = Svc(seq=0, t=t, pu="A", pid=1, svc="wait", args={}, status="ok")
    sleep = State(seq=0, t=t, pu="A", pid=1, from_="running", to="wait", cause="wait")
    out = renumber([*events[:i], again, wait_svc, sleep, *events[i:]])
    assert_only(verify(out), "legal-transitions", [i])


def test_legal_transitions_fails_on_a_second_fault() -> None:
    b = TraceBuilder().proc("A", 1, "P", 1).boot()
    b.advance(10).fault("A").advance(10)
    events = b.end()
    i = find(events, "fault")
    assert_only(verify(insert(events, i + 1, events[i])), "legal-transitions", [i + 1])


# -- single-running ------------------------------------------------------------------------


def test_single_running_fails_on_a_dispatch_before_the_preemption(base: list[Event]) -> None:
    i = find(base, "state", cause="preempt")
    swapped = list(base)
    swapped[i], swapped[i + 1] = swapped[i + 1], swapped[i]
    assert_only(verify(renumber(swapped)), "single-running", [i])


def test_single_running_fails_on_an_svc_of_a_waiting_process(base: list[Event]) -> None:
    i = find(base, "svc", svc="compute")  # P computes while C waits
    assert_only(verify(replace(base, i, pid=2)), "single-running", [i])


# -- priority-dispatch ---------------------------------------------------------------------


def test_priority_dispatch_fails_when_a_lower_priority_runs(base: list[Event]) -> None:
    # C declared below P: C runs at boot and preempts P at 1360 us while P is active.
    report = verify(replace(base, 1, priority=5))
    boot_dispatch = find(base, "state", pu="A", cause="dispatch")
    c_dispatch = find(base, "state", pu="A", pid=2, cause="dispatch", nth=1)
    assert_only(report, "priority-dispatch", [boot_dispatch, c_dispatch])


def test_priority_dispatch_fails_when_the_pu_idles_with_an_active_process(
    base: list[Event],
) -> None:
    wake = find(base, "state", pu="A", pid=1, cause="message")
    late = replace(base, wake + 1, t=base[wake].t + 30)  # dispatched 30 us late
    late = replace(late, wake + 2, t=base[wake].t + 30)
    assert_only(verify(late), "priority-dispatch", [wake])


def test_priority_dispatch_lets_equal_priorities_wait_their_turn() -> None:
    b = TraceBuilder().proc("A", 1, "P", 5, children=[("A", 2)]).proc("A", 2, "Q", 5).boot()
    b.advance(10).send("A", ("A", 2))  # Q stays active: equal priority never preempts
    b.advance(10).wait("A")  # P waits, Q runs
    b.advance(10).wait("A").advance(10).wait("A").advance(10)
    assert verify(b.end()).ok


# -- wait-by-svc ---------------------------------------------------------------------------


def test_wait_by_svc_fails_without_the_wait_svc(base: list[Event]) -> None:
    i = find(base, "state", pu="A", pid=1, to="wait", nth=1)
    svc = max(j for j in range(i) if base[j].pu == "A" and getattr(base[j], "svc", "") == "wait")
    assert_only(verify(delete(base, svc)), "wait-by-svc", [i - 1])


def test_wait_by_svc_fails_on_waiting_after_the_wait_svc_returned_a_message(
    base: list[Event],
) -> None:
    # P's wait returns C's queued answer; P may not also go to wait on that same SVC.
    r = find(base, "msg_receive", msg=3)
    sleep = State(seq=0, t=base[r].t, pu="A", pid=1, from_="running", to="wait", cause="wait")
    nxt = find(base, "svc", pu="A", pid=1, svc="wait", nth=2)  # its next wait
    out = [*base[: r + 1], sleep, *base[nxt + 3 :]]  # ... instead of waiting again
    report = verify(renumber(out))
    assert report.failed == ["wait-by-svc", "buffers-freed"]  # buffer 3 is never freed
    assert report.result("wait-by-svc").violations[0].seq == r + 1


def test_wait_by_svc_fails_on_waiting_with_a_queued_message(base: list[Event]) -> None:
    # P calls wait with C's answer queued, but goes to wait instead of taking it.
    r = find(base, "msg_receive", msg=3)
    sleep = State(seq=0, t=base[r].t, pu="A", pid=1, from_="running", to="wait", cause="wait")
    out = [*base[:r], sleep, *base[r + 4 :]]  # drop its receive, next wait, free, sleep
    report = verify(renumber(out))
    # ... and again at each later wait: the message stays queued to the end.
    assert_only(report, "wait-by-svc", [r, r + 24, r + 33])


def test_wait_by_svc_fails_when_a_delivered_message_does_not_wake(base: list[Event]) -> None:
    wake = find(base, "state", pu="A", pid=1, cause="message", msg=5)
    out = [*base[:wake], *base[wake + 6 :]]  # no wake, dispatch, receive, wait, free, sleep
    report = verify(renumber(out))
    assert report.failed == ["wait-by-svc"]
    assert report.result("wait-by-svc").violations[0].seq == wake - 1  # its delivery


# -- no-self-wake --------------------------------------------------------------------------


def test_no_self_wake_fails_on_a_wake_by_a_message_not_queued(base: list[Event]) -> None:
    i = find(base, "state", pid=2, cause="message")
    assert_only(verify(replace(base, i, msg=3)), "no-self-wake", [i])


def test_no_self_wake_fails_on_a_send_to_oneself() -> None:
    b = TraceBuilder().proc("A", 1, "P", 5).boot()
    b.advance(10)
    b.send("A", ("A", 1), b"\x00", force=True)
    b.advance(10).wait("A").advance(10).wait("A").advance(10)
    events = b.end()
    assert_only(verify(events), "no-self-wake", [find(events, "msg_send")])


def test_no_self_wake_passes_alarms_from_rcs() -> None:
    b = TraceBuilder().proc("A", 1, "P", 5).boot()
    b.advance(10).alarm("A", 100).advance(10).wait("A").advance(100)
    b.rcs(("A", 1), b"\x07")
    b.advance(10).wait("A").advance(10)
    assert verify(b.end()).ok


# -- message-length ------------------------------------------------------------------------


def test_message_length_fails_when_len_does_not_match_data(base: list[Event]) -> None:
    i = find(base, "msg_send", msg=2)
    assert_only(verify(replace(base, i, len=3)), "message-length", [i])


def test_message_length_fails_on_a_wrong_key(base: list[Event]) -> None:
    i = find(base, "msg_send", msg=2)
    assert_only(verify(replace(base, i, key=5)), "message-length", [i])


def test_message_length_fails_over_255_bytes(base: list[Event]) -> None:
    i = find(base, "msg_send", msg=2)
    big = replace(base, i, len=256, data="00" * 256)
    assert_only(verify(big), "message-length", [i])


def test_message_length_fails_on_uppercase_hex(base: list[Event]) -> None:
    i = find(base, "msg_send", msg=4)
    assert_only(verify(replace(base, i, data="02AB20")), "message-length", [i])


def test_message_length_passes_an_empty_message_with_a_null_key() -> None:
    b = TraceBuilder().proc("A", 1, "P", 5, children=[("A", 2)]).proc("A", 2, "CD", 1).boot()
    b.advance(10).send("A", ("A", 2), b"")  # CD's "finished" is a null message
    b.advance(10).wait("A").advance(10).wait("A").advance(10).wait("A").advance(10)
    events = b.end()
    assert verify(events).ok
    i = find(events, "msg_send")
    assert_only(verify(replace(events, i, key=0)), "message-length", [i])


# -- exactly-once-delivery -----------------------------------------------------------------


def test_exactly_once_fails_on_a_receive_before_delivery(base: list[Event]) -> None:
    i = find(base, "msg_deliver", msg=3)
    out = delete(base, i)
    assert_only(verify(out), "exactly-once-delivery", [find(out, "msg_receive", msg=3)])


def test_exactly_once_fails_on_a_second_receive(base: list[Event]) -> None:
    i = find(base, "msg_receive", msg=3)
    out = insert(base, i + 1, base[i])
    assert_only(verify(out), "exactly-once-delivery", [i + 1])


def _two_jobs() -> list[Event]:
    """RCS sends P two messages at one instant while P runs; P takes both."""
    b = TraceBuilder().proc("A", 1, "P", 5).boot()
    b.advance(10)
    b.rcs(("A", 1), b"\x00")
    b.rcs(("A", 1), b"\x01")
    b.advance(10).wait("A").advance(10).wait("A").advance(10).wait("A").advance(10)
    return b.end()


def test_exactly_once_fails_when_a_message_overtakes_one_from_the_same_sender() -> None:
    events = _two_jobs()
    assert verify(events).ok
    d1, d2 = find(events, "msg_deliver", msg=1), find(events, "msg_deliver", msg=2)
    # alloc 1, send 1, deliver 1, alloc 2, send 2, deliver 2 -> deliver 2 before deliver 1
    out = list(events)
    out[d1 : d2 + 1] = [*events[d1 + 1 : d2], events[d2], events[d1]]
    out = renumber(out)
    assert_only(verify(out), "exactly-once-delivery", [find(out, "msg_deliver", msg=2)])


def test_exactly_once_fails_on_a_message_never_delivered() -> None:
    events = _two_jobs()
    d2, r2 = find(events, "msg_deliver", msg=2), find(events, "msg_receive", msg=2)
    f2 = find(events, "buf_free", buf=2)
    out = renumber([e for j, e in enumerate(events) if j not in (d2, r2, f2)])
    assert_only(verify(out), "exactly-once-delivery", [find(out, "msg_send", msg=2)])


def test_exactly_once_fails_on_a_delivery_to_another_process(base: list[Event]) -> None:
    b = TraceBuilder().proc("A", 1, "P", 5, children=[("A", 2)]).proc("A", 2, "Q", 1)
    b.proc("A", 3, "R", 1).boot()
    b.advance(10).send("A", ("A", 2))
    b.advance(10).wait("A").advance(10).wait("A").advance(10).wait("A").advance(10)
    b.wait("A").advance(10)
    events = b.end()
    assert verify(events).ok
    i = find(events, "msg_deliver")
    report = verify(replace(events, i, pid=3))
    # R then goes to wait with Q's message queued for it: wait-by-svc fails with it.
    assert report.failed == ["wait-by-svc", "exactly-once-delivery"]
    assert report.result("exactly-once-delivery").violations[0].seq == i


def test_exactly_once_accepts_messages_still_in_transit_at_the_end(base: list[Event]) -> None:
    tx = find(base, "link_tx", msg=5)
    cut = [*base[: tx + 1]]
    t = cut[-1].t + 10
    # S waits; the run ends while message 5 is on the wire (its buffer still held).
    s = find(base, "svc", pu="B", svc="wait", nth=1)
    rest = [msgspec.structs.replace(e, t=e.t) for e in base[tx + 1 : s + 3]]
    out = renumber(
        [*cut, *rest, RunEnd(seq=0, t=t + 1000, pu="A", reason="duration", t_end=t + 1000)]
    )
    report = verify(out)
    assert report.ok, [str(v) for r in report.invariants for v in r.violations]


def _renamed(events: Sequence[Event], field: str, old: int, new: int) -> list[Event]:
    """The trace with every ``field`` (``msg`` or ``buf``) equal to ``old`` set to ``new``."""
    return [
        msgspec.structs.replace(e, **{field: new}) if getattr(e, field, None) == old else e
        for e in events
    ]


def test_exactly_once_fails_on_a_message_id_used_again_after_it_closed(
    base: list[Event],
) -> None:
    out = _renamed(base, "msg", 6, 2)  # message 2 was received long before
    assert_only(verify(out), "exactly-once-delivery", [find(out, "msg_send", msg=2, nth=1)])
    assert verify(_renamed(base, "msg", 6, 99)).ok  # the same trace with a fresh id


# -- buffers-freed -------------------------------------------------------------------------


def test_buffers_freed_fails_on_a_source_buffer_kept_after_the_link(base: list[Event]) -> None:
    i = find(base, "buf_free", buf=6)  # S's answer, freed on B when it reached A
    assert_only(verify(delete(base, i)), "buffers-freed", [find(base, "buf_alloc", buf=6)])


def test_buffers_freed_fails_on_a_double_free(base: list[Event]) -> None:
    i = find(base, "buf_free", buf=3)
    assert_only(verify(insert(base, i + 1, base[i])), "buffers-freed", [i + 1])


def test_buffers_freed_fails_on_a_buffer_id_used_again_after_it_was_freed(
    base: list[Event],
) -> None:
    out = _renamed(base, "buf", 8, 2)  # buffer 2 was freed long before
    assert_only(verify(out), "buffers-freed", [find(out, "buf_alloc", buf=2, nth=1)])
    assert verify(_renamed(base, "buf", 8, 99)).ok


def test_buffers_freed_fails_on_a_free_before_the_receiver_took_it(base: list[Event]) -> None:
    # Buffer 3 (C's answer to P) freed as soon as it is queued.
    d = find(base, "msg_deliver", msg=3)
    f = find(base, "buf_free", buf=3)
    out = list(base)
    free = out.pop(f)
    out.insert(d + 1, msgspec.structs.replace(free, t=base[d].t))
    out = renumber(out)
    assert_only(verify(out), "buffers-freed", [d + 1])


def test_buffers_freed_fails_on_a_leak_after_wait(base: list[Event]) -> None:
    i = find(base, "buf_free", buf=8)  # the alarm's buffer, freed at P's last wait
    assert_only(verify(delete(base, i)), "buffers-freed", [find(base, "buf_alloc", buf=8)])


def test_buffers_freed_accepts_the_buffer_being_processed_at_the_end(base: list[Event]) -> None:
    i = find(base, "svc", svc="wait", pu="A", nth=6)  # P's last wait, after the alarm
    end = RunEnd(seq=0, t=base[i].t, pu="A", reason="duration", t_end=base[i].t)
    assert verify(renumber([*base[:i], end])).ok


# -- occupancy-under-100 -------------------------------------------------------------------


def _busy(compute_us: int) -> list[Event]:
    """P computes for ``compute_us`` then waits; the run lasts 10 ms."""
    b = TraceBuilder().proc("A", 1, "P", 5).boot()
    b.advance(10).wait("A").advance(1000)
    b.rcs(("A", 1))
    b.advance(compute_us).compute("A", compute_us).advance(10).wait("A")
    b.advance(10_000)
    return b.end()


def test_occupancy_fails_on_a_window_busy_without_a_break() -> None:
    events = _busy(2500)  # busy from 1010 us to 3520 us: fills a 2 ms window
    report = verify(events, window_ms=2)
    assert_only(report, "occupancy-under-100", [find(events, "svc", svc="compute")])
    peak = report.result("occupancy-under-100").details["pus"][0]["peak_window"]
    assert peak["fraction"] == 1.0


def test_occupancy_passes_a_window_that_is_not_full() -> None:
    report = verify(_busy(1900), window_ms=2)
    assert report.ok
    info = report.result("occupancy-under-100").details["pus"][0]
    assert info["peak_window"]["busy_us"] == 1900 + 10  # from its wake-up to its wait
    assert info["processes"][0]["running_us"] == info["busy_us"]


def test_occupancy_fails_when_the_whole_run_is_busy() -> None:
    b = TraceBuilder().proc("A", 1, "P", 5).boot()
    b.advance(500).compute("A", 500)
    events = b.end()
    report = verify(events)  # 500 us run, shorter than the 1 s window
    assert_only(report, "occupancy-under-100", [find(events, "run_end")])


def test_occupancy_reports_each_process_share(base: list[Event]) -> None:
    info = verify(base).result("occupancy-under-100").details
    pus = {p["pu"]: p for p in info["pus"]}
    a = pus["A"]
    shares = {p["name"]: p["running_us"] for p in a["processes"]}
    # P: 0..? no; C 0-50, P 50-100, P 1100-1360, C 1360-1520, P 1520-1770, 3430-3490, 6490-6550
    assert shares == {"P": 50 + 260 + 250 + 60 + 60, "C": 50 + 160}
    assert a["busy_us"] == sum(shares.values())
    assert a["duration_us"] == base[-1].t


# -- known-addressees ----------------------------------------------------------------------


def test_known_addressees_fails_on_a_send_to_a_stranger(base: list[Event]) -> None:
    report = verify(replace(base, 0, children=[("A", 2)]))
    assert_only(report, "known-addressees", [find(base, "msg_send", msg=4)])


def test_known_addressees_accepts_a_declared_server(base: list[Event]) -> None:
    assert verify(replace(base, 0, children=[("A", 2)], servers=[("B", 1)])).ok


# -- hierarchy-acyclic ---------------------------------------------------------------------


def test_hierarchy_acyclic_fails_on_a_cycle(base: list[Event]) -> None:
    report = verify(replace(base, 1, children=[("A", 1)]))
    assert_only(report, "hierarchy-acyclic", [1])
    assert "A/1 -> A/2 -> A/1" in report.result("hierarchy-acyclic").violations[0].message


def test_hierarchy_acyclic_fails_on_a_process_its_own_child(base: list[Event]) -> None:
    report = verify(replace(base, 2, children=[("B", 1)]))
    assert_only(report, "hierarchy-acyclic", [2])


def test_hierarchy_acyclic_accepts_a_child_with_two_parents(base: list[Event]) -> None:
    # FLW "can be called by any process and works under any parent".
    assert verify(replace(base, 1, children=[("B", 1)])).ok
