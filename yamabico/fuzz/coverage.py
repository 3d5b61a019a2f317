"""What a campaign exercised: event kinds, SVCs and statuses, invariants put at risk.

A green campaign that never produced a full pool or a preemption has tested
little; this module says so, with the kernel situations of
:mod:`~yamabico.fuzz.situations` no run produced. An invariant is *at risk* in a run when the run
holds the situation the invariant is about, so that a kernel bug there would
have shown (the definitions are in :data:`AT_RISK`).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Final

from yamabico.fuzz.situations import SITUATIONS, Survey, survey
from yamabico.trace.events import (
    KINDS,
    STATUSES,
    Event,
)
from yamabico.verify import IDS

SVC_NAMES: Final = ("wait", "send", "compute", "alarm", "io")

#: When each invariant counts as at risk in a run.
AT_RISK: Final[dict[str, str]] = {
    "log-complete": "every run",
    "seq-gap-free": "every run",
    "pid-range": "a process was declared",
    "no-dynamic-processes": "a process was declared",
    "legal-transitions": "a process changed state",
    "single-running": "a process was dispatched while another one was active on its PU",
    "priority-dispatch": "a process was dispatched while another one was active on its PU",
    "wait-by-svc": "a process went to wait",
    "no-self-wake": "a waiting process was woken by a message",
    "message-length": "a message was sent",
    "exactly-once-delivery": "a message was received",
    "buffers-freed": "a buffer was freed",
    "occupancy-under-100": "virtual time advanced",
    "known-addressees": "a process (not RCS) sent a message",
    "hierarchy-acyclic": "a process declared children",
    "link-carries": "a message was sent to another PU",
    "held-message-moves": "a buffer was freed on a PU while a message was on a wire to it",
    "receiver-woken": "a waiting process was woken by a message",
}


def _tag(kind: type) -> str:
    tag: str = kind.__struct_config__.tag  # type: ignore[attr-defined]
    return tag


def at_risk(events: Sequence[Event]) -> set[str]:
    """The invariants one run put at risk (see :data:`AT_RISK`)."""
    return survey(None, events).risk


@dataclass
class Coverage:
    """What the runs of a campaign exercised, added up."""

    runs: int = 0
    events: int = 0
    kinds: set[str] = field(default_factory=set)
    statuses: Counter[str] = field(default_factory=Counter)  # SVC result statuses
    svcs: Counter[str] = field(default_factory=Counter)  # SVCs by name
    risked: Counter[str] = field(default_factory=Counter)  # invariant -> runs at risk
    run_ends: Counter[str] = field(default_factory=Counter)  # run_end reasons
    situations: Counter[str] = field(default_factory=Counter)  # SITUATIONS -> runs
    peak_pool: float = 0.0  # the highest pool use of any run, a fraction of its size
    most_held: int = 0  # the most messages a link direction held at once, in any run

    def add(self, events: Sequence[Event], seen: Survey | None = None) -> None:
        """Count one run's events, from what :func:`~yamabico.fuzz.situations.survey`
        saw in them (surveyed here, without the scenario, when not given)."""
        self.add_run(seen if seen is not None else survey(None, events), len(events))

    def add_run(self, seen: Survey, events: int) -> None:
        """Count one run of ``events`` events from its survey alone (no event needed)."""
        self.situations.update(seen.situations)
        self.peak_pool = max(self.peak_pool, seen.peak_pool)
        self.most_held = max(self.most_held, seen.most_held)
        self.runs += 1
        self.events += events
        self.kinds.update(_tag(k) for k in seen.kinds)
        self.statuses.update(seen.statuses)
        self.svcs.update(seen.svcs)
        if seen.run_end is not None:
            self.run_ends[seen.run_end] += 1
        self.risked.update(seen.risk)

    def merge(self, other: Coverage) -> None:
        """Add up what another campaign's runs exercised (a slice of the same campaign)."""
        self.runs += other.runs
        self.events += other.events
        self.kinds |= other.kinds
        self.statuses.update(other.statuses)
        self.svcs.update(other.svcs)
        self.risked.update(other.risked)
        self.run_ends.update(other.run_ends)
        self.situations.update(other.situations)
        self.peak_pool = max(self.peak_pool, other.peak_pool)
        self.most_held = max(self.most_held, other.most_held)

    def exercised(self, invariants: Iterable[str] = IDS) -> list[str]:
        """The invariants at risk in at least one run, in report order."""
        return [i for i in invariants if self.risked[i] > 0]

    def never_at_risk(self, invariants: Iterable[str] = IDS) -> list[str]:
        """The invariants no run put at risk: a failure there could not have shown."""
        return [i for i in invariants if self.risked[i] == 0]

    def statuses_never(self) -> list[str]:
        """SVC statuses (error codes) no run produced."""
        return [s for s in STATUSES if self.statuses[s] == 0]

    def kinds_never(self) -> list[str]:
        """Event kinds no run emitted."""
        return [k for k in KINDS if k not in self.kinds]

    def situations_never(self) -> list[str]:
        """Kernel situations (:data:`~yamabico.fuzz.situations.SITUATIONS`) no run produced."""
        return [s for s in SITUATIONS if self.situations[s] == 0]

    def svcs_never(self) -> list[str]:
        """SVCs no run issued."""
        return [s for s in SVC_NAMES if self.svcs[s] == 0]
