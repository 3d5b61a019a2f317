"""The invariant ids the verifier checks, pinned (a report's ids never change), in report order.

Each id is documented in ``docs/invariants.md`` with the paper's sentence it
comes from and every interpretation the checker makes.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from typing import Final

from yamabico.errors import YamabicoError

LOG_COMPLETE: Final = 0
SEQ_GAP_FREE: Final = 1
PID_RANGE: Final = 2
NO_DYNAMIC_PROCESSES: Final = 3
LEGAL_TRANSITIONS: Final = 4
SINGLE_RUNNING: Final = 5
PRIORITY_DISPATCH: Final = 6
WAIT_BY_SVC: Final = 7
NO_SELF_WAKE: Final = 8
MESSAGE_LENGTH: Final = 9
EXACTLY_ONCE_DELIVERY: Final = 10
BUFFERS_FREED: Final = 11
OCCUPANCY_UNDER_100: Final = 12
KNOWN_ADDRESSEES: Final = 13
HIERARCHY_ACYCLIC: Final = 14
LINK_CARRIES: Final = 15
HELD_MESSAGE_MOVES: Final = 16
RECEIVER_WOKEN: Final = 17

#: The ids, indexed by the constants above.
IDS: Final[tuple[str, ...]] = (
    "log-complete",
    "seq-gap-free",
    "pid-range",
    "no-dynamic-processes",
    "legal-transitions",
    "single-running",
    "priority-dispatch",
    "wait-by-svc",
    "no-self-wake",
    "message-length",
    "exactly-once-delivery",
    "buffers-freed",
    "occupancy-under-100",
    "known-addressees",
    "hierarchy-acyclic",
    # Progress (yamabico.verify.progress): what RCS must get done.
    "link-carries",
    "held-message-moves",
    "receiver-woken",
)

#: One line per id: what holds when the invariant passes.
SUMMARIES: Final[dict[str, str]] = {
    "log-complete": "the log ends with run_end and nothing follows it",
    "seq-gap-free": "seq runs 0, 1, 2, ... without gaps or repeats; t never decreases",
    "pid-range": "pids are 1..255, unique per PU, declared before use; pid 0 only sends",
    "no-dynamic-processes": "all processes are declared and booted before the PU runs",
    "legal-transitions": "every state change follows Figure 4 from the tracked state",
    "single-running": "at most one process of a PU runs, and only it acts",
    "priority-dispatch": "no active process outranks the running one; no idle PU with work",
    "wait-by-svc": "a process waits only after its own wait SVC, with an empty queue",
    "no-self-wake": "a process is woken only by a message from another; no send to self",
    "message-length": "len is 0..255 and matches data; key is the first byte",
    "exactly-once-delivery": "each message delivered once to its addressee, FIFO, received once",
    "buffers-freed": "each buffer freed once, after its message was processed",
    "occupancy-under-100": "no PU is 100 % busy over any window or over the whole run",
    "known-addressees": "a process sends only to children, servers or whom it heard from",
    "hierarchy-acyclic": "the declared parent -> child relation has no cycle",
    "link-carries": "a free link takes the head of its line; a crossed message lands if it fits",
    "held-message-moves": "a message held for a full pool moves once a freed buffer makes room",
    "receiver-woken": "no run ends with a process in wait while a message is queued for it",
}


class UnknownInvariantError(YamabicoError):
    """An invariant id that the verifier does not know."""


def parse_only(ids: Iterable[str] | None) -> frozenset[str] | None:
    """Check a selection of invariant ids; raise with the closest id for a typo."""
    if ids is None:
        return None
    chosen: set[str] = set()
    for raw in ids:
        name = raw.strip()
        if not name:
            continue
        if name not in SUMMARIES:
            close = difflib.get_close_matches(name, IDS, n=1, cutoff=0.0)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise UnknownInvariantError(
                f"unknown invariant id '{name}'{hint} (known: {', '.join(IDS)})"
            )
        chosen.add(name)
    if not chosen:
        raise UnknownInvariantError(f"no invariant id given (known: {', '.join(IDS)})")
    return frozenset(chosen)
