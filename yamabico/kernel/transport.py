"""Moving messages: buffers, local delivery, links between PUs and RCS's own messages.

"Each message buffer is allocated by RCS if requested, and it is freed after the
message is processed by the receiver." A local message lives in one buffer of its
PU from send to the receiver's next ``Wait``. An inter-PU message holds its source
buffer until the link has carried it; the destination PU then allocates its own.
Nothing is lost: a message that finds the destination pool full waits (in the link,
or in RCS's backlog for RCS messages) until a buffer is freed there.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from yamabico.kernel.choice import wire_us
from yamabico.kernel.link import Direction, InFlight
from yamabico.kernel.pu import ProcessingUnit
from yamabico.kernel.svc import Message
from yamabico.trace.events import WAIT, Address
from yamabico.trace.records import (
    R_BUF_ALLOC,
    R_BUF_FREE,
    R_LINK_RX,
    R_LINK_TX,
    R_MSG_DELIVER,
    R_MSG_RECEIVE,
    R_MSG_SEND,
)

if TYPE_CHECKING:
    from yamabico.kernel.machine import Machine
    from yamabico.kernel.process import Process


def alloc(m: Machine, pu: ProcessingUnit, size: int, msg: int) -> int:
    """Take a buffer for message ``msg`` from ``pu``'s pool (the caller checked it fits)."""
    buf = m.new_buf()
    pu.pool.take(buf, size)
    m.rec((R_BUF_ALLOC, m.now_us, pu.name, buf, size, msg))
    return buf


def free_buffer(m: Machine, pu: ProcessingUnit, buf: int) -> None:
    """Return a buffer to ``pu``'s pool and let anything waiting for one retry."""
    pu.pool.give(buf)
    m.rec((R_BUF_FREE, m.now_us, pu.name, buf))
    if pu.backlog or pu.blocked_links:
        m.at(m.now_us, retry_waiting, m, pu)


def emit_send(m: Machine, msg: int, src: Address, dst: Address, data: bytes, buf: int) -> None:
    """Record the creation of a message on its source PU."""
    m.rec((R_MSG_SEND, m.now_us, src[0], msg, src[1], dst[0], dst[1], data, buf))


def deliver(
    m: Machine, pu: ProcessingUnit, proc: Process, msg: int, src: Address, data: bytes, buf: int
) -> None:
    """Queue a message for its receiver; a waiting receiver becomes active."""
    proc.queue.append((msg, src, data, buf))
    m.rec((R_MSG_DELIVER, m.now_us, pu.name, msg, proc.pid, buf))
    if proc.state == WAIT and not proc.faulted:
        m.activate(proc, pu, "message", msg)


def receive(m: Machine, proc: Process, pu: ProcessingUnit) -> Message:
    """Take the head of ``proc``'s queue: the result of its ``Wait``."""
    msg, src, data, buf = proc.queue.popleft()
    proc.current_buf = buf
    m.rec((R_MSG_RECEIVE, m.now_us, pu.name, msg, proc.pid))
    return Message(sender=src, data=data, msg=msg)


def send_local(m: Machine, pu: ProcessingUnit, src: Address, dst: Process, data: bytes) -> None:
    """A message between two processes of one PU: one buffer, delivered at once."""
    msg = m.new_msg()
    buf = alloc(m, pu, len(data), msg)
    emit_send(m, msg, src, (pu.name, dst.pid), data, buf)
    deliver(m, pu, dst, msg, src, data, buf)


def send_remote(m: Machine, pu: ProcessingUnit, src: Address, dst: Address, data: bytes) -> None:
    """A message to another PU: it waits in the link's FIFO in its source buffer."""
    msg = m.new_msg()
    buf = alloc(m, pu, len(data), msg)
    emit_send(m, msg, src, dst, data, buf)
    direction = pu.links[dst[0]]
    direction.queue.append(InFlight(msg, src, dst, data, buf))
    if direction.on_wire is None:
        start_tx(m, direction)


def start_tx(m: Machine, direction: Direction) -> None:
    """Put the next queued message of a direction on the wire."""
    item = direction.queue.popleft()
    direction.on_wire = item
    direction.arrived = False
    m.rec((R_LINK_TX, m.now_us, direction.src_pu, item.msg, direction.name, direction.dst_pu))
    m.at(m.now_us + wire_us(m, direction, len(item.data)), arrive, m, direction)


def arrive(m: Machine, direction: Direction) -> None:
    """A message has crossed the wire: allocate at the destination, or wait for room."""
    direction.arrived = True
    dst_pu = m.pus[direction.dst_pu]
    item = direction.on_wire
    assert item is not None  # kernel invariant: arrive follows start_tx
    if not dst_pu.pool.fits(len(item.data)):
        dst_pu.blocked_links.append(direction)
        return
    land(m, direction, dst_pu, item)


def land(m: Machine, direction: Direction, dst_pu: ProcessingUnit, item: InFlight) -> None:
    """Move an arrived message into a destination buffer and free its source buffer."""
    buf = alloc(m, dst_pu, len(item.data), item.msg)
    m.rec((R_LINK_RX, m.now_us, dst_pu.name, item.msg, direction.name, direction.src_pu))
    free_buffer(m, m.pus[direction.src_pu], item.src_buf)
    deliver(m, dst_pu, m.process(item.dst), item.msg, item.src, item.data, buf)
    direction.on_wire = None
    direction.arrived = False
    if direction.queue:
        start_tx(m, direction)


def rcs_send(m: Machine, dst: Address, data: bytes) -> None:
    """RCS itself (pid 0 of the destination PU) sends a message: alarm, job, device."""
    pu = m.pus[dst[0]]
    if not pu.pool.fits(len(data)) or pu.backlog:
        pu.backlog.append((dst[1], data))  # keep RCS messages in their order
        return
    send_local(m, pu, (pu.name, 0), m.process(dst), data)


def retry_waiting(m: Machine, pu: ProcessingUnit) -> None:
    """After a buffer was freed on ``pu``: land blocked links, then RCS's backlog, in order."""
    while pu.blocked_links:
        direction = pu.blocked_links[0]
        item = direction.on_wire
        assert item is not None  # a blocked direction holds its message
        if not pu.pool.fits(len(item.data)):
            break
        pu.blocked_links.pop(0)
        land(m, direction, pu, item)
    while pu.backlog:
        pid, data = pu.backlog[0]
        if not pu.pool.fits(len(data)):
            break
        pu.backlog.pop(0)
        send_local(m, pu, (pu.name, 0), pu.procs[pid], data)
