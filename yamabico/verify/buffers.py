"""Message buffers: ``buf_alloc`` and ``buf_free``.

"Each message buffer is allocated by RCS if requested, and it is freed after the
message is processed by the receiver." A local message lives in one buffer from
its send until its receiver next calls ``wait``. An inter-PU message holds its
source buffer until the link has carried it; the destination PU allocates its
own, freed like a local one.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from yamabico.trace.events import BufAlloc, BufFree, Event
from yamabico.verify import invariants as inv
from yamabico.verify.state import PHASE_NAMES, PROCESSED, QUEUED, RECEIVED, BufState

if TYPE_CHECKING:
    from yamabico.verify.checker import Checker


def on_buf_alloc(c: Checker, ev: BufAlloc) -> None:
    """A buffer is taken from a PU's pool."""
    (c.pus.get(ev.pu) or c.pu(ev.pu)).booted = True
    held = c.bufs.get(ev.buf)
    if held is not None:
        c.fail(
            inv.BUFFERS_FREED,
            ev.seq,
            ev.t,
            ev.pu,
            None,
            f"buffer {ev.buf} is allocated again while still held (allocated at seq {held.seq})",
        )
        return
    if not c.buf_ids.add(ev.buf):
        c.fail(  # (then followed as a new buffer)
            inv.BUFFERS_FREED,
            ev.seq,
            ev.t,
            ev.pu,
            None,
            f"buffer id {ev.buf} is allocated again after it was freed: buffer ids are "
            "unique within the run",
        )
    c.bufs[ev.buf] = BufState(ev.buf, ev.pu, ev.msg, ev.seq, ev.t)


def on_buf_free(c: Checker, ev: BufFree) -> None:
    """A buffer is returned to its PU's pool."""
    (c.pus.get(ev.pu) or c.pu(ev.pu)).booted = True
    b = c.bufs.pop(ev.buf, None)
    if b is None:
        why = f"buffer {ev.buf} is freed, but it is not held (freed twice, or never allocated)"
    elif b.pu != ev.pu:
        why = f"buffer {ev.buf} of {b.pu} is freed on {ev.pu}"
    else:
        m = b.message
        if m is None:
            why = f"buffer {ev.buf} is freed before message {b.msg} was sent or queued in it"
        elif b.is_dst and m.phase < RECEIVED:
            why = (
                f"buffer {ev.buf} is freed while its message {m.msg} is "
                f"{PHASE_NAMES[m.phase]}, before its receiver took it"
            )
        elif not b.is_dst and m.remote and not m.carried:
            # (whether or not a delivery came first: only a link_rx carries a message)
            why = (
                f"source buffer {ev.buf} of message {m.msg} is freed while the message is "
                f"{PHASE_NAMES[m.phase]}, before a link_rx carried it"
            )
        elif not b.is_dst and not m.remote and m.phase < QUEUED:
            why = f"buffer {ev.buf} is freed before its message {m.msg} was delivered"
        else:
            return
    c.fail(inv.BUFFERS_FREED, ev.seq, ev.t, ev.pu, None, why)


def check_end(c: Checker, cutoff: int, last: Event) -> None:
    """At the end only buffers of queued, in-transit or currently processed messages are held."""
    for b in c.bufs.values():
        m = b.message
        if m is None:
            if b.t >= cutoff:
                continue
            why = f"buffer {b.buf} is still held at the end, but message {b.msg} never used it"
        elif m.t >= cutoff:
            continue
        elif b.is_dst:
            if m.phase != PROCESSED:
                continue  # queued, or being processed by its receiver
            why = (
                f"buffer {b.buf} of message {m.msg} is still held at the end, though its "
                "receiver has called wait since it took the message"
            )
        elif m.remote:
            if not m.carried:
                continue  # in transit: no link_rx has carried it yet
            why = (
                f"source buffer {b.buf} of message {m.msg} is still held at the end, though "
                "the link carried the message"
            )
        else:
            if m.phase < QUEUED:
                continue  # never delivered: exactly-once-delivery reports the message
            why = f"buffer {b.buf} of message {m.msg} is still held at the end, unused"
        c.fail(inv.BUFFERS_FREED, b.seq, b.t, b.pu, None, f"{why} (end at seq {last.seq})")
