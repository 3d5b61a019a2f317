"""The progress invariants: a planted fault fails exactly one, the repaired trace passes."""

from __future__ import annotations

from collections.abc import Sequence

import msgspec

from tests.verify.builder import TraceBuilder, delete, find, renumber
from yamabico.trace.events import Event
from yamabico.verify import Report, verify


def only(report: Report, invariant: str) -> list[str]:
    """The violations, asserting that ``invariant`` alone failed."""
    assert report.failed == [invariant], [str(v) for r in report.invariants for v in r.violations]
    return [v.message for v in report.result(invariant).violations]


def ok(events: Sequence[Event]) -> None:
    report = verify(events)
    assert report.ok, [str(v) for r in report.invariants for v in r.violations]


def two_pus() -> TraceBuilder:
    """P on A (parent of S on B), both waiting after power-on."""
    b = TraceBuilder()
    b.proc("A", 1, "P", 10, children=[("B", 1)]).proc("B", 1, "S", 5).link("A", "B").boot()
    return b.advance(50).wait("A").wait("B")


def s_holds_three_bytes() -> tuple[TraceBuilder, int]:
    """P sends S three bytes; S takes them and is still processing them. B's pool has
    therefore held 3 bytes in one buffer. P is running again, with a job to do."""
    b = two_pus()
    b.advance(1000).rcs(("A", 1), b"\x00")
    first = b.send("A", ("B", 1), b"\x00\x01\x02")
    b.advance(600).arrive(first)
    return b, first


# -- link-carries --------------------------------------------------------------------------


def test_link_carries_fails_when_a_free_link_leaves_its_message_waiting() -> None:
    b = two_pus()
    b.advance(1000).rcs(("A", 1), b"\x00")
    b.send("A", ("B", 1), b"\x00")
    events = b.advance(100).end("duration")
    tx = find(events, "link_tx")
    (why,) = only(verify(delete(events, tx)), "link-carries")
    assert "waits for the link from A to B, whose wire carries nothing" in why
    ok(events)  # repaired: the link takes it at once (it is in flight at the end)


def test_link_carries_fails_when_a_message_never_lands_in_a_pool_with_room() -> None:
    b, _ = s_holds_three_bytes()
    b.advance(100).wait("B")  # S frees the 3 bytes and waits: B's pool is empty
    b.advance(100)
    b.send("A", ("B", 1), b"\x01")  # 1 byte, on the wire, and then nothing
    stuck = b.advance(5000).end("idle")
    (why,) = only(verify(stuck), "link-carries")
    assert "never arrived, though the run ended idle" in why
    # Repaired: a run cut by its duration may end with a message in flight.
    ok([*stuck[:-1], msgspec.structs.replace(stuck[-1], reason="duration")])


def test_link_carries_passes_a_message_held_for_a_pool_that_may_be_full() -> None:
    b, _ = s_holds_three_bytes()  # S still holds its 3 bytes: the pool may be full
    b.advance(100)
    b.send("A", ("B", 1), b"\x01")
    ok(b.advance(5000).end("idle"))


# -- held-message-moves --------------------------------------------------------------------


def test_held_message_moves_fails_when_a_freed_buffer_does_not_let_it_in() -> None:
    b, _ = s_holds_three_bytes()
    b.advance(100)
    held = b.send("A", ("B", 1), b"\x01")  # arrives while S holds the 3 bytes: held
    b.advance(2000).wait("B")  # S frees its buffer: room now
    forgotten = b.advance(5000).end("idle")
    (why,) = only(verify(forgotten), "held-message-moves")
    assert f"message {held} (1 bytes) is still held for B" in why
    assert "a buffer was freed there" in why


def test_held_message_moves_passes_when_the_held_message_lands_after_the_free() -> None:
    b, _ = s_holds_three_bytes()
    b.advance(100)
    held = b.send("A", ("B", 1), b"\x01")
    b.advance(2000).wait("B")
    b.arrive(held)  # the retry after the free: S is woken and takes it
    b.advance(60).wait("B")
    ok(b.advance(5000).end("idle"))


# -- receiver-woken ------------------------------------------------------------------------


def test_receiver_woken_fails_when_a_run_ends_with_a_waiting_receiver_given_a_message() -> None:
    b = two_pus()
    b.advance(1000).rcs(("A", 1), b"\x00")  # the job's message wakes P, which takes it
    events = b.end("idle")
    wake = find(events, "state", cause="message")
    unwoken = renumber([*events[:wake], events[-1]])  # no wake, no dispatch, no receive
    (why,) = only(verify(unwoken), "receiver-woken")
    assert "is in wait at the end with 1 message(s) queued for it" in why
    ok(events)
