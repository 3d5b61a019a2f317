"""The fast path: the common local SVCs, carried out with the fewest Python calls.

Discussion: nearly every SVC of a real run is a ``Wait`` that finds a message
queued, a ``Send`` to a process of the same PU, or a ``Compute``. Each handler
here does exactly what its general twin in ``calls.py`` does for that common
case, emitting the same records in the same order, but in one function, with
several records appended in one call; any other case (a bad argument, a full
pool, another PU, an empty queue, anything waiting for a buffer) is handed to
the general handler untouched. ``Machine(fast=False)`` uses the general
handlers only; ``tests/kernel/test_fast_path.py`` runs generated machines both
ways and requires identical event streams.
"""

from __future__ import annotations

from collections.abc import Callable
from heapq import heappush
from typing import TYPE_CHECKING, Any, Final

from yamabico.kernel import calls, transport
from yamabico.kernel.link import Direction
from yamabico.kernel.pool import BUF_HEADER_BYTES
from yamabico.kernel.pu import ProcessingUnit
from yamabico.kernel.svc import Alarm, Compute, Io, Message, Send, Wait
from yamabico.trace.events import ACTIVE, OK, RUNNING, WAIT, Address
from yamabico.trace.records import (
    R_BUF_ALLOC,
    R_BUF_FREE,
    R_COMPUTE,
    R_LINK_RX,
    R_MSG_DELIVER,
    R_MSG_RECEIVE,
    R_MSG_SEND,
    R_SEND_TO,
    R_STATE,
    R_WAIT,
)

if TYPE_CHECKING:
    from yamabico.kernel.machine import Machine
    from yamabico.kernel.process import Process

BLOCKED: Final = calls.BLOCKED
_GENERAL: Final = calls.HANDLERS  # looked up at each fallback, so a patched handler is used


def wait(m: Machine, proc: Process, pu: ProcessingUnit, svc: Wait) -> Any:
    """``Wait`` with a message queued and nothing waiting for a buffer of this PU."""
    queue = proc.queue
    if pu.backlog or pu.blocked_links:
        return _GENERAL[Wait](m, proc, pu, svc)
    now = m.now_us
    name = pu.name
    if not queue:  # into the wait state, as calls._wait and Machine.leave_running do
        old = proc.current_buf
        pid = proc.pid
        if old is None:
            m._count += 2
            if m._trace:
                m._ext(
                    (R_WAIT, now, name, pid, R_STATE, now, name, pid, RUNNING, WAIT, "wait", None)
                )
        else:
            proc.current_buf = None
            pool = pu.pool
            pool.used -= pool.held.pop(old)
            m._count += 3
            if m._trace:
                # fmt: off
                m._ext((R_WAIT, now, name, pid,
                        R_BUF_FREE, now, name, old,
                        R_STATE, now, name, pid, RUNNING, WAIT, "wait", None))
                # fmt: on
        ran = now - pu.run_start
        pu.busy_us += ran
        proc.busy_us += ran
        pu.running = None
        proc.state = WAIT
        m._dirty.append(pu)
        proc.receiving = True
        return BLOCKED
    msg, src, data, buf = queue.popleft()
    old = proc.current_buf
    proc.current_buf = buf
    if old is None:
        m._count += 2
        if m._trace:
            m._ext((R_WAIT, now, name, proc.pid, R_MSG_RECEIVE, now, name, msg, proc.pid))
    else:
        pool = pu.pool
        pool.used -= pool.held.pop(old)
        m._count += 3
        if m._trace:
            # fmt: off
            m._ext((R_WAIT, now, name, proc.pid,
                    R_BUF_FREE, now, name, old,
                    R_MSG_RECEIVE, now, name, msg, proc.pid))
            # fmt: on
    return Message(src, data, msg)


def send(m: Machine, proc: Process, pu: ProcessingUnit, svc: Send) -> Any:
    """``Send`` of bytes to another live pid of the same PU, with room in the pool."""
    dst = svc.dst
    data = svc.data
    name = pu.name
    if type(dst) is tuple and len(dst) == 2 and dst[0] == name:
        dst = dst[1]  # (this PU, pid): the sender of a message received, answered
    if type(dst) is not int or type(data) is not bytes or dst == proc.pid:
        return _GENERAL[Send](m, proc, pu, svc)
    target = pu.procs.get(dst)
    size = len(data)
    pool = pu.pool
    footprint = size + BUF_HEADER_BYTES
    if target is None or size > calls.MAX_LEN or pool.used + footprint > pool.capacity:
        return _GENERAL[Send](m, proc, pu, svc)
    now = m.now_us
    pid = proc.pid
    msg = m._next_msg
    m._next_msg = msg + 1
    buf = m._next_buf
    m._next_buf = buf + 1
    pool.used += footprint
    pool.held[buf] = footprint
    target.queue.append((msg, proc.address, data, buf))
    key = data[0] if data else None
    wakes = target.state == WAIT and not target.faulted
    if not wakes:
        m._count += 4
        if m._trace:
            # fmt: off
            m._ext((R_SEND_TO, now, name, pid, name, dst, size, key, OK,
                    R_BUF_ALLOC, now, name, buf, size, msg,
                    R_MSG_SEND, now, name, msg, pid, name, dst, data, buf,
                    R_MSG_DELIVER, now, name, msg, dst, buf))
            # fmt: on
    else:
        m._count += 5
        if m._trace:
            # fmt: off
            m._ext((R_SEND_TO, now, name, pid, name, dst, size, key, OK,
                    R_BUF_ALLOC, now, name, buf, size, msg,
                    R_MSG_SEND, now, name, msg, pid, name, dst, data, buf,
                    R_MSG_DELIVER, now, name, msg, dst, buf,
                    R_STATE, now, name, dst, WAIT, ACTIVE, "message", msg))
            # fmt: on
        target.state = ACTIVE
        act = m._act + 1
        m._act = act
        target.act_seq = act
        heappush(pu.ready, (-target.priority, act, dst))
        if target.priority > proc.priority:
            # Only a higher priority can change this PU's dispatch: the sender is
            # running, so settling this PU for a lower one would do nothing.
            m._dirty.append(pu)
    return OK


def compute(m: Machine, proc: Process, pu: ProcessingUnit, svc: Compute) -> Any:
    """``Compute`` of a whole number of microseconds >= 0 (already paid as its cost)."""
    us = svc.us
    if type(us) is not int or us < 0:
        return _GENERAL[Compute](m, proc, pu, svc)
    m._count += 1
    if m._trace:
        m._ext((R_COMPUTE, m.now_us, pu.name, proc.pid, us, OK))
    return OK


def rcs_send(m: Machine, dst: Address, data: bytes) -> None:
    """``transport.rcs_send`` of a message that fits (an alarm, a job, a device's).

    ``send_local``, ``deliver`` and ``Machine.activate`` written out; a full pool or
    a backlog goes to the general action.
    """
    pu = m.pus[dst[0]]
    pool = pu.pool
    size = len(data)
    footprint = size + BUF_HEADER_BYTES
    proc = pu.procs.get(dst[1])
    if proc is None or pu.backlog or pool.used + footprint > pool.capacity:
        transport.rcs_send(m, dst, data)
        return
    now = m.now_us
    name = pu.name
    pid = proc.pid
    msg = m._next_msg
    m._next_msg = msg + 1
    buf = m._next_buf
    m._next_buf = buf + 1
    pool.used += footprint
    pool.held[buf] = footprint
    proc.queue.append((msg, (name, 0), data, buf))
    if proc.state != WAIT or proc.faulted:
        m._count += 3
        if m._trace:
            # fmt: off
            m._ext((R_BUF_ALLOC, now, name, buf, size, msg,
                    R_MSG_SEND, now, name, msg, 0, name, pid, data, buf,
                    R_MSG_DELIVER, now, name, msg, pid, buf))
            # fmt: on
        return
    m._count += 4
    if m._trace:
        # fmt: off
        m._ext((R_BUF_ALLOC, now, name, buf, size, msg,
                R_MSG_SEND, now, name, msg, 0, name, pid, data, buf,
                R_MSG_DELIVER, now, name, msg, pid, buf,
                R_STATE, now, name, pid, WAIT, ACTIVE, "message", msg))
        # fmt: on
    proc.state = ACTIVE
    act = m._act + 1
    m._act = act
    proc.act_seq = act
    heappush(pu.ready, (-proc.priority, act, pid))
    m._dirty.append(pu)


def arrive(m: Machine, direction: Direction) -> None:
    """``transport.arrive`` and ``land`` of a message that fits at its destination.

    ``alloc``, ``free_buffer`` (with nothing waiting for a buffer of the source PU),
    ``deliver`` and ``Machine.activate`` written out; anything else goes the
    general way from where it differs.
    """
    direction.arrived = True
    dst_pu = m.pus[direction.dst_pu]
    item = direction.on_wire
    assert item is not None  # kernel invariant: arrive follows start_tx
    data = item.data
    size = len(data)
    footprint = size + BUF_HEADER_BYTES
    pool = dst_pu.pool
    if pool.used + footprint > pool.capacity:
        dst_pu.blocked_links.append(direction)
        return
    src_pu = m.pus[direction.src_pu]
    proc = dst_pu.procs.get(item.dst[1])
    if proc is None or src_pu.backlog or src_pu.blocked_links:
        transport.land(m, direction, dst_pu, item)
        return
    now = m.now_us
    name = dst_pu.name
    pid = proc.pid
    msg = item.msg
    buf = m._next_buf
    m._next_buf = buf + 1
    pool.used += footprint
    pool.held[buf] = footprint
    src_pool = src_pu.pool
    src_pool.used -= src_pool.held.pop(item.src_buf)
    proc.queue.append((msg, item.src, data, buf))
    wakes = proc.state == WAIT and not proc.faulted
    if not wakes:
        m._count += 4
        if m._trace:
            # fmt: off
            m._ext((R_BUF_ALLOC, now, name, buf, size, msg,
                    R_LINK_RX, now, name, msg, direction.name, direction.src_pu,
                    R_BUF_FREE, now, src_pu.name, item.src_buf,
                    R_MSG_DELIVER, now, name, msg, pid, buf))
            # fmt: on
    else:
        m._count += 5
        if m._trace:
            # fmt: off
            m._ext((R_BUF_ALLOC, now, name, buf, size, msg,
                    R_LINK_RX, now, name, msg, direction.name, direction.src_pu,
                    R_BUF_FREE, now, src_pu.name, item.src_buf,
                    R_MSG_DELIVER, now, name, msg, pid, buf,
                    R_STATE, now, name, pid, WAIT, ACTIVE, "message", msg))
            # fmt: on
        proc.state = ACTIVE
        act = m._act + 1
        m._act = act
        proc.act_seq = act
        heappush(dst_pu.ready, (-proc.priority, act, pid))
        m._dirty.append(dst_pu)
    direction.on_wire = None
    direction.arrived = False
    if direction.queue:
        transport.start_tx(m, direction)


#: The fast handlers by SVC type, beside the general ones for the rest.
HANDLERS: Final[dict[type, Callable[..., Any]]] = {
    Wait: wait,
    Send: send,
    Compute: compute,
    Alarm: calls.HANDLERS[Alarm],
    Io: calls.HANDLERS[Io],
}
