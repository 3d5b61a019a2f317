"""Auditing the runs of a dfs tree without auditing their shared beginnings again.

Discussion: a child of a node in the dfs tree replays its parent's choices up to
its branch point ``i``, so its events before ``mark_i`` (those emitted before point
``i`` was asked) are its parent's, one for one. The verifier is one streaming pass
(``Checker.feed`` continues whatever was fed before), so the state it reaches after
those events is the parent's state there. The parent's audit therefore copies its
checker at each point where children branch off and hands the copy to them; a child
feeds only its own events from there, and its event Structs are built from there
only. The verdict is the one of ``verify`` over the whole run by construction
(``tests/explore/test_audit.py`` compares them, a planted fault included).

A copy is not free (``Checker.copy``, written out field by field: 0.08-0.14 ms into
the built-in maze's run, 20-40x less than ``copy.deepcopy``'s 1.6-5.6 ms) while an
event costs the verifier ~3-4 us, so a copy is taken only where at least
``MIN_SHARED`` events come before the point, and at most ``MAX_COPIES`` per run: it
pays on long runs (a robot's: a child of a lossy maze's 39,000-event run, branching
half-way or later, took 1.2-1.4x less time with its parent's copy, when a copy was a
deep copy) and is skipped on the short ones of a generated machine. A copy lives in
one process: nodes handed to another worker go without it and are audited whole (the
same verdict).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Final

from yamabico.trace.events import Event
from yamabico.trace.records import count
from yamabico.trace.records import events as to_events
from yamabico.verify import Checker, Report

#: Events that must come before a branch point for its children to get a copy.
MIN_SHARED: Final = 2_000
#: The most copies one run makes (those of its latest branch points, which save the
#: most): a copy of the verifier takes ~85 kB 35,000 events into the maze's run, and
#: a run of it has ~2,000 choice points.
MAX_COPIES: Final = 64

Batch = tuple[int, list[Any]]


@dataclass(slots=True)
class Snapshot:
    """The verifier's state after the first ``mark`` events of a run, for its children."""

    mark: int
    checker: Checker
    uses: int  # children that will take it

    def take(self) -> Checker:
        """A checker in this state for one child (the last one takes it itself)."""
        if self.uses > 1:
            self.uses -= 1
            return self.checker.copy()
        self.uses = 0
        return self.checker


def events_from(batches: Sequence[Batch], start: int) -> list[Event]:
    """The Structs of the events from ``seq`` ``start`` on (the batches in seq order)."""
    out: list[Event] = []
    for seq, records in batches:
        if start > seq and start >= seq + count(records):
            continue
        got = to_events(seq, records)
        out.extend(got[start - seq :] if start > seq else got)
    return out


def audit(
    events: Sequence[Event], start: Snapshot | None, marks: Sequence[int]
) -> tuple[Report, dict[int, Checker]]:
    """``verify`` of a run whose events from ``start.mark`` on are ``events`` (from
    ``seq`` 0 without ``start``); with a copy of the checker at each of ``marks``
    (ascending, none before ``start.mark``), for the children branching there."""
    first = 0 if start is None else start.mark
    checker = Checker() if start is None else start.take()
    copies: dict[int, Checker] = {}
    at = 0
    for mark in marks:
        checker.feed(events[at : mark - first])
        at = mark - first
        copies[mark] = checker.copy()
    checker.feed(events[at:])
    report = checker.report()
    if not report.complete and report.problem is None:  # as verify() says it
        report.problem = "the log does not end with run_end"
    return report, copies
