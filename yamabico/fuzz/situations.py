"""Kernel situations a run produced, and the measures the campaign steers by.

Event kinds and statuses say little about the corners where kernel bugs hide:
a link holding a message for a full pool, a pool exactly full, two RCS
messages at one instant. :func:`survey` reads one run (with its scenario, which
gives the pool sizes and link latencies the trace does not carry) and names
the situations of :data:`SITUATIONS` it produced; the campaign's coverage
lists those no run produced. It also gives two measures for Hypothesis's
``target()``: the peak use of a pool (a fraction of its size) and the most
messages a link direction held at once (in its line or on its wire).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Final

from yamabico.fuzz.scenario import FuzzScenario
from yamabico.kernel.pool import BUF_HEADER_BYTES
from yamabico.trace.events import (
    ACTIVE,
    WAIT,
    BufAlloc,
    BufFree,
    Event,
    Fault,
    LinkRx,
    LinkTx,
    MsgReceive,
    MsgSend,
    Proc,
    RunEnd,
    State,
    Svc,
)

#: The situations, in report order, each with what it means.
SITUATIONS: Final[dict[str, str]] = {
    "preemption": "a process was preempted",
    "equal-priorities-ready": "a process was dispatched while one of its priority was active",
    "pool-exactly-full": "a pool held exactly its size",
    "enobuf": "a send was refused for a full pool (ENOBUF)",
    "link-held-for-full-pool": "a message crossed a link and waited there for a full pool",
    "held-then-freed": "a buffer was freed on a PU while a link held a message for it",
    "link-line": "a message waited in a link's line behind another",
    "rcs-backlog": "an RCS message was sent at the instant a buffer was freed (the backlog)",
    "two-rcs-at-one-instant": "two RCS messages were sent at one instant on one PU",
    "alarm-at-delivery": "an RCS message and a link's delivery at one instant on one PU",
    "remote-reply": "a process answered a sender on another PU it knew only by register A",
    "remote-message": "a message crossed a link",
    "wake-by-message": "a waiting process was woken by a message",
    "fault": "a process faulted",
}


@dataclass(slots=True)
class Survey:
    """What one run produced."""

    situations: set[str] = field(default_factory=set)
    peak_pool: float = 0.0  # the highest use of any pool, a fraction of its size
    most_held: int = 0  # the most messages one link direction held at once
    risk: set[str] = field(default_factory=set)  # invariants at risk (coverage.AT_RISK)
    kinds: set[type] = field(default_factory=set)  # event types seen
    statuses: Counter[str] = field(default_factory=Counter)  # SVC statuses
    svcs: Counter[str] = field(default_factory=Counter)  # SVCs by name
    run_end: str | None = None  # the run_end reason


Latency = dict[tuple[str, str], tuple[int, int]]
Known = dict[tuple[str, int], set[tuple[str, int]]]


def machine_facts(
    scenario: FuzzScenario | None,
) -> tuple[dict[str, int], Latency, Known, dict[tuple[str, int], int]]:
    """What the scenario tells a survey and the trace does not: each PU's pool size, each
    link direction's latencies, each process's known addressees and its priority."""
    pus = scenario.pus if scenario is not None else ()
    links = scenario.links if scenario is not None else ()
    procs = scenario.processes if scenario is not None else ()
    capacity = {pu.name: pu.pool_bytes for pu in pus}
    latency: Latency = {}
    for lk in links:
        latency[(lk.a, lk.b)] = latency[(lk.b, lk.a)] = (lk.per_msg_us, lk.per_byte_us)
    known = {p.address: set(p.children) | set(p.servers) for p in procs}
    priority = {p.address: p.priority for p in procs}
    return capacity, latency, known, priority


def survey(scenario: FuzzScenario | None, events: Sequence[Event]) -> Survey:
    """The situations, measures and risks of one run of ``scenario``, in one pass.

    Without the scenario (a foreign log), pool use and held links cannot be
    judged: only the risks, kinds, statuses and the other situations are.
    """
    out = Survey()
    seen = out.situations
    risk = out.risk
    kinds = out.kinds
    statuses, svcs = out.statuses, out.svcs
    if events:
        risk.update(("log-complete", "seq-gap-free"))
    capacity, latency, known, priority = machine_facts(scenario)
    active: Counter[str] = Counter()  # pu -> active processes
    ready: Counter[tuple[str, int]] = Counter()  # (pu, priority) -> active processes
    used: Counter[str] = Counter()
    held_bytes: dict[int, tuple[str, int]] = {}  # buf -> (pu, bytes)
    lines: Counter[tuple[str, str]] = Counter()  # direction -> messages sent, not carried
    tx: dict[int, tuple[int, int, str]] = {}  # remote msg -> (tx time, len, from pu)
    lens: dict[int, int] = {}
    wire_to: Counter[str] = Counter()  # destination -> messages on a wire to it
    rcs_at: dict[str, int] = {}  # pu -> time of its last RCS message
    rx_at: dict[str, int] = {}  # pu -> time of its last link delivery
    free_at: dict[str, int] = {}  # pu -> time of its last free
    heard: dict[tuple[str, int], set[tuple[str, int]]] = {}
    senders: dict[int, tuple[str, int]] = {}
    for ev in events:
        kinds.add(type(ev))
        if isinstance(ev, State):
            risk.add("legal-transitions")
            cause = ev.cause
            if cause == "preempt":
                seen.add("preemption")
            elif cause == "message":
                seen.add("wake-by-message")
            level = priority.get((ev.pu, ev.pid), -1)
            if ev.from_ == ACTIVE:
                active[ev.pu] -= 1
                ready[(ev.pu, level)] -= 1
                if cause == "dispatch":
                    if active[ev.pu] > 0:
                        risk.update(("single-running", "priority-dispatch"))
                    if level >= 0 and ready[(ev.pu, level)] > 0:
                        seen.add("equal-priorities-ready")
            if ev.to == ACTIVE:
                active[ev.pu] += 1
                ready[(ev.pu, level)] += 1
                if ev.from_ == WAIT:
                    risk.update(("no-self-wake", "receiver-woken"))
            elif ev.to == WAIT:
                risk.add("wait-by-svc")
        elif isinstance(ev, Svc):
            statuses[ev.status] += 1
            svcs[ev.svc] += 1
            if ev.status == "ENOBUF":
                seen.add("enobuf")
        elif isinstance(ev, BufAlloc):
            size = ev.size + BUF_HEADER_BYTES
            held_bytes[ev.buf] = (ev.pu, size)
            used[ev.pu] += size
            cap = capacity.get(ev.pu, 0)
            if cap:
                frac = used[ev.pu] / cap
                if frac > out.peak_pool:
                    out.peak_pool = frac
                if used[ev.pu] == cap:
                    seen.add("pool-exactly-full")
        elif isinstance(ev, BufFree):
            pu_size = held_bytes.pop(ev.buf, None)
            if pu_size is not None:
                used[pu_size[0]] -= pu_size[1]
            free_at[ev.pu] = ev.t
            risk.add("buffers-freed")
            if wire_to[ev.pu] > 0:
                seen.add("held-then-freed")
                risk.add("held-message-moves")
        elif isinstance(ev, MsgSend):
            senders[ev.msg] = (ev.src_pu, ev.src_pid)
            risk.add("message-length")
            if ev.src_pid != 0:
                risk.add("known-addressees")
            if ev.src_pid == 0:
                if rcs_at.get(ev.pu) == ev.t:
                    seen.add("two-rcs-at-one-instant")
                rcs_at[ev.pu] = ev.t
                if rx_at.get(ev.pu) == ev.t:
                    seen.add("alarm-at-delivery")
                if free_at.get(ev.pu) == ev.t:
                    seen.add("rcs-backlog")
            if ev.dst_pu != ev.src_pu:
                seen.add("remote-message")
                risk.add("link-carries")
                d = (ev.src_pu, ev.dst_pu)
                lines[d] += 1
                if lines[d] > 1:
                    seen.add("link-line")
                if lines[d] > out.most_held:
                    out.most_held = lines[d]
                lens[ev.msg] = ev.len
                me = (ev.src_pu, ev.src_pid)
                dst = (ev.dst_pu, ev.dst_pid)
                if dst not in known.get(me, ()) and dst in heard.get(me, ()):
                    seen.add("remote-reply")
        elif isinstance(ev, LinkTx):
            tx[ev.msg] = (ev.t, lens.get(ev.msg, 0), ev.pu)
            wire_to[ev.to_pu] += 1
        elif isinstance(ev, LinkRx):
            wire_to[ev.pu] -= 1
            rx_at[ev.pu] = ev.t
            if rcs_at.get(ev.pu) == ev.t:
                seen.add("alarm-at-delivery")
            sent = tx.pop(ev.msg, None)
            if sent is not None:
                t0, n, from_pu = sent
                lines[(from_pu, ev.pu)] -= 1
                per_msg, per_byte = latency.get((from_pu, ev.pu), (0, 0))
                if ev.t > t0 + per_msg + per_byte * n:
                    seen.add("link-held-for-full-pool")
        elif isinstance(ev, MsgReceive):
            risk.add("exactly-once-delivery")
            sender = senders.pop(ev.msg, None)
            if sender is not None and sender[1] != 0:
                heard.setdefault((ev.pu, ev.pid), set()).add(sender)
        elif isinstance(ev, Proc):
            risk.update(("pid-range", "no-dynamic-processes"))
            if ev.children:
                risk.add("hierarchy-acyclic")
        elif isinstance(ev, RunEnd):
            out.run_end = ev.reason
            if ev.t_end > 0:
                risk.add("occupancy-under-100")
        elif isinstance(ev, Fault):
            seen.add("fault")
    return out
