"""What a run did, per PU and kind by kind: the part the reference model predicts.

:func:`observe_machine` reads it from a kernel trace (:func:`observe_records`
from the kernel's compact records, with no event built);
:class:`~yamabico.fuzz.machine_model.MachineModel` builds it by running the
machine's rules; :func:`first_difference` names the first event where the two
disagree. Observations are kept per PU: events of one PU at one instant come in
one order, whatever the order of PUs.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field, fields
from typing import Any

from yamabico.trace import records as rec
from yamabico.trace.events import (
    OK,
    BufAlloc,
    BufFree,
    Event,
    Fault,
    LinkRx,
    LinkTx,
    MsgDeliver,
    MsgReceive,
    MsgSend,
    State,
    Svc,
)


@dataclass
class PuObserved:
    """What one PU did, kind by kind, in order."""

    states: list[tuple[int, int, str | None, str, str]] = field(default_factory=list)
    svcs: list[tuple[int, int, str, str]] = field(default_factory=list)
    sends: list[tuple[int, int, int, str, int, str]] = field(default_factory=list)
    delivers: list[tuple[int, int, int]] = field(default_factory=list)
    receives: list[tuple[int, int, int]] = field(default_factory=list)
    buffers: list[tuple[str, int, int]] = field(default_factory=list)
    links: list[tuple[str, int, int, str]] = field(default_factory=list)
    faults: list[tuple[int, int]] = field(default_factory=list)


def observe_machine(events: Iterable[Event]) -> dict[str, PuObserved]:
    """The per-PU observations of a kernel trace."""
    out: dict[str, PuObserved] = {}
    buf_msg: dict[int, int] = {}
    for e in events:
        o = out.get(e.pu)
        if o is None:
            o = out[e.pu] = PuObserved()
        if isinstance(e, State):
            o.states.append((e.t, e.pid, e.from_, e.to, e.cause))
        elif isinstance(e, Svc):
            o.svcs.append((e.t, e.pid, e.svc, e.status))
        elif isinstance(e, MsgSend):
            o.sends.append((e.t, e.msg, e.src_pid, e.dst_pu, e.dst_pid, e.data))
        elif isinstance(e, MsgDeliver):
            o.delivers.append((e.t, e.msg, e.pid))
        elif isinstance(e, MsgReceive):
            o.receives.append((e.t, e.msg, e.pid))
        elif isinstance(e, BufAlloc):
            buf_msg[e.buf] = e.msg
            o.buffers.append(("alloc", e.t, e.msg))
        elif isinstance(e, BufFree):
            o.buffers.append(("free", e.t, buf_msg.get(e.buf, -1)))
        elif isinstance(e, LinkTx):
            o.links.append(("tx", e.t, e.msg, e.to_pu))
        elif isinstance(e, LinkRx):
            o.links.append(("rx", e.t, e.msg, e.from_pu))
        elif isinstance(e, Fault):
            o.faults.append((e.t, e.pid))
    return out


def observe_records(batches: Iterable[tuple[int, list[Any]]]) -> dict[str, PuObserved]:
    """The per-PU observations of a run, read from the kernel's batches of records.

    The same as ``observe_machine`` over the events the records stand for
    (``yamabico.trace.records`` gives each record's layout), without building them.
    """
    out: dict[str, PuObserved] = {}
    buf_msg: dict[int, int] = {}
    width = rec.WIDTH
    r_state, r_wait, r_send, r_msg_send = rec.R_STATE, rec.R_WAIT, rec.R_SEND, rec.R_MSG_SEND
    r_deliver, r_receive, r_alloc, r_free = (
        rec.R_MSG_DELIVER,
        rec.R_MSG_RECEIVE,
        rec.R_BUF_ALLOC,
        rec.R_BUF_FREE,
    )
    r_compute, r_send_to, r_alarm, r_svc = rec.R_COMPUTE, rec.R_SEND_TO, rec.R_ALARM, rec.R_SVC
    r_tx, r_rx, r_fault = rec.R_LINK_TX, rec.R_LINK_RX, rec.R_FAULT
    for _seq, r in batches:
        i, end = 0, len(r)
        while i < end:
            code = r[i]
            pu = r[i + 2]
            o = out.get(pu)
            if o is None:
                o = out[pu] = PuObserved()
            t = r[i + 1]
            if code == r_state:
                o.states.append((t, r[i + 3], r[i + 4], r[i + 5], r[i + 6]))
            elif code == r_wait:
                o.svcs.append((t, r[i + 3], "wait", OK))
            elif code == r_send:
                o.svcs.append((t, r[i + 3], "send", r[i + 7]))
            elif code == r_msg_send:
                o.sends.append((t, r[i + 3], r[i + 4], r[i + 5], r[i + 6], r[i + 7].hex()))
            elif code == r_deliver:
                o.delivers.append((t, r[i + 3], r[i + 4]))
            elif code == r_receive:
                o.receives.append((t, r[i + 3], r[i + 4]))
            elif code == r_alloc:
                buf_msg[r[i + 3]] = r[i + 5]
                o.buffers.append(("alloc", t, r[i + 5]))
            elif code == r_free:
                o.buffers.append(("free", t, buf_msg.get(r[i + 3], -1)))
            elif code == r_compute:
                o.svcs.append((t, r[i + 3], "compute", r[i + 5]))
            elif code == r_send_to:
                o.svcs.append((t, r[i + 3], "send", r[i + 8]))
            elif code == r_alarm:
                o.svcs.append((t, r[i + 3], "alarm", r[i + 6]))
            elif code == r_svc:
                o.svcs.append((t, r[i + 3], r[i + 4], r[i + 6]))
            elif code == r_tx:
                o.links.append(("tx", t, r[i + 3], r[i + 5]))
            elif code == r_rx:
                o.links.append(("rx", t, r[i + 3], r[i + 5]))
            elif code == r_fault:
                o.faults.append((t, r[i + 3]))
            i += width[code]
    return out


def occupancy_difference(kernel: dict[str, int], model: dict[str, int]) -> str | None:
    """The first process or PU whose running time the two count differently."""
    for who in model:
        if kernel.get(who) != model[who]:
            return (
                f"occupancy {who}: kernel {kernel.get(who)} us of running time, model {model[who]}"
            )
    return None


def first_difference(kernel: dict[str, PuObserved], model: dict[str, PuObserved]) -> str | None:
    """The first observation where the two differ, named by PU, kind and index."""
    empty = PuObserved()
    for pu in sorted(set(kernel) | set(model)):
        got_pu, want_pu = kernel.get(pu, empty), model.get(pu, empty)
        for f in fields(PuObserved):
            got, want = getattr(got_pu, f.name), getattr(want_pu, f.name)
            if got == want:
                continue
            for i, (a, b) in enumerate(zip(got, want, strict=False)):
                if a != b:
                    return f"{pu} {f.name} #{i}: kernel {a}, model {b}"
            i = min(len(got), len(want))
            who, extra = ("kernel", got[i]) if len(got) > i else ("model", want[i])
            return f"{pu} {f.name} #{i}: only the {who} has it ({extra})"
    return None
