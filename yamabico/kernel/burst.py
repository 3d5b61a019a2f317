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
table, and the burst goes on afterwards if run-ahead still allows.

One ``if`` chain per SVC: when the program yields an SVC, its branch of the chain
decides what the SVC is (its arguments' types: what the machine's state decides is
checked when it takes effect), pays its cost, asks whether run-ahead may go on to
its end, and carries out its effect there. ``entering`` says that the cost is paid
already: the SVC pending when the burst began, or one carried on after a held
run-ahead. The run-ahead test is ``end < horizon and count < budget``: ``horizon``
is the head of the heap (or just after the duration), lowered below every instant
when code outside the burst (a handler, the sink, a chooser) stopped the run or
marked a PU; ``budget`` is ``max_events``, lowered so that the record buffer cannot
outgrow its flush size before the test fails, and to at most ``_LOOK`` events on, so
that a stop asked from outside the run's code (a signal's handler) is seen within
them. A failed test goes to the *held* step after the chain, which does what the
plain loop would: settle, flush, let a tie won on the insertion number go on, or
push the end on the heap. With a chooser, a program step is outside code too (a
fault choice is asked from a program wrapper, ``sim/faults.py``): the clock and the
count are written back before it, and a flush or a stop in it parks the next end.
The machines without a chooser run this function compiled without the ``trace`` and
``chooser`` tests they never pass (``kernel/specialize.py``).

Each insertion number is taken when the plain loop would take it, so whatever is
scheduled later keeps its place, and ``now_us`` is the same at every step.
``busy_end`` is set only when something could read it (the push).
``tests/kernel/test_fast_path.py`` holds all of it to the general path.
"""

from __future__ import annotations

from heapq import heappop, heappush
from typing import TYPE_CHECKING, Any, Final

from yamabico.kernel import calls, transport
from yamabico.kernel.choice import wire_us
from yamabico.kernel.fixed import constants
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
    WIDTH,
)

if TYPE_CHECKING:
    from yamabico.kernel.choice import Chooser
    from yamabico.kernel.machine import Machine
    from yamabico.kernel.process import Process


_BLOCKED: Final = calls.BLOCKED
_MAX_LEN: Final = calls.MAX_LEN
_HEAD: Final = BUF_HEADER_BYTES
#: The most fields one event's record takes: the budget's bound on the buffer.
_WIDEST: Final = max(WIDTH)


#: Events a burst runs ahead before it looks at the machine again: a stop from outside
#: the run's own code (a signal's handler: ``interrupt_guard``) is seen within them.
_LOOK: Final = 2048


def budget_of(m: Machine, count: int, limit: int) -> int:
    """The event count at which run-ahead must next look at the machine.

    The least of ``limit`` (``max_events``), ``_LOOK`` events on and, with tracing
    on, the count before which the record buffer cannot exceed its flush size (each
    event adds at most ``_WIDEST`` fields).
    """
    room = count + _LOOK
    if m._trace:
        room = count + (m._flush_at - len(m._buf)) // _WIDEST + 1
    return room if room < limit else limit


def _crash(m: Machine, proc: Process, exc: Exception) -> None:
    """Fault ``proc``, whose program returned or raised ``exc`` when stepped."""
    if isinstance(exc, StopIteration):
        m.fault(proc, proc.unit, "program returned: an RCS process never ends, it waits")
    else:  # a process's crash is data, not a kernel bug
        m.fault(proc, proc.unit, f"{type(exc).__name__}: {exc}")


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
        backlog,
        blocked_links,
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
    # budget_of, written out
    budget = count + (flush_at - len(m._buf)) // _WIDEST + 1 if trace else count + _LOOK
    if budget > limit:
        budget = limit
    pid, step, address = proc.hot
    svc: Any = proc.pending
    proc.pending = None
    entering = True  # `svc`'s cost is paid: its effect is due at `now`
    other = False  # `svc` goes to the general handler
    value: Any  # what the program is sent at its next step
    hold = False  # run-ahead stopped before the end of `svc`'s cost (or a switch)
    while True:  # one process after another, for as long as run-ahead allows
        while True:  # one SVC after another of `proc`: its branch, then the next step
            kind = type(svc)
            if kind is Compute:
                us = svc.us
                if type(us) is int and us >= 0:
                    if entering:
                        entering = False
                    else:
                        end = now + compute_us + us
                        n += 1
                        if not (end < horizon and count < budget):
                            hold = True
                            break
                        now = end
                    count += 1  # calls._compute
                    if trace:
                        ext((R_COMPUTE, now, name, pid, us, OK))
                    value = OK
                else:
                    other = True
            elif kind is Wait:
                if entering:
                    entering = False
                else:
                    end = now + wait_us
                    n += 1
                    if not (end < horizon and count < budget):
                        hold = True
                        break
                    now = end
                if backlog or blocked_links:
                    # a buffer freed while something waits for one goes the general way
                    other = entering = True
                else:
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
                        top = None
                        break  # the dispatcher picks the next process
            elif (
                kind is Send and type(data := svc.data) is bytes and (size := len(data)) <= _MAX_LEN
            ):
                # Where it goes: a local pid (`local`), another PU's (pu, pid), or the
                # general handler's to judge (to itself, a malformed address).
                sdst = svc.dst
                local = True
                mine = addresses.get(id(sdst))  # a process's own address object?
                if mine is None:  # some other object: look at it
                    if type(sdst) is int:
                        other = sdst == pid
                    elif (
                        type(sdst) is tuple
                        and len(sdst) == 2
                        and type(sdst[0]) is str
                        and type(sdst[1]) is int
                    ):
                        if sdst[0] != name:
                            local = False
                        elif sdst[1] != pid:
                            sdst = sdst[1]  # (this PU, pid)
                        else:
                            other = True
                    else:
                        other = True
                elif mine < 0:
                    local = False
                elif mine != pid:
                    sdst = mine  # the sender of a message received, answered
                else:
                    other = True
                if not other:
                    if entering:
                        entering = False
                    else:
                        end = now + send_cost[size]
                        n += 1
                        if not (end < horizon and count < budget):
                            hold = True
                            break
                        now = end
                    if local:
                        if (target := procs.get(sdst)) is not None and (
                            used := pool.used + size + _HEAD
                        ) <= capacity:
                            # calls._send and transport.send_local
                            msg = m._next_msg
                            m._next_msg = msg + 1
                            buf = m._next_buf
                            m._next_buf = buf + 1
                            pool.used = used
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
                                    # The dispatcher would preempt the sender for it at once:
                                    # every other active process has at most the sender's
                                    # priority (the last settle saw to it), so it is the top
                                    # of the ready list, which it would enter and leave
                                    # again: it is dispatched directly.
                                    proc.resume = OK  # the sender's step, when it runs again
                                    top = target
                                    break
                                heappush(ready, (-target.priority, act, sdst))
                                value = OK  # equal or lower never preempts: nothing to settle
                        else:
                            other = entering = True  # no such pid, or the pool is full
                    elif (
                        (direction := links.get(sdst[0])) is not None
                        and sdst[1] in pus[sdst[0]].procs
                        and (used := pool.used + size + _HEAD) <= capacity
                    ):  # calls._send, transport.send_remote and start_tx
                        msg = m._next_msg
                        m._next_msg = msg + 1
                        buf = m._next_buf
                        m._next_buf = buf + 1
                        pool.used = used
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
                                ext(
                                    (
                                        R_LINK_TX,
                                        now,
                                        name,
                                        item.msg,
                                        direction.name,
                                        direction.dst_pu,
                                    )
                                )
                            if chooser is None:
                                arrival = now + direction.latency_us(len(item.data))
                            else:  # a range or a stall is a choice: as transport.start_tx asks
                                m.now_us = now
                                m._count = count
                                m._n = n
                                arrival = now + wire_us(m, direction, len(item.data))
                                ext = m._ext  # the chooser may have flushed
                                horizon = until_us + 1  # and the sink scheduled something
                                if heap and heap[0][0] < horizon:
                                    horizon = heap[0][0]
                                if m._stop_reason is not None:
                                    horizon = -1
                                budget = budget_of(m, count, limit)
                            n += 1
                            heappush(heap, (arrival, n, transport.arrive, (m, direction)))
                            if arrival < horizon:
                                horizon = arrival
                        value = OK
                    else:
                        other = entering = True  # no link, no such pid there, or no room
            elif (
                kind is Alarm
                and type(us := svc.us) is int
                and us >= 0
                and type(data := svc.data) is bytes
                and len(data) <= _MAX_LEN
            ):
                if entering:
                    entering = False
                else:
                    end = now + alarm_us
                    n += 1
                    if not (end < horizon and count < budget):
                        hold = True
                        break
                    now = end
                count += 1  # calls._alarm
                if trace:
                    ext((R_ALARM, now, name, pid, us, len(data), OK))
                n += 1
                heappush(heap, (now + us, n, transport.rcs_send, (m, address, data)))
                if now + us < horizon:
                    horizon = now + us
                value = OK
            elif svc is None:  # dispatched with a value waiting: only when entering
                entering = False
                value = proc.resume
                proc.resume = None
            else:
                other = True
            if other:  # the general handler, and its cost first unless it is paid
                other = False
                if entering:
                    entering = False
                else:
                    cost = calls.cost(pu.costs, svc)
                    if cost is None:
                        m.now_us = now
                        m._count = count
                        m._n = n
                        what = f"{svc!r} ({type(svc).__name__})"
                        m.fault(proc, pu, f"yielded {what}, which is not an SVC")
                        return
                    end = now + cost
                    n += 1
                    if not (end < horizon and count < budget):
                        hold = True
                        break
                    now = end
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
                if dirty or m._stop_reason is not None:
                    horizon = -1  # the held step settles, or stops
                budget = budget_of(m, count, limit)
                if value is _BLOCKED or proc.faulted:
                    return  # off the processor: the caller settles
                if dirty and ready:  # only an activation can put a higher one there
                    high = pu.top_ready()
                    if high is not None and high.priority > proc.priority:
                        proc.resume = value
                        return  # it woke a higher priority: the caller's settle preempts
            # -- step the program to its next SVC
            if chooser is not None:  # a program wrapper may ask a fault choice: it reads m
                m.now_us = now
                m._count = count
                m._n = n
            try:
                svc = step(value)
            except Exception as exc:
                m.now_us = now
                m._count = count
                m._n = n
                _crash(m, proc, exc)
                return
            if chooser is not None and (m._ext is not ext or m._stop_reason is not None):
                ext = m._ext  # the chooser flushed, or stopped the run:
                horizon = -1  # the held step parks the end, the loop looks again
        if not hold:
            # -- the dispatcher, for this PU: the only one that changed (_reschedule)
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
            pid, step, address = top.hot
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
                value = Message(src, data, msg)
            else:
                count += 1
                if trace:
                    ext((R_STATE, now, name, pid, ACTIVE, RUNNING, "dispatch", None))
                value = top.resume
            end = now + top.remaining_us + switch_us
            top.remaining_us = 0
            n += 1
            svc = top.pending
            if end < horizon and count < budget:  # run-ahead to the end of the switch
                now = end
                if svc is None:
                    top.resume = None
                    if chooser is not None:  # as at the chain's step
                        m.now_us = now
                        m._count = count
                        m._n = n
                    try:
                        svc = step(value)
                    except Exception as exc:
                        m.now_us = now
                        m._count = count
                        m._n = n
                        _crash(m, proc, exc)
                        return
                    if chooser is not None and (m._ext is not ext or m._stop_reason is not None):
                        ext = m._ext
                        horizon = -1
                else:  # preempted while paying an SVC's cost: it takes effect now
                    top.pending = None
                    entering = True
                continue
            if svc is None:
                top.resume = value
            else:
                top.pending = None
        # -- held: what the plain loop would do before the busy end at `end`
        if dirty:  # a general handler marked a PU: push and settle as the plain loop does
            m.now_us = now
            m._count = count
            m._n = n
            proc.pending = svc
            proc.busy_end = end
            heappush(heap, (end, n, busy_done, (proc, proc.token)))
            settle_fast(m)
            return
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
                or (chooser is None and end <= until_us and heap[0][0] == end and heap[0][1] > n)
            )
            and count < limit
            and m._stop_reason is None
        ):
            now = end
            entering = True
            hold = False
            budget = budget_of(m, count, limit)
            continue
        m.now_us = now
        m._count = count
        m._n = n
        proc.pending = svc
        proc.busy_end = end
        heappush(heap, (end, n, busy_done, (proc, proc.token)))
        return
