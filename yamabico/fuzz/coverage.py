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

from yamabico.fuzz.situations import SITUATIONS, Survey
from yamabico.trace.events import (
    ACTIVE,
    KINDS,
    STATUSES,
    WAIT,
    BufFree,
    Event,
    LinkRx,
    LinkTx,
    MsgReceive,
    MsgSend,
    Proc,
    RunEnd,
    State,
    Svc,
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


def _kind(ev: Event) -> str:
    tag: str = type(ev).__struct_config__.tag  # type: ignore[assignment]
    return tag


def at_risk(events: Sequence[Event]) -> set[str]:
    """The invariants one run put at risk (see :data:`AT_RISK`)."""
    risk: set[str] = set()
    if not events:
        return risk
    risk.update(("log-complete", "seq-gap-free"))
    active: Counter[str] = Counter()
    on_wire: Counter[str] = Counter()  # destination PU -> messages on a wire to it
    for ev in events:
        if isinstance(ev, State):
            risk.add("legal-transitions")
            if ev.from_ == ACTIVE:
                active[ev.pu] -= 1
                if ev.cause == "dispatch" and active[ev.pu] > 0:
                    risk.update(("single-running", "priority-dispatch"))
            if ev.to == ACTIVE:
                active[ev.pu] += 1
                if ev.from_ == WAIT:
                    risk.update(("no-self-wake", "receiver-woken"))
            elif ev.to == WAIT:
                risk.add("wait-by-svc")
        elif isinstance(ev, MsgSend):
            risk.add("message-length")
            if ev.src_pid != 0:
                risk.add("known-addressees")
            if ev.dst_pu != ev.src_pu:
                risk.add("link-carries")
        elif isinstance(ev, MsgReceive):
            risk.add("exactly-once-delivery")
        elif isinstance(ev, BufFree):
            risk.add("buffers-freed")
            if on_wire[ev.pu] > 0:
                risk.add("held-message-moves")
        elif isinstance(ev, LinkTx):
            on_wire[ev.to_pu] += 1
        elif isinstance(ev, LinkRx):
            on_wire[ev.pu] -= 1
        elif isinstance(ev, Proc):
            risk.update(("pid-range", "no-dynamic-processes"))
            if ev.children:
                risk.add("hierarchy-acyclic")
        elif isinstance(ev, RunEnd) and ev.t_end > 0:
            risk.add("occupancy-under-100")
    return risk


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
        """Count one run's events (and what :func:`~yamabico.fuzz.situations.survey` saw)."""
        if seen is not None:
            self.situations.update(seen.situations)
            self.peak_pool = max(self.peak_pool, seen.peak_pool)
            self.most_held = max(self.most_held, seen.most_held)
        self.runs += 1
        self.events += len(events)
        self.kinds.update(_kind(ev) for ev in events)
        for ev in events:
            if isinstance(ev, Svc):
                self.statuses[ev.status] += 1
                self.svcs[ev.svc] += 1
            elif isinstance(ev, RunEnd):
                self.run_ends[ev.reason] += 1
        self.risked.update(at_risk(events))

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
