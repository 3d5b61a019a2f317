"""Runs that do not end are failures: an event budget and a memory bound per run.

A kernel bug can loop for ever at one virtual instant (an equal priority that
preempts, a retry that reschedules itself): the machine's own ``max_events`` is
checked only between two actions, so such a loop never comes back to it, and a
list sink grows until the host runs out of memory. The sinks here check the
budget at *every* event they are handed, and stop the run by raising
:class:`RunDidNotEnd`; the campaign turns that into a counterexample ("did not
finish within N events: a livelock?") that shrinks like any other.

The kernel hands its events over in batches (at the end of an action, or every
few thousand events); a batch is checked event by event, so the run stops at the
same ``seq`` whatever the batch. An action that never ends is cut into batches
too: the kernel flushes inside an action once ``RUNAWAY_EVENTS`` records wait
(``yamabico.kernel.machine``), so such a loop reaches the budget a bounded
number of events after it, with its memory bounded.

The memory bound counts the bytes the run's trace takes in memory, estimated
per event (a fixed cost, plus the hex payload of a ``msg_send``): a run of few
events with huge messages is as bounded as one of many small events.

A loop that emits no event at all cannot be seen from a sink; the campaign's
watchdog (:func:`watchdog`, on processor time) catches it, as a last resort
that is not deterministic (it only ever fires on a run that would never end).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any, Final, cast

from yamabico.errors import YamabicoError
from yamabico.trace.events import Event, MsgSend
from yamabico.trace.records import R_MSG_SEND, WIDTH
from yamabico.trace.records import events as build_events
from yamabico.trace.sink import EventSink, Sink

EVENT_BYTES: Final = 200  # [bytes] an event struct in memory, its strings included (estimate)
DEFAULT_MAX_BYTES: Final = 64 * 1024 * 1024  # [bytes] a run's trace in memory
REFIRE_S: Final = 0.5  # [s of CPU] the watchdog fires again after a swallowed firing


class RunDidNotEnd(Exception):
    """A run exceeded its event budget or memory bound (or the watchdog fired).

    Like a kernel's exception, it is a finding about the kernel, not a user's
    mistake: a campaign turns it into a counterexample, ``yamabico reproduce``
    into "the re-run raised" where the log ends, ``yamabico record`` into
    :class:`LivelockError`, its one error line.
    """

    def __init__(self, what: str, seq: int, t_us: int) -> None:
        super().__init__(what)
        self.what = what
        self.seq = seq  # the first event over the budget
        self.t_us = t_us  # its virtual time


class LivelockError(YamabicoError):
    """A recorded run exceeded its scenario's event budget inside one action."""


class BudgetSink:
    """Keep the kernel's batches in memory (as ``ListSink``), within a budget checked at
    every event.

    The budget is counted on the compact records (``yamabico.trace.records``), with
    no event built: ``events`` builds the Structs once, when first read, and
    ``batches()`` gives the records for readers that need no Structs (the campaign's
    comparison with the reference model).
    """

    __slots__ = ("_batches", "_built", "_events", "bytes", "count", "max_bytes", "max_events")

    def __init__(self, max_events: int, max_bytes: int = DEFAULT_MAX_BYTES) -> None:
        self._batches: list[tuple[int, list[Any]]] = []
        self._events: list[Event] = []
        self._built = 0  # batches already built into _events
        self.max_events = max_events
        self.max_bytes = max_bytes
        self.bytes = 0
        self.count = 0  # events kept

    def emit_batch(self, seq: int, records: list[Any]) -> None:
        """Take one of the kernel's batches, checking the budget at each of its events."""
        width = WIDTH
        n, size = self.count, self.bytes
        limit, cap = self.max_events, self.max_bytes
        first = n
        i, end = 0, len(records)
        while i < end:
            code = records[i]
            # the hex payload of a msg_send: two characters a byte
            size += EVENT_BYTES + 2 * len(records[i + 7]) if code == R_MSG_SEND else EVENT_BYTES
            if n >= limit or size > cap:
                if i:
                    self._batches.append((seq, records[:i]))
                self.count, self.bytes = n, size
                self._over(seq + n - first, records[i + 1])
            n += 1
            i += width[code]
        self.count, self.bytes = n, size
        self._batches.append((seq, records))

    def emit(self, event: Event) -> None:
        """Append the event, or raise :class:`RunDidNotEnd` when it is over the budget."""
        events = self.events  # the batches so far come first
        self.bytes += EVENT_BYTES + len(event.data) if type(event) is MsgSend else EVENT_BYTES
        if self.count >= self.max_events or self.bytes > self.max_bytes:
            self._over(event.seq, event.t)
        events.append(event)
        self.count += 1

    def _over(self, seq: int, t: int) -> None:
        if self.count >= self.max_events:
            what = f"did not finish within {self.max_events} events: a livelock?"
        else:
            what = (
                f"its trace grew past {self.max_bytes} bytes in memory "
                f"at {self.count} events: a livelock?"
            )
        raise RunDidNotEnd(what, seq, t)

    @property
    def events(self) -> list[Event]:
        """Every event kept, in ``seq`` order, as Structs (built once; the same list)."""
        batches = self._batches
        if self._built < len(batches):
            add = self._events.extend
            for seq, records in batches[self._built :]:
                add(build_events(seq, records))
            self._built = len(batches)
        return self._events

    def batches(self) -> list[tuple[int, list[Any]]]:
        """The kernel's batches kept, as ``(first seq, records)`` (not events given to
        :meth:`emit`)."""
        return self._batches


class ForwardingBudget:
    """Pass events on to another sink (a log writer), within the same event budget."""

    __slots__ = ("count", "max_events", "sink")

    def __init__(self, sink: Sink, max_events: int) -> None:
        self.sink = sink
        self.max_events = max_events
        self.count = 0

    def emit(self, event: Event) -> None:
        """Forward the event, or raise :class:`RunDidNotEnd` past the budget."""
        if self.count >= self.max_events:
            raise RunDidNotEnd(
                f"did not finish within {self.max_events} events: a livelock?", event.seq, event.t
            )
        self.count += 1
        cast(EventSink, self.sink).emit(event)  # every sink given here has emit (a writer)


@contextlib.contextmanager
def watchdog(seconds: float) -> Iterator[None]:
    """Raise :class:`RunDidNotEnd` in the body after ``seconds`` of CPU time.

    Uses the process's virtual timer (``ITIMER_VIRTUAL``, ``SIGVTALRM``): a loop
    uses the processor, a loaded machine does not make a run look stuck, and
    the real-time alarm stays free for others (pytest-timeout uses it). Where
    it is missing or this is not the main thread, it does nothing (the event
    budget still holds for every loop that emits).
    """
    if (
        seconds <= 0
        or not hasattr(signal, "setitimer")
        or not hasattr(signal, "SIGVTALRM")
        or threading.current_thread() is not threading.main_thread()
    ):
        yield
        return

    def fire(signum: int, frame: object) -> None:
        # A handler's exception raised inside a gc callback or a __del__ is only
        # printed, and the loop goes on: fire again soon until one lands in the run.
        signal.setitimer(signal.ITIMER_VIRTUAL, REFIRE_S)
        raise RunDidNotEnd(
            f"did not finish within {seconds:g} s of processor time: a livelock that emits "
            "no events?",
            -1,
            -1,
        )

    previous = signal.signal(signal.SIGVTALRM, fire)
    signal.setitimer(signal.ITIMER_VIRTUAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_VIRTUAL, 0)
        signal.signal(signal.SIGVTALRM, previous)


def bounded(sink: Sink, max_events: int | None) -> Sink:
    """``sink`` behind the event budget of a run the kernel also stops at ``max_events``.

    The kernel ends such a run between two actions with ``run_end`` (the event
    after the budget); a loop inside one action never comes back to that check,
    and the budget stops it one event later, where the campaign stopped it.
    """
    return sink if max_events is None else ForwardingBudget(sink, max_events + 1)
