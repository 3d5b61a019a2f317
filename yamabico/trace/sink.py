"""Sinks: where the kernel hands its events.

The kernel knows nothing of files. It appends every event, in ``seq`` order, as a
compact record (``yamabico.trace.records``) to a list it owns, and hands the list
to its sink as one batch: ``sink.emit_batch(seq, records)``, where ``seq`` is the
first record's. This is the public protocol :class:`Sink`. Rules a sink may rely
on:

* batches come in ``seq`` order, without gaps, the first starting at 0;
* the sink owns the list it is given (the kernel starts a new one);
* every event emitted so far has been handed over before the kernel calls code
  outside it (a world update, a device) and when ``Machine.run`` returns or
  raises, so a sink that also receives other data (the simulator's channels in
  the MCAP writer) sees everything in the order it happened.

A sink with only ``emit(event)`` (:class:`EventSink`, the protocol of earlier
versions) still works: the kernel wraps it in :class:`EventAdapter`, which builds
the event Structs and hands them over one at a time, at the end of each action of
the kernel (so a sink that stops the machine stops it where it did before batches
existed). ``Sink`` is either.
"""

from __future__ import annotations

from typing import Any, Protocol, TypeAlias, runtime_checkable

from yamabico.trace import records as rec
from yamabico.trace.events import Event


@runtime_checkable
class BatchSink(Protocol):
    """Anything that takes the kernel's events as batches of compact records."""

    def emit_batch(self, seq: int, records: list[Any]) -> None:
        """Take one batch; ``seq`` is its first record's (the sink owns ``records``)."""


class EventSink(Protocol):
    """Anything that takes the kernel's events one Struct at a time."""

    def emit(self, event: Event) -> None:
        """Take one event."""


#: What a Machine accepts as its sink.
Sink: TypeAlias = BatchSink | EventSink


class EventAdapter:
    """A :class:`BatchSink` in front of an :class:`EventSink`: records become Structs."""

    __slots__ = ("target",)

    def __init__(self, target: EventSink) -> None:
        self.target = target

    def emit_batch(self, seq: int, records: list[Any]) -> None:
        """Build each event and hand it to the target."""
        emit = self.target.emit
        for event in rec.iter_events(seq, records):
            emit(event)


def as_batch_sink(sink: Sink | None) -> BatchSink | None:
    """``sink`` as a batch sink (wrapped when it only has ``emit``); None stays None."""
    if sink is None or isinstance(sink, BatchSink):
        return sink
    return EventAdapter(sink)


class ListSink:
    """Keep every event in memory, in order; ``events`` gives them as Structs.

    The batches are kept as records and turned into Structs when ``events`` is
    first read after a run (or after more batches came): a run that nobody looks
    at one event at a time pays only for the records.
    """

    __slots__ = ("_batches", "_events")

    def __init__(self) -> None:
        self._events: list[Event] = []
        self._batches: list[tuple[int, list[Any]]] = []

    def emit_batch(self, seq: int, records: list[Any]) -> None:
        """Keep the batch."""
        self._batches.append((seq, records))

    def emit(self, event: Event) -> None:
        """Append one event (for code that builds events itself)."""
        self.events.append(event)

    @property
    def events(self) -> list[Event]:
        """Every event so far, in ``seq`` order (the same list each time)."""
        if self._batches:
            for seq, records in self._batches:
                self._events.extend(rec.events(seq, records))
            self._batches.clear()
        return self._events

    def batches(self) -> list[tuple[int, list[Any]]]:
        """The batches not yet turned into Structs (``(first seq, records)``)."""
        return self._batches


class NullSink:
    """Drop every event (for benchmarks of the kernel with the records built)."""

    __slots__ = ()

    def emit_batch(self, seq: int, records: list[Any]) -> None:
        """Drop the batch."""

    def emit(self, event: Event) -> None:
        """Drop the event."""
