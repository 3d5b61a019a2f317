"""What a run did, per PU and kind by kind: the part the reference model predicts.

:func:`observe_machine` reads it from a kernel trace;
:class:`~yamabico.fuzz.machine_model.MachineModel` builds it by running the
machine's rules; :func:`first_difference` names the first event where the two
disagree. Observations are kept per PU: events of one PU at one instant come in
one order, whatever the order of PUs.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field, fields

from yamabico.trace.events import (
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
