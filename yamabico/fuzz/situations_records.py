"""The survey of one run read from the kernel's compact records, with no event built.

:func:`survey_records` gives what :func:`yamabico.fuzz.situations.survey` gives
for the events the records stand for (``yamabico.trace.records`` gives each
record's layout); the campaign surveys every run, so the difference is the cost
of one Struct and one ``isinstance`` chain per event. ``survey`` stays the
reading of a foreign log; a property test keeps the two equal on generated runs.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from typing import Any, Final

from yamabico.fuzz.scenario import FuzzScenario
from yamabico.fuzz.situations import Survey, machine_facts
from yamabico.kernel.pool import BUF_HEADER_BYTES
from yamabico.trace import records as rec
from yamabico.trace.events import (
    ACTIVE,
    OK,
    WAIT,
    BufAlloc,
    BufFree,
    Fault,
    LinkRx,
    LinkTx,
    MsgDeliver,
    MsgReceive,
    MsgSend,
    Proc,
    RunEnd,
    State,
    Svc,
)

#: The event type each record code stands for.
KIND: Final[tuple[type, ...]] = (
    Proc,
    State,
    Svc,
    Svc,
    Svc,
    Svc,
    BufAlloc,
    BufFree,
    MsgSend,
    MsgDeliver,
    MsgReceive,
    LinkTx,
    LinkRx,
    Fault,
    RunEnd,
    Svc,
    Svc,
)
#: Where an SVC record keeps its status, by code (0: not an SVC record).
_STATUS_AT: Final = {rec.R_SVC: 6, rec.R_COMPUTE: 5, rec.R_SEND: 7, rec.R_SEND_TO: 8}
_SVC_NAME: Final = {rec.R_COMPUTE: "compute", rec.R_SEND: "send", rec.R_SEND_TO: "send"}


def survey_records(
    scenario: FuzzScenario | None, batches: Iterable[tuple[int, list[Any]]]
) -> Survey:
    """The situations, measures and risks of one run of ``scenario``, from its records."""
    out = Survey()
    seen = out.situations
    risk = out.risk
    kinds = out.kinds
    statuses, svcs = out.statuses, out.svcs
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
    width, kind_of = rec.WIDTH, KIND
    waits = 0  # R_WAIT records: wait SVCs, all ok
    present = [False] * len(width)  # record codes seen
    any_event = False
    states = False
    for _seq, r in batches:
        i, end = 0, len(r)
        if end:
            any_event = True
        while i < end:
            code = r[i]
            present[code] = True
            if code == 1:  # R_STATE: t pu pid from to cause msg
                states = True
                pu, frm, to, cause = r[i + 2], r[i + 4], r[i + 5], r[i + 6]
                if cause == "preempt":
                    seen.add("preemption")
                elif cause == "message":
                    seen.add("wake-by-message")
                level = priority.get((pu, r[i + 3]), -1)
                if frm == ACTIVE:
                    active[pu] -= 1
                    ready[(pu, level)] -= 1
                    if cause == "dispatch":
                        if active[pu] > 0:
                            risk.update(("single-running", "priority-dispatch"))
                        if level >= 0 and ready[(pu, level)] > 0:
                            seen.add("equal-priorities-ready")
                if to == ACTIVE:
                    active[pu] += 1
                    ready[(pu, level)] += 1
                    if frm == WAIT:
                        risk.update(("no-self-wake", "receiver-woken"))
                elif to == WAIT:
                    risk.add("wait-by-svc")
            elif code == 9:  # R_MSG_DELIVER: nothing to count (checked first: it is common)
                pass
            elif code == 3:  # R_WAIT: counted at the end, in the order it first came
                if not waits:
                    statuses.setdefault(OK, 0)
                    svcs.setdefault("wait", 0)
                waits += 1
            elif code == 6:  # R_BUF_ALLOC: t pu buf size msg
                pu = r[i + 2]
                size = r[i + 4] + BUF_HEADER_BYTES
                held_bytes[r[i + 3]] = (pu, size)
                used[pu] += size
                cap = capacity.get(pu, 0)
                if cap:
                    frac = used[pu] / cap
                    if frac > out.peak_pool:
                        out.peak_pool = frac
                    if used[pu] == cap:
                        seen.add("pool-exactly-full")
            elif code == 7:  # R_BUF_FREE: t pu buf
                pu = r[i + 2]
                pu_size = held_bytes.pop(r[i + 3], None)
                if pu_size is not None:
                    used[pu_size[0]] -= pu_size[1]
                free_at[pu] = r[i + 1]
                risk.add("buffers-freed")
                if wire_to[pu] > 0:
                    seen.add("held-then-freed")
                    risk.add("held-message-moves")
            elif code == 8:  # R_MSG_SEND: t pu msg src_pid dst_pu dst_pid data buf
                t, pu, msg, src_pid, dst_pu = r[i + 1], r[i + 2], r[i + 3], r[i + 4], r[i + 5]
                senders[msg] = (pu, src_pid)
                risk.add("message-length")
                if src_pid != 0:
                    risk.add("known-addressees")
                else:
                    if rcs_at.get(pu) == t:
                        seen.add("two-rcs-at-one-instant")
                    rcs_at[pu] = t
                    if rx_at.get(pu) == t:
                        seen.add("alarm-at-delivery")
                    if free_at.get(pu) == t:
                        seen.add("rcs-backlog")
                if dst_pu != pu:
                    seen.add("remote-message")
                    risk.add("link-carries")
                    d = (pu, dst_pu)
                    lines[d] += 1
                    if lines[d] > 1:
                        seen.add("link-line")
                    if lines[d] > out.most_held:
                        out.most_held = lines[d]
                    lens[msg] = len(r[i + 7])
                    me = (pu, src_pid)
                    dst = (dst_pu, r[i + 6])
                    if dst not in known.get(me, ()) and dst in heard.get(me, ()):
                        seen.add("remote-reply")
            elif code == 11:  # R_LINK_TX: t pu msg link to_pu
                msg = r[i + 3]
                tx[msg] = (r[i + 1], lens.get(msg, 0), r[i + 2])
                wire_to[r[i + 5]] += 1
            elif code == 12:  # R_LINK_RX: t pu msg link from_pu
                t, pu = r[i + 1], r[i + 2]
                wire_to[pu] -= 1
                rx_at[pu] = t
                if rcs_at.get(pu) == t:
                    seen.add("alarm-at-delivery")
                sent = tx.pop(r[i + 3], None)
                if sent is not None:
                    t0, n, from_pu = sent
                    lines[(from_pu, pu)] -= 1
                    per_msg, per_byte = latency.get((from_pu, pu), (0, 0))
                    if t > t0 + per_msg + per_byte * n:
                        seen.add("link-held-for-full-pool")
            elif code == 10:  # R_MSG_RECEIVE: t pu msg pid
                risk.add("exactly-once-delivery")
                sender = senders.pop(r[i + 3], None)
                if sender is not None and sender[1] != 0:
                    heard.setdefault((r[i + 2], r[i + 4]), set()).add(sender)
            elif code in _STATUS_AT:  # R_SVC, R_COMPUTE, R_SEND, R_SEND_TO
                status = r[i + _STATUS_AT[code]]
                statuses[status] += 1
                svcs[_SVC_NAME.get(code) or r[i + 4]] += 1
                if status == "ENOBUF":
                    seen.add("enobuf")
            elif code == 16:  # R_ALARM: t pu pid us len status
                status = r[i + 6]
                statuses[status] += 1
                svcs["alarm"] += 1
                if status == "ENOBUF":
                    seen.add("enobuf")
            elif code == 0:  # R_PROC: t pu pid name priority program children servers
                risk.update(("pid-range", "no-dynamic-processes"))
                if r[i + 7]:
                    risk.add("hierarchy-acyclic")
            elif code == 14:  # R_RUN_END: t pu reason t_end
                out.run_end = r[i + 3]
                if r[i + 4] > 0:
                    risk.add("occupancy-under-100")
            elif code == 13:  # R_FAULT
                seen.add("fault")
            i += width[code]
    if any_event:
        risk.update(("log-complete", "seq-gap-free"))
    if states:
        risk.add("legal-transitions")
    if waits:
        statuses[OK] += waits
        svcs["wait"] += waits
    kinds.update(kind_of[c] for c, seen_code in enumerate(present) if seen_code)
    return out


def _check_codes() -> None:
    """The literal codes above are the record module's (checked once, at import)."""
    expect = {
        1: rec.R_STATE,
        3: rec.R_WAIT,
        6: rec.R_BUF_ALLOC,
        7: rec.R_BUF_FREE,
        8: rec.R_MSG_SEND,
        10: rec.R_MSG_RECEIVE,
        11: rec.R_LINK_TX,
        12: rec.R_LINK_RX,
        16: rec.R_ALARM,
        0: rec.R_PROC,
        14: rec.R_RUN_END,
        13: rec.R_FAULT,
    }
    if any(k != v for k, v in expect.items()) or len(KIND) != len(rec.WIDTH):
        raise ImportError("yamabico.trace.records changed its codes: update situations_records")


_check_codes()
