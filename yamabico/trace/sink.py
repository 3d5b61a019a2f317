"""Sinks: where the kernel hands its events.

The kernel knows nothing of files: it calls ``sink.emit(event)`` for every event
in ``seq`` order. A list keeps them in memory (tests, fuzzing), the null sink
drops them (benchmarks), the MCAP writer records them.
"""

from __future__ import annotations

from typing import Protocol

from yamabico.trace.events import Event


class Sink(Protocol):
    """Anything that accepts the kernel's events in ``seq`` order."""

    def emit(self, event: Event) -> None:
        """Take one event."""


class ListSink:
    """Keep every event in memory, in order."""

    __slots__ = ("events",)

    def __init__(self) -> None:
        self.events: list[Event] = []

    def emit(self, event: Event) -> None:
        """Append the event."""
        self.events.append(event)


class NullSink:
    """Drop every event (for benchmarks of the kernel alone)."""

    __slots__ = ()

    def emit(self, event: Event) -> None:
        """Drop the event."""
