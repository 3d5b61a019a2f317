"""A burst: one PU's run of busy periods that nothing else can come before.

Discussion: the plain loop (``Machine._loop`` with ``fast=False``) pops the end of
a busy period, lets the pending SVC take effect, steps the program to its next SVC,
schedules the end of that SVC's cost on the heap and settles the dispatcher. When
that next end would be the very next action of the heap anyway (nothing due before
it, nothing due at the same instant with an earlier insertion number, within the
duration, no stop, no ``max_events``), pushing it and popping it again changes
nothing: :func:`run_burst` goes on at once (*run-ahead*). It also goes on across
the dispatcher when the only change is on its own PU: a ``Wait`` that blocks
dispatches the next active process, a ``Send`` that wakes a higher priority preempts
the sender and dispatches the receiver, and the context switch of the process
switched in is one more busy end to run ahead to.

Everything the common case touches is a local variable of one function: the PU's
costs, pool, ready list and processes, the record buffer's ``extend``, the running
process and its pid. The common SVCs are carried out here, with the same records in
the same order as their general handlers (``calls.py``, ``transport.py``) and the
same steps as the dispatcher's methods (``Machine._reschedule``, ``_preempt``,
``_dispatch``): ``Compute``; ``Wait`` (a message queued, or into the wait state);
``Send`` of bytes to another process of the same PU with room in the pool;
``Alarm``. Anything else (a bad argument, a full pool, another PU, a device, a
buffer that something waits for) goes to the machine's handler table and the
general settle, and the burst goes on afterwards if run-ahead still allows.

Each insertion number is taken when the plain loop would take it, so whatever is
scheduled later keeps its place, and ``now_us`` is the same at every step.
``busy_end`` is set only when something could read it (a settle that may preempt,
or the push). ``tests/kernel/test_fast_path.py`` holds all of it to the general path.
"""

from __future__ import annotations

from heapq import heappop, heappush
from typing import TYPE_CHECKING, Any, Final

from yamabico.kernel import calls, transport
from yamabico.kernel.link import InFlight
from yamabico.kernel.pool import BUF_HEADER_BYTES
from yamabico.kernel.pu import ProcessingUnit
from yamabico.kernel.settle import settle_fast
from yamabico.kernel.svc import Alarm, Compute, Message, Send, Wait
from yamabico.trace.events import ACTIVE, OK, RUNNING, WAIT
from yamabico.trace.records import (
    R_ALARM,
    R_BUF_ALLOC,
    R_BUF_FREE,
    R_COMPUTE,
    R_LINK_TX,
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


class _Marker:
    """A kind of pending step that is not an SVC type."""

    __slots__ = ("name",)

    def __init__(self, name: str) -> None:
        self.name = name

    def __repr__(self) -> str:
        return self.name


_BLOCKED: Final = calls.BLOCKED
#: No SVC pending: the program is sent the value waiting for it (``Process.resume``).
_RESUME: Final = _Marker("RESUME")
#: Not a common case: carried out through the machine's handler table.
_OTHER: Final = _Marker("OTHER")
#: A ``Send`` to another PU (carried out here when a link joins them and it fits).
_REMOTE: Final = _Marker("REMOTE")
_MAX_LEN: Final = calls.MAX_LEN
_HEAD: Final = BUF_HEADER_BYTES


def classify(svc: Any, pu_name: str, pid: int) -> tuple[Any, Any]:
    """What the burst does with the pending ``svc`` of process ``pid`` of ``pu_name``.

    Its kind: ``Compute``, ``Wait``, ``Send``, ``Alarm`` when it is a common case
    as far as the SVC itself tells (the arguments' types and ranges: what the
    machine's state decides is checked when it takes effect), ``_RESUME`` for no
    SVC, ``_REMOTE`` for a ``Send`` to ``(pu, pid)`` of another PU, else ``_OTHER``;
    and for a ``Send``, the local pid it goes to (or that address). The burst's
    cost step decides the same, written out.
    """
    kind = type(svc)
    if svc is None:
        return _RESUME, 0
    if kind is Wait:
        return Wait, 0
    if kind is Compute:
        us = svc.us
        return (Compute if type(us) is int and us >= 0 else _OTHER), 0
    if kind is Send:
        dst = svc.dst
        data = svc.data
        if type(data) is not bytes or len(data) > _MAX_LEN:
            return _OTHER, 0
        if type(dst) is int:
            return (Send, dst) if dst != pid else (_OTHER, 0)
        if type(dst) is tuple and len(dst) == 2 and type(dst[0]) is str and type(dst[1]) is int:
            if dst[0] != pu_name:
                return _REMOTE, dst
            if dst[1] != pid:
                return Send, dst[1]
        return _OTHER, 0
    if kind is Alarm:
        us = svc.us
        data = svc.data
        if type(us) is int and us >= 0 and type(data) is bytes and len(data) <= _MAX_LEN:
            return Alarm, 0
    return _OTHER, 0


def constants(m: Machine, pu: ProcessingUnit) -> tuple[Any, ...]:
    """What a burst on ``pu`` reads and never changes after boot, as one tuple (cached).

    A burst starts at nearly every busy end of a multi-PU run: unpacking one tuple
    is cheaper than two dozen attribute loads. With them: each size's ``Send``
    cost, and which pid of this PU each process's own address object stands for
    (-1: another PU's), so that a reply to ``msg.sender`` is resolved by identity.
    """
    consts = pu.burst
    if consts is None:
        costs = pu.costs
        pool = pu.pool
        consts = pu.burst = (
            pu.name,
            costs.wait_us,
            costs.compute_us,
            costs.alarm_us,
            costs.switch_us,
            pool,
            pool.held,
            pool.capacity,
            pu.procs,
            pu.ready,
            pu.links,
            m.pus,
            [costs.send_us + costs.send_per_byte_us * size for size in range(calls.MAX_LEN + 1)],
            {
                id(other.address): (other.pid if unit is pu else -1)
                for unit in m.pus.values()
                for other in unit.procs.values()
            },
            m._heap,
            m._dirty,
            m._handlers,
            m._busy_action,
            m._trace,
            m._flush_at,
        )
    return consts


def run_burst(m: Machine, proc: Process, now: int, until_us: int, limit: int) -> None:
    """Carry out the end of ``proc``'s busy period at ``now``, then run ahead.

    Returns when the next busy end of its PU has been pushed on the heap, when the
    PU has nothing to run, or when a general handler left the dispatcher to the
    caller's settle (``m._dirty`` not empty). The clock, the event count and the
    insertion counter live in locals and are written back to ``m`` before any code
    outside this function runs (a handler, the sink, the settle, a fault); so does
    the running process's pending SVC.
    """
    pu = proc.unit
    (
        name,
        wait_us,
        compute_us,
        alarm_us,
        switch_us,
        pool,
        held,
        capacity,
        procs,
        ready,
        links,
        pus,
        send_cost,
        addresses,
        heap,
        dirty,
        handlers,
        busy_done,
        trace,
        flush_at,
    ) = pu.burst or constants(m, pu)
    ext = m._ext
    count = m._count
    n = m._n
    # Before `horizon` (the head of the heap, or just after the duration) a busy end
    # is the next action for sure; at it, the tie rule decides.
    horizon = until_us + 1
    if heap and heap[0][0] < horizon:
        horizon = heap[0][0]
    pid = proc.pid
    step = proc.gen.send
    address = proc.address
    svc: Any = proc.pending
    proc.pending = None
    known = proc.pending_kind  # how the burst that pushed this end classified it
    if known is not None and known[0] is svc:
        kind = known[1]
        sdst = known[2]
    else:
        kind, sdst = classify(svc, name, pid)
    end = 0
    while True:  # one process after another, for as long as run-ahead allows
        top = None
        while True:  # one SVC after another of `proc`
            # -- the effect of the pending SVC (Machine._advance's first half)
            value: Any
            if kind is Compute:
                count += 1
                if trace:
                    ext((R_COMPUTE, now, name, pid, svc.us, OK))
                value = OK
            elif kind is Wait and not pu.backlog and not pu.blocked_links:
                # (a buffer freed while something waits for one goes the general way)
                old = proc.current_buf
                queue = proc.queue
                if queue:  # calls._wait and transport.receive
                    msg, src, data, buf = queue.popleft()
                    proc.current_buf = buf
                    if old is None:
                        count += 2
                        if trace:
                            ext((R_WAIT, now, name, pid, R_MSG_RECEIVE, now, name, msg, pid))
                    else:
                        pool.used -= held.pop(old)
                        count += 3
                        if trace:
                            # fmt: off
                            ext((R_WAIT, now, name, pid,
                                 R_BUF_FREE, now, name, old,
                                 R_MSG_RECEIVE, now, name, msg, pid))
                            # fmt: on
                    value = Message(src, data, msg)
                else:  # into the wait state: calls._wait and Machine.leave_running
                    if old is None:
                        count += 2
                        if trace:
                            # fmt: off
                            ext((R_WAIT, now, name, pid,
                                 R_STATE, now, name, pid, RUNNING, WAIT, "wait", None))
                            # fmt: on
                    else:
                        proc.current_buf = None
                        pool.used -= held.pop(old)
                        count += 3
                        if trace:
                            # fmt: off
                            ext((R_WAIT, now, name, pid,
                                 R_BUF_FREE, now, name, old,
                                 R_STATE, now, name, pid, RUNNING, WAIT, "wait", None))
                            # fmt: on
                    ran = now - pu.run_start
                    pu.busy_us += ran
                    proc.busy_us += ran
                    pu.running = None
                    proc.state = WAIT
                    proc.receiving = True
                    break  # the dispatcher picks the next process
            elif (
                kind is Send
                and (target := procs.get(sdst)) is not None
                and pool.used + (size := len(data := svc.data)) + _HEAD <= capacity
            ):  # calls._send and transport.send_local
                msg = m._next_msg
                m._next_msg = msg + 1
                buf = m._next_buf
                m._next_buf = buf + 1
                pool.used += size + _HEAD
                held[buf] = size + _HEAD
                target.queue.append((msg, address, data, buf))
                if target.state != WAIT or target.faulted:
                    count += 4
                    if trace:
                        key = data[0] if data else None
                        # fmt: off
                        ext((R_SEND_TO, now, name, pid, name, sdst, size, key, OK,
                             R_BUF_ALLOC, now, name, buf, size, msg,
                             R_MSG_SEND, now, name, msg, pid, name, sdst, data, buf,
                             R_MSG_DELIVER, now, name, msg, sdst, buf))
                        # fmt: on
                    value = OK
                else:  # the receiver becomes active: Machine.activate
                    count += 5
                    if trace:
                        key = data[0] if data else None
                        # fmt: off
                        ext((R_SEND_TO, now, name, pid, name, sdst, size, key, OK,
                             R_BUF_ALLOC, now, name, buf, size, msg,
                             R_MSG_SEND, now, name, msg, pid, name, sdst, data, buf,
                             R_MSG_DELIVER, now, name, msg, sdst, buf,
                             R_STATE, now, name, sdst, WAIT, ACTIVE, "message", msg))
                        # fmt: on
                    target.state = ACTIVE
                    act = m._act + 1
                    m._act = act
                    target.act_seq = act
                    if target.priority > proc.priority:
                        # The dispatcher would preempt the sender for it at once: every
                        # other active process has at most the sender's priority (the
                        # last settle saw to it), so it is the top of the ready list,
                        # which it would enter and leave again: it is dispatched directly.
                        proc.resume = OK  # the sender's step, when it runs again
                        top = target
                        break
                    heappush(ready, (-target.priority, act, sdst))
                    value = OK  # equal or lower never preempts: nothing to settle
            elif kind is _RESUME:
                value = proc.resume
                proc.resume = None
            elif (
                kind is _REMOTE
                and (direction := links.get(sdst[0])) is not None
                and sdst[1] in pus[sdst[0]].procs
                and pool.used + (size := len(data := svc.data)) + _HEAD <= capacity
            ):  # calls._send, transport.send_remote and start_tx
                msg = m._next_msg
                m._next_msg = msg + 1
                buf = m._next_buf
                m._next_buf = buf + 1
                pool.used += size + _HEAD
                held[buf] = size + _HEAD
                dst_pu, dst_pid = sdst
                count += 3
                if trace:
                    key = data[0] if data else None
                    # fmt: off
                    ext((R_SEND_TO, now, name, pid, dst_pu, dst_pid, size, key, OK,
                         R_BUF_ALLOC, now, name, buf, size, msg,
                         R_MSG_SEND, now, name, msg, pid, dst_pu, dst_pid, data, buf))
                    # fmt: on
                direction.queue.append(InFlight(msg, address, (dst_pu, dst_pid), data, buf))
                if direction.on_wire is None:  # the line is free: on the wire now
                    item = direction.queue.popleft()
                    direction.on_wire = item
                    direction.arrived = False
                    count += 1
                    if trace:
                        ext((R_LINK_TX, now, name, item.msg, direction.name, direction.dst_pu))
                    n += 1
                    arrival = now + direction.latency_us(len(item.data))
                    heappush(heap, (arrival, n, transport.arrive, (m, direction)))
                    if arrival < horizon:
                        horizon = arrival
                value = OK
            elif kind is Alarm:  # calls._alarm
                us = svc.us
                data = svc.data
                count += 1
                if trace:
                    ext((R_ALARM, now, name, pid, us, len(data), OK))
                n += 1
                heappush(heap, (now + us, n, transport.rcs_send, (m, address, data)))
                if now + us < horizon:
                    horizon = now + us
                value = OK
            else:  # the general handler
                m.now_us = now
                m._count = count
                m._n = n
                value = handlers[type(svc)](m, proc, pu, svc)
                count = m._count
                n = m._n
                ext = m._ext  # a handler may have flushed (a device)
                horizon = until_us + 1
                if heap and heap[0][0] < horizon:
                    horizon = heap[0][0]
                if value is _BLOCKED or proc.faulted:
                    return  # off the processor: the caller settles
                if dirty and ready:  # only an activation can put a higher one there
                    high = pu.top_ready()
                    if high is not None and high.priority > proc.priority:
                        proc.resume = value
                        return  # it woke a higher priority: the caller's settle preempts
            # -- step the program to its next SVC and pay its cost (the second half)
            try:
                svc = step(value)
            except StopIteration:
                m.now_us = now
                m._count = count
                m._n = n
                m.fault(proc, pu, "program returned: an RCS process never ends, it waits")
                return
            except Exception as exc:  # a process's crash is data, not a kernel bug
                m.now_us = now
                m._count = count
                m._n = n
                m.fault(proc, pu, f"{type(exc).__name__}: {exc}")
                return
            kind = type(svc)  # and what the effect will do: `classify`, written out
            if kind is Wait:
                cost = wait_us
            elif kind is Compute and type(svc.us) is int:
                us = svc.us
                if us >= 0:
                    cost = compute_us + us
                else:
                    cost = compute_us
                    kind = _OTHER
            elif kind is Send and type(svc.data) is bytes:
                size = len(svc.data)
                sdst = svc.dst
                if size <= _MAX_LEN:
                    cost = send_cost[size]
                    if type(sdst) is int:
                        if sdst == pid:
                            kind = _OTHER
                    else:
                        local = addresses.get(id(sdst))  # a process's own address object?
                        if local is None:  # some other object: look at it
                            if (
                                type(sdst) is tuple
                                and len(sdst) == 2
                                and type(sdst[0]) is str
                                and type(sdst[1]) is int
                            ):
                                if sdst[0] != name:
                                    kind = _REMOTE
                                elif sdst[1] != pid:
                                    sdst = sdst[1]  # (this PU, pid)
                                else:
                                    kind = _OTHER
                            else:
                                kind = _OTHER
                        elif local < 0:
                            kind = _REMOTE
                        elif local != pid:
                            sdst = local  # the sender of a message received, answered
                        else:
                            kind = _OTHER
                else:
                    cost = send_cost[_MAX_LEN]
                    kind = _OTHER
            elif kind is Alarm:
                cost = alarm_us
                us = svc.us
                data = svc.data
                if not (
                    type(us) is int and us >= 0 and type(data) is bytes and len(data) <= _MAX_LEN
                ):
                    kind = _OTHER
            else:
                general = calls.cost(pu.costs, svc)
                if general is None:
                    m.now_us = now
                    m._count = count
                    m._n = n
                    what = f"{svc!r} ({type(svc).__name__})"
                    m.fault(proc, pu, f"yielded {what}, which is not an SVC")
                    return
                cost = general
                kind = _OTHER
            end = now + cost
            n += 1
            if dirty:  # a general handler marked a PU: push and settle as the plain loop does
                m.now_us = now
                m._count = count
                m._n = n
                proc.pending = svc
                proc.pending_kind = (svc, kind, sdst)
                proc.busy_end = end
                heappush(heap, (end, n, busy_done, (proc, proc.token)))
                settle_fast(m)
                return
            # -- run-ahead to (end, n), or schedule it as the plain loop does
            if trace and len(m._buf) > flush_at:
                m.now_us = now
                m._count = count
                m._n = n
                m.flush()  # as the plain loop does after each action
                ext = m._ext
                horizon = until_us + 1  # the sink may have scheduled something
                if heap and heap[0][0] < horizon:
                    horizon = heap[0][0]
            if (
                (end < horizon or (end <= until_us and heap[0][0] == end and heap[0][1] > n))
                and count < limit
                and m._stop_reason is None
            ):
                now = end
                continue
            m.now_us = now
            m._count = count
            m._n = n
            proc.pending = svc
            proc.pending_kind = (svc, kind, sdst)
            proc.busy_end = end
            heappush(heap, (end, n, busy_done, (proc, proc.token)))
            return
        # -- the dispatcher, for this PU: the only one that changed (Machine._reschedule)
        if top is None:  # `proc` went to wait: the highest active one, if any
            while ready:
                _, act, tpid = ready[0]
                cand = procs[tpid]
                if cand.state != ACTIVE or cand.act_seq != act or cand.faulted:
                    heappop(ready)  # a stale entry (lazy deletion)
                    continue
                top = cand
                break
            if top is None:
                m.now_us = now
                m._count = count
                m._n = n
                return  # nothing active: the PU is idle
            if top.remaining_us + switch_us <= 0:
                m.now_us = now
                m._count = count
                m._n = n
                dirty.append(pu)  # no switch time: the general settle steps it at once
                return
            heappop(ready)
        else:  # `proc` woke `top`, of a higher priority: Machine._preempt
            if switch_us <= 0:
                heappush(ready, (-top.priority, top.act_seq, top.pid))
                m.now_us = now
                m._count = count
                m._n = n
                dirty.append(pu)  # no switch time: the general settle steps it at once
                return
            count += 1
            if trace:
                ext((R_STATE, now, name, pid, RUNNING, ACTIVE, "preempt", None))
            ran = now - pu.run_start
            pu.busy_us += ran
            proc.busy_us += ran
            proc.state = ACTIVE
            act = m._act + 1
            m._act = act
            proc.act_seq = act
            heappush(ready, (-proc.priority, act, pid))
        # Machine._dispatch
        proc = top
        pid = top.pid
        step = top.gen.send
        address = top.address
        top.state = RUNNING
        pu.running = top
        pu.run_start = now
        if top.receiving:
            top.receiving = False
            msg, src, data, buf = top.queue.popleft()
            top.current_buf = buf
            count += 2
            if trace:
                # fmt: off
                ext((R_STATE, now, name, pid, ACTIVE, RUNNING, "dispatch", None,
                     R_MSG_RECEIVE, now, name, msg, pid))
                # fmt: on
            top.resume = Message(src, data, msg)
        else:
            count += 1
            if trace:
                ext((R_STATE, now, name, pid, ACTIVE, RUNNING, "dispatch", None))
        end = now + top.remaining_us + switch_us
        top.remaining_us = 0
        n += 1
        svc = top.pending
        if svc is None:
            kind = _RESUME
        else:  # preempted while paying an SVC's cost: it takes effect at this end
            top.pending = None
            kind, sdst = classify(svc, name, pid)
        # -- run-ahead to the end of the switch, or schedule it
        if trace and len(m._buf) > flush_at:
            m.now_us = now
            m._count = count
            m._n = n
            m.flush()
            ext = m._ext
            horizon = until_us + 1
            if heap and heap[0][0] < horizon:
                horizon = heap[0][0]
        if (
            (end < horizon or (end <= until_us and heap[0][0] == end and heap[0][1] > n))
            and count < limit
            and m._stop_reason is None
        ):
            now = end
            continue
        m.now_us = now
        m._count = count
        m._n = n
        top.pending = svc
        top.pending_kind = (svc, kind, sdst)
        top.busy_end = end
        heappush(heap, (end, n, busy_done, (top, top.token)))
        return
