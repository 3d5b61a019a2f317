"""The verifier's entry points: audit an iterable of events, or a log file."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from yamabico.trace.events import Event
from yamabico.trace.reader import open_log
from yamabico.trace.records import iter_events
from yamabico.verify.checker import Checker
from yamabico.verify.invariants import parse_only
from yamabico.verify.report import Report


def verify(
    events: Iterable[Event],
    *,
    window_ms: int = 1000,
    only: Iterable[str] | None = None,
    problem: str | None = None,
) -> Report:
    """Check every invariant over ``events`` in one streaming pass.

    Args:
        events: any iterable of trace events in ``seq`` order (a list, a reader).
        window_ms: the sliding window of ``occupancy-under-100`` [ms].
        only: report just these invariant ids (all are still checked).
        problem: why the source of the events is incomplete (a truncated file), if it is.
    """
    selected = parse_only(only)
    checker = Checker(window_ms=window_ms)
    checker.feed(events)
    report = checker.report(problem=problem, only=selected)
    if not report.complete and report.problem is None:
        report.problem = "the log does not end with run_end"
    return report


def verify_batches(
    batches: Iterable[tuple[int, list[Any]]],
    *,
    window_ms: int = 1000,
    only: Iterable[str] | None = None,
) -> Report:
    """Check every invariant over batches of the kernel's compact records.

    ``batches`` are ``(first seq, records)`` pairs as a ``BatchSink`` receives them
    (``ListSink.batches()``); the events are built one batch at a time as the pass
    goes, never all at once.
    """
    events = (event for seq, records in batches for event in iter_events(seq, records))
    return verify(events, window_ms=window_ms, only=only)


PROGRESS_EVERY = 50_000  # events between two progress reports


def _reporting(events: Iterable[Event], on_progress: Callable[[int], None]) -> Iterator[Event]:
    """Pass ``events`` through, telling ``on_progress`` how many went by now and then."""
    count = 0
    for count, event in enumerate(events, 1):
        yield event
        if not count % PROGRESS_EVERY:
            on_progress(count)
    on_progress(count)


def verify_log(
    path: str | os.PathLike[str],
    *,
    window_ms: int = 1000,
    only: Iterable[str] | None = None,
    on_progress: Callable[[int], None] | None = None,
) -> Report:
    """Audit a recorded log; raises ``NotALogError`` if it cannot be read as one.

    ``on_progress(events_read)`` is called every ``PROGRESS_EVERY`` events, if given.
    """
    selected = parse_only(only)
    log = open_log(path)
    with log:
        checker = Checker(window_ms=window_ms)
        events: Iterable[Event] = log.events()
        checker.feed(events if on_progress is None else _reporting(events, on_progress))
        problem = None if log.complete else log.problem
    report = checker.report(problem=problem, only=selected)
    if not report.complete and report.problem is None:
        report.problem = "the log does not end with run_end"
    report.path = os.fspath(path)
    report.notes = list(log.notes)
    return report
