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

Everything the common case touches is a local variable of one function: the clock,
the event count, the insertion counter, the PU's costs, pool, ready list and
processes, the record buffer's ``extend``, the running process, its pid and its
generator's ``send``. That is why :func:`run_burst` is one long function, against
the rule of small units: every call or attribute load taken out of it is paid at
every SVC of every run (docs/kernel.md has the measurements). The common SVCs are
carried out here, with the same records in the same order as their general handlers
(``calls.py``, ``transport.py``) and the same steps as the dispatcher's methods
(``kernel/dispatch.py``): ``Compute``; ``Wait`` (a message queued, or into the wait
state); ``Send`` of bytes with room in the pool, to another process of the same PU
or across a link to another PU; ``Alarm``. Anything else (a bad argument, a full
pool, a device, a buffer that something waits for) goes to the machine's handler
table and the general settle, and the burst goes on afterwards if run-ahead still
allows. What each SVC is for the burst is decided once, when it is yielded
(``kernel/kinds.py``).

Each insertion number is taken when the plain loop would take it, so whatever is
scheduled later keeps its place, and ``now_us`` is the same at every step.
``busy_end`` is set only when something could read it (a settle that may preempt,
or the push). ``tests/kernel/test_fast_path.py`` holds all of it to the general path.
"""

from __future__ import annotations

from heapq import heappop, heappush
from typing import TYPE_CHECKING, Any, Final

from yamabico.kernel import calls, transport
from yamabico.kernel.choice import wire_us
from yamabico.kernel.kinds import OTHER, REMOTE, RESUME, classify, constants
from yamabico.kernel.link import InFlight
from yamabico.kernel.pool import BUF_HEADER_BYTES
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
    from yamabico.kernel.choice import Chooser
    from yamabico.kernel.machine import Machine
    from yamabico.kernel.process import Process


_BLOCKED: Final = calls.BLOCKED
_MAX_LEN: Final = calls.MAX_LEN
_HEAD: Final = BUF_HEADER_BYTES


def run_burst(
    m: Machine, proc: Process, now: int, until_us: int, limit: int, chooser: Chooser | None = None
) -> None:
    """Carry out the end of ``proc``'s busy period at ``now``, then run ahead.

    With a ``chooser`` (exploration, ``kernel/choicefast.py``) it runs ahead only to
    a busy end strictly before the heap's head (a tie is a choice point, asked by the
    loop), and a remote ``Send`` asks the chooser for the wire time.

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
            elif kind is RESUME:
                value = proc.resume
                proc.resume = None
            elif (
                kind is REMOTE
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
                    if chooser is None:
                        arrival = now + direction.latency_us(len(item.data))
                    else:  # a range or a stall is a choice: as transport.start_tx asks it
                        m.now_us = now
                        m._count = count
                        m._n = n
                        arrival = now + wire_us(m, direction, len(item.data))
                        ext = m._ext  # the chooser may have flushed
                        horizon = until_us + 1  # and the sink scheduled something
                        if heap and heap[0][0] < horizon:
                            horizon = heap[0][0]
                    n += 1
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
                    kind = OTHER
            elif kind is Send and type(svc.data) is bytes:
                size = len(svc.data)
                sdst = svc.dst
                if size <= _MAX_LEN:
                    cost = send_cost[size]
                    if type(sdst) is int:
                        if sdst == pid:
                            kind = OTHER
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
                                    kind = REMOTE
                                elif sdst[1] != pid:
                                    sdst = sdst[1]  # (this PU, pid)
                                else:
                                    kind = OTHER
                            else:
                                kind = OTHER
                        elif local < 0:
                            kind = REMOTE
                        elif local != pid:
                            sdst = local  # the sender of a message received, answered
                        else:
                            kind = OTHER
                else:
                    cost = send_cost[_MAX_LEN]
                    kind = OTHER
            elif kind is Alarm:
                cost = alarm_us
                us = svc.us
                data = svc.data
                if not (
                    type(us) is int and us >= 0 and type(data) is bytes and len(data) <= _MAX_LEN
                ):
                    kind = OTHER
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
                kind = OTHER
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
                (
                    end < horizon
                    or (
                        chooser is None and end <= until_us and heap[0][0] == end and heap[0][1] > n
                    )
                )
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
            kind = RESUME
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
            (
                end < horizon
                or (chooser is None and end <= until_us and heap[0][0] == end and heap[0][1] > n)
            )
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
