"""Messages and links: ``msg_send``, ``link_tx``, ``link_rx``, ``msg_deliver``, ``msg_receive``.

A local message: send, deliver (at once, in its one buffer), receive. An
inter-PU message: send on the source PU, ``link_tx`` there, then on arrival
``link_rx`` on the destination PU and deliver there. A message from RCS (an
alarm, a job command, a device) has ``src_pid`` 0.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Final

from yamabico.trace.events import (
    RUNNING,
    WAIT,
    Event,
    LinkRx,
    LinkTx,
    MsgDeliver,
    MsgReceive,
    MsgSend,
)
from yamabico.verify import invariants as inv
from yamabico.verify.procs import acting, find, lookup, who
from yamabico.verify.state import (
    CARRIED,
    ON_WIRE,
    PHASE_NAMES,
    PROCESSED,
    QUEUED,
    RECEIVED,
    SENT,
    MsgState,
    Pair,
)

if TYPE_CHECKING:
    from yamabico.verify.checker import Checker

MAX_LEN: Final = 255  # "The length of a message should be from 0 to 255."
_HEX_DIGITS: Final = "0123456789abcdef"  # (a string of only these strips to "")
_BYTES: Final = {f"{b:02x}": b for b in range(256)}  # "0a" -> 10: a message's key


def _addr(pu: str, pid: int) -> str:
    return f"RCS of {pu}" if pid == 0 else f"{pu}/{pid}"


def on_msg_send(c: Checker, ev: MsgSend) -> None:
    """A message is created on its sender's PU."""
    seq, t = ev.seq, ev.t
    src_pu, src_pid, dst_pu, dst_pid = ev.src_pu, ev.src_pid, ev.dst_pu, ev.dst_pid
    pus = c.pus
    (pus.get(ev.pu) or c.pu(ev.pu)).booted = True
    n, data = ev.len, ev.data
    # (the common case, a well-formed payload, without a call: _check_length says why not)
    if not (
        0 <= n <= MAX_LEN
        and len(data) == 2 * n
        and not data.strip(_HEX_DIGITS)
        and ev.key == (_BYTES.get(data[:2]) if n else None)
    ):
        _check_length(c, ev)
    if ev.pu != src_pu:
        c.fail(
            inv.EXACTLY_ONCE_DELIVERY,
            seq,
            t,
            ev.pu,
            src_pid,
            f"message {ev.msg} from {src_pu} is created on {ev.pu}, not on its sender's PU",
        )
    sender = None
    if src_pid != 0:
        sender = find(c, src_pu, src_pid)
        if sender is None:
            lookup(c, src_pu, src_pid, seq, t, f"message {ev.msg}'s sender")
        elif sender.state != RUNNING:
            acting(c, sender, seq, t, f"sends message {ev.msg}")
    if dst_pid == 0:
        c.fail(
            inv.PID_RANGE,
            seq,
            t,
            ev.pu,
            src_pid,
            f"message {ev.msg} is addressed to pid 0 on {dst_pu}; pid 0 is RCS, which only sends",
        )
    elif find(c, dst_pu, dst_pid) is None:
        lookup(c, dst_pu, dst_pid, seq, t, f"message {ev.msg}'s addressee")
    if src_pid != 0 and src_pu == dst_pu and src_pid == dst_pid:
        c.fail(
            inv.NO_SELF_WAKE,
            seq,
            t,
            ev.pu,
            src_pid,
            f"message {ev.msg} is sent by {_addr(src_pu, src_pid)} to itself",
        )
    elif sender is not None and (dst_pu, dst_pid) not in sender.known:
        c.fail(
            inv.KNOWN_ADDRESSEES,
            seq,
            t,
            ev.pu,
            src_pid,
            f"{who(sender)} sends message {ev.msg} to {_addr(dst_pu, dst_pid)}, which is not "
            "its child or server and has not sent it a message",
        )
    if not c.msg_ids.add(ev.msg):
        if ev.msg in c.msgs:
            c.fail(
                inv.EXACTLY_ONCE_DELIVERY,
                seq,
                t,
                ev.pu,
                src_pid,
                f"message id {ev.msg} is sent again while the first message {ev.msg} is still open",
            )
            return
        c.fail(  # (then followed as a new message: its own events are judged as its own)
            inv.EXACTLY_ONCE_DELIVERY,
            seq,
            t,
            ev.pu,
            src_pid,
            f"message id {ev.msg} is used again after its first message was received: "
            "message ids are unique within the run",
        )
    key = (src_pu, src_pid, dst_pu, dst_pid)
    pair = c.pairs.get(key)
    if pair is None:
        pair = c.pairs[key] = Pair()
    m = MsgState(ev.msg, src_pu, src_pid, dst_pu, dst_pid, seq, t, pair, ev.buf)
    c.msgs[ev.msg] = m
    b = c.bufs.get(ev.buf)
    if b is None:
        why = f"message {ev.msg} is sent from buffer {ev.buf}, which is not allocated"
    elif b.pu != ev.pu:
        why = f"message {ev.msg} is sent from buffer {ev.buf} of {b.pu}, not of {ev.pu}"
    elif b.msg != ev.msg:
        why = f"message {ev.msg} is sent from buffer {ev.buf}, allocated for message {b.msg}"
    elif b.message is not None:
        why = f"message {ev.msg} is sent from buffer {ev.buf}, which holds message {b.msg}"
    else:
        b.message = m
        b.is_src = True
        return
    m.src_buf = -1  # no buffer of its own to judge a local delivery against
    c.fail(inv.BUFFERS_FREED, seq, t, ev.pu, src_pid, why)


def _check_length(c: Checker, ev: MsgSend) -> None:
    """ "The length of a message should be from 0 to 255"; the key is its first byte."""
    n, data = ev.len, ev.data
    why = None
    if not 0 <= n <= MAX_LEN:
        why = f"message {ev.msg} has len {n}, outside 0..{MAX_LEN}"
    elif len(data) != 2 * n or data.strip(_HEX_DIGITS):
        why = f"message {ev.msg} has len {n} but its data is not {n} bytes of lowercase hex"
    else:
        key = int(data[:2], 16) if n else None
        if ev.key != key:
            why = f"message {ev.msg} has key {ev.key}, but its first byte is {key}"
    if why is not None:
        c.fail(inv.MESSAGE_LENGTH, ev.seq, ev.t, ev.pu, ev.src_pid, why)


def _open(c: Checker, ev: LinkTx | LinkRx | MsgDeliver, what: str) -> MsgState | None:
    m = c.msgs.get(ev.msg)
    if m is None:
        c.fail(
            inv.EXACTLY_ONCE_DELIVERY,
            ev.seq,
            ev.t,
            ev.pu,
            getattr(ev, "pid", None),
            f"message {ev.msg} {what}, but it was never sent or was already received",
        )
    return m


def on_link_tx(c: Checker, ev: LinkTx) -> None:
    """An inter-PU message starts crossing a link."""
    (c.pus.get(ev.pu) or c.pu(ev.pu)).booted = True
    m = _open(c, ev, "starts crossing a link")
    if m is None:
        return
    if not m.remote:
        why = f"local message {ev.msg} (on {m.src_pu}) starts crossing link {ev.link}"
    elif m.phase != SENT:
        why = f"message {ev.msg} starts crossing a link while it is {PHASE_NAMES[m.phase]}"
    else:
        # Believed even with a wrong PU field: the message is on the wire (one report).
        m.phase = ON_WIRE
        m.t = ev.t
        if ev.pu == m.src_pu and ev.to_pu == m.dst_pu:
            return
        why = f"message {ev.msg} from {m.src_pu} to {m.dst_pu} crosses from {ev.pu} to {ev.to_pu}"
    c.fail(inv.EXACTLY_ONCE_DELIVERY, ev.seq, ev.t, ev.pu, None, why)


def on_link_rx(c: Checker, ev: LinkRx) -> None:
    """An inter-PU message has crossed its link."""
    (c.pus.get(ev.pu) or c.pu(ev.pu)).booted = True
    m = _open(c, ev, "finishes crossing a link")
    if m is None:
        return
    was = m.phase
    if m.remote and not m.carried:
        # The link carried it, by the log, even when a field is wrong or no link_tx
        # came first: one report, and its source buffer may then be freed.
        m.carried = True
        if was < CARRIED:
            m.phase = CARRIED
            m.t = ev.t
        if was == ON_WIRE and ev.pu == m.dst_pu and ev.from_pu == m.src_pu:
            return
    if was != ON_WIRE:
        why = f"message {ev.msg} finishes crossing a link while it is {PHASE_NAMES[was]}"
    else:
        why = f"message {ev.msg} from {m.src_pu} to {m.dst_pu} arrives on {ev.pu} from {ev.from_pu}"
    c.fail(inv.EXACTLY_ONCE_DELIVERY, ev.seq, ev.t, ev.pu, None, why)


def on_msg_deliver(c: Checker, ev: MsgDeliver) -> None:
    """A message is queued for its receiver."""
    seq, t, pid = ev.seq, ev.t, ev.pid
    unit = c.pus.get(ev.pu) or c.pu(ev.pu)
    unit.booted = True
    p = unit.procs.get(pid)
    m = _open(c, ev, "is delivered")
    if m is None:
        if p is None:
            lookup(c, ev.pu, pid, seq, t, f"message {ev.msg}'s delivery")
        return
    if m.phase >= QUEUED:
        c.fail(
            inv.EXACTLY_ONCE_DELIVERY, seq, t, ev.pu, pid, f"message {ev.msg} is delivered twice"
        )
        return
    if m.phase != (CARRIED if m.remote else SENT):
        c.fail(
            inv.EXACTLY_ONCE_DELIVERY,
            seq,
            t,
            ev.pu,
            pid,
            f"message {ev.msg} is delivered on {ev.pu} while it is {PHASE_NAMES[m.phase]}, "
            "before the link carried it",
        )
    if ev.pu != m.dst_pu or pid != m.dst_pid:
        c.fail(
            inv.EXACTLY_ONCE_DELIVERY,
            seq,
            t,
            ev.pu,
            pid,
            f"message {ev.msg} is delivered to {_addr(ev.pu, pid)}, but it is addressed to "
            f"{_addr(m.dst_pu, m.dst_pid)}",
        )
        m.rcv_pu, m.rcv_pid = ev.pu, pid  # the log is believed: its receiver is this one
    pair = m.pair
    if m.index > pair.delivered:
        c.fail(
            inv.EXACTLY_ONCE_DELIVERY,
            seq,
            t,
            ev.pu,
            pid,
            f"message {ev.msg} from {_addr(m.src_pu, m.src_pid)} overtakes "
            f"{m.index - pair.delivered} message(s) sent to the same receiver before it",
        )
    if m.index >= pair.delivered:
        pair.delivered = m.index + 1
    m.phase = QUEUED
    m.t = t
    if p is None:
        lookup(c, ev.pu, pid, seq, t, f"message {ev.msg}'s delivery")
    else:
        p.queued += 1
        if p.state == WAIT:
            c.suspects.append((p, seq))
    b = c.bufs.get(ev.buf)
    if b is None:
        why = f"message {ev.msg} is queued in buffer {ev.buf}, which is not allocated"
    elif b.pu != ev.pu:
        why = f"message {ev.msg} is queued on {ev.pu} in buffer {ev.buf} of {b.pu}"
    elif b.msg != ev.msg:
        why = f"message {ev.msg} is queued in buffer {ev.buf}, allocated for message {b.msg}"
    elif b.is_dst or (b.message is not None and b.message is not m):
        why = f"message {ev.msg} is queued in buffer {ev.buf}, which holds another message"
    else:
        b.message = m
        b.is_dst = True
        if m.remote or m.src_buf in (-1, ev.buf):
            return
        # (then believed: this buffer holds it until processed; its send buffer is free)
        why = (
            f"local message {ev.msg} is queued in buffer {ev.buf}, not in buffer {m.src_buf} "
            "it was sent from: a local message lives in one buffer"
        )
    c.fail(inv.BUFFERS_FREED, seq, t, ev.pu, pid, why)


def on_msg_receive(c: Checker, ev: MsgReceive) -> None:
    """The receiver takes a message through ``wait``."""
    seq, t, pid = ev.seq, ev.t, ev.pid
    unit = c.pus.get(ev.pu) or c.pu(ev.pu)
    unit.booted = True
    m = c.msgs.pop(ev.msg, None)
    if m is None:
        if pid not in unit.procs:
            lookup(c, ev.pu, pid, seq, t, f"message {ev.msg}'s receipt")
        c.fail(
            inv.EXACTLY_ONCE_DELIVERY,
            seq,
            t,
            ev.pu,
            pid,
            f"message {ev.msg} is received, but it was never delivered or was already received",
        )
        return
    queued = m.phase == QUEUED
    if not queued:
        c.fail(
            inv.EXACTLY_ONCE_DELIVERY,
            seq,
            t,
            ev.pu,
            pid,
            f"message {ev.msg} is received while it is {PHASE_NAMES[m.phase]}, before delivery",
        )
    if ev.pu != m.rcv_pu or pid != m.rcv_pid:
        to = "addressed" if m.rcv_pu == m.dst_pu and m.rcv_pid == m.dst_pid else "delivered"
        c.fail(
            inv.EXACTLY_ONCE_DELIVERY,
            seq,
            t,
            ev.pu,
            pid,
            f"message {ev.msg} is received by {_addr(ev.pu, pid)}, but it is {to} to "
            f"{_addr(m.rcv_pu, m.rcv_pid)}",
        )
    pair = m.pair
    if m.index > pair.received:
        c.fail(
            inv.EXACTLY_ONCE_DELIVERY,
            seq,
            t,
            ev.pu,
            pid,
            f"message {ev.msg} from {_addr(m.src_pu, m.src_pid)} is received before "
            f"{m.index - pair.received} message(s) the same sender sent it earlier",
        )
    if m.index >= pair.received:
        pair.received = m.index + 1
    m.phase = RECEIVED
    m.t = t
    p = unit.procs.get(pid)
    if p is None:
        lookup(c, ev.pu, pid, seq, t, f"message {ev.msg}'s receipt")
        return
    if p.state != RUNNING:
        acting(c, p, seq, t, f"receives message {ev.msg}")
    p.wait_svc_t = -1  # the wait SVC returned this message: it does not also wait
    if queued and p.queued > 0:
        p.queued -= 1
    prev = p.current
    if prev is not None:  # it takes a new message: the last one is processed
        prev.phase = PROCESSED
        prev.t = t
    p.current = m
    if m.src_pid != 0:
        # Register A: "the parent's pid is given on register A, which can be kept".
        p.known.add((m.src_pu, m.src_pid))


def check_end(c: Checker, cutoff: int, last: Event) -> None:
    """At the end every message is received, queued, or in transit on a link."""
    for m in c.msgs.values():
        if m.phase == QUEUED or m.t >= cutoff:
            continue
        if m.remote and m.phase in (SENT, ON_WIRE):
            continue  # waiting for its link or on the wire: in transit
        c.fail(
            inv.EXACTLY_ONCE_DELIVERY,
            m.send_seq,
            m.send_t,
            m.src_pu,
            m.src_pid,
            f"message {m.msg} from {_addr(m.src_pu, m.src_pid)} to "
            f"{_addr(m.dst_pu, m.dst_pid)} is never delivered (it is {PHASE_NAMES[m.phase]} "
            f"at the end, seq {last.seq})",
        )
