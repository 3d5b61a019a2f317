"""The fast event loop: ``Machine._loop`` with the step of a process inlined and run-ahead.

Discussion: the plain loop (``Machine._loop`` with ``fast=False``) pops an action,
calls it and settles the dispatcher; the end of a busy period is the action
``Machine._busy_done``, which calls ``Machine._advance``: let the pending SVC take
effect, step the program to its next SVC, schedule the end of that SVC's cost.
Here that step is written out in the loop itself (the same statements as
``_advance``, one Python call fewer per SVC; a ``Compute``'s effect too), and it is
followed by *run-ahead*:
when the process's next busy period would be the very next action of the heap
anyway (nothing due before its end, nothing due at the same instant with an
earlier insertion number), the loop makes the checks it makes before every pop
(a stop, ``max_events``, the duration), settles the dispatcher and goes on with
that process at once, without pushing the busy end and popping it again. The
insertion number is taken when the plain loop would take it, so whatever is
scheduled later keeps its place; ``busy_end`` is set only when something could read
it (a settle that may preempt, or the push). A process busy for a long stretch of SVCs that
nothing can interrupt runs through it in one pass of this inner loop.

A chooser (a choice at each tie of the heap between actions due at the same
instant) would be asked where the heap's head is compared with the end of the
busy period: run-ahead happens only when there is no tie, so no choice is lost.
"""

from __future__ import annotations

import heapq
from typing import TYPE_CHECKING, Any, Final

from yamabico.kernel import calls
from yamabico.kernel.svc import Compute, Message, Send, Wait
from yamabico.trace.events import ACTIVE, OK, RUNNING
from yamabico.trace.records import R_COMPUTE, R_MSG_RECEIVE, R_STATE

if TYPE_CHECKING:
    from yamabico.kernel.machine import Machine

#: Fields in the record buffer before it is handed to the sink (~3,000 events).
FLUSH_FIELDS: Final = 1 << 14

_BLOCKED: Final = calls.BLOCKED


def fast_loop(m: Machine, until_us: int, limit: int) -> str:
    """Run ``m`` until the duration, a stop, ``limit`` events or idleness; the reason."""
    heap = m._heap
    pop = heapq.heappop
    push = heapq.heappush
    busy_done = m._busy_action
    handlers = m._handlers
    dirty = m._dirty
    trace = m._trace
    flush_at = m._flush_at
    while True:
        if m._stop_reason is not None:
            return m._stop_reason
        if m._count >= limit:
            return "max_events"
        if not heap:
            return "idle"
        if heap[0][0] > until_us:
            m.now_us = until_us
            return "duration"
        now, _, action, args = pop(heap)
        m.now_us = now
        if action is not busy_done:
            action(*args)
        else:
            proc, token = args
            if token == proc.token and not proc.faulted:
                proc.busy_end = None
                pu = proc.unit
                while True:  # one SVC a turn, for as long as run-ahead allows
                    # -- Machine._advance, written out
                    svc = proc.pending
                    value: Any
                    if svc is None:
                        value = proc.resume
                        proc.resume = None
                    elif type(svc) is Compute and type(svc.us) is int and svc.us >= 0:
                        proc.pending = None  # fast.compute, written out
                        m._count += 1
                        if trace:
                            m._ext((R_COMPUTE, now, pu.name, proc.pid, svc.us, OK))
                        value = OK
                    else:
                        proc.pending = None
                        result = handlers[type(svc)](m, proc, pu, svc)
                        if result is _BLOCKED or proc.faulted:
                            break
                        if dirty and pu.ready:
                            top = pu.top_ready()
                            if top is not None and top.priority > proc.priority:
                                proc.resume = result
                                break  # it woke a higher-priority process: preempted now
                        value = result
                    try:
                        nxt: Any = proc.gen.send(value)
                    except StopIteration:
                        m.fault(proc, pu, "program returned: an RCS process never ends, it waits")
                        break
                    except Exception as exc:  # a process's crash is data, not a kernel bug
                        m.fault(proc, pu, f"{type(exc).__name__}: {exc}")
                        break
                    kind = type(nxt)
                    costs = pu.costs
                    if kind is Wait:
                        cost = costs.wait_us
                    elif kind is Compute and type(nxt.us) is int:
                        us: int = nxt.us
                        cost = costs.compute_us + (us if us > 0 else 0)
                    elif kind is Send and type(nxt.data) is bytes:
                        size = len(nxt.data)
                        cost = costs.send_us + costs.send_per_byte_us * (
                            size if size < 255 else 255
                        )
                    else:
                        general = calls.cost(costs, nxt)
                        if general is None:
                            what = f"{nxt!r} ({type(nxt).__name__})"
                            m.fault(proc, pu, f"yielded {what}, which is not an SVC")
                            break
                        cost = general
                    proc.pending = nxt
                    end = now + cost
                    n = m._n + 1
                    m._n = n
                    # -- run-ahead, or schedule the end as the plain loop does
                    token = proc.token
                    if dirty:
                        proc.busy_end = end
                        settle_fast(m)
                        if token != proc.token:
                            push(heap, (end, n, busy_done, (proc, token)))
                            break
                        proc.busy_end = None
                    if trace and len(m._buf) > flush_at:
                        m.flush()  # as the plain loop does after each action
                    if (
                        end <= until_us
                        and m._stop_reason is None
                        and m._count < limit
                        and (not heap or heap[0][0] > end or (heap[0][0] == end and heap[0][1] > n))
                    ):
                        now = end
                        m.now_us = end
                        continue
                    proc.busy_end = end
                    push(heap, (end, n, busy_done, (proc, token)))
                    break
        if dirty:
            settle_fast(m)
        if trace and len(m._buf) > flush_at:
            m.flush()


def settle_fast(m: Machine) -> None:
    """``Machine._settle`` with ``_reschedule``, ``top_ready`` and ``_dispatch`` inlined.

    The same steps in the same order as the general methods (the differential
    test holds them to it); a preemption still goes through ``_preempt``.
    """
    dirty = m._dirty
    heap = m._heap
    pop = heapq.heappop
    while dirty:
        pu = dirty.pop(0)
        ready = pu.ready
        procs = pu.procs
        while ready:
            _, act, pid = ready[0]
            top = procs[pid]
            if top.state != ACTIVE or top.act_seq != act or top.faulted:
                pop(ready)  # a stale entry (lazy deletion)
                continue
            running = pu.running
            if running is not None:
                if top.priority <= running.priority:
                    break  # no time slicing: equal or lower never preempts
                # _preempt, written out
                now = m.now_us
                if running.busy_end is not None:
                    running.remaining_us = running.busy_end - now
                    running.busy_end = None
                    running.token += 1  # its scheduled busy end is now stale
                m._count += 1
                if m._trace:
                    m._ext((R_STATE, now, pu.name, running.pid, RUNNING, ACTIVE, "preempt", None))
                ran = now - pu.run_start
                pu.busy_us += ran
                running.busy_us += ran
                pu.running = None
                running.state = ACTIVE
                dirty.append(pu)
                m._act += 1
                running.act_seq = m._act
                heapq.heappush(ready, (-running.priority, m._act, running.pid))
            pop(ready)
            now = m.now_us
            name = pu.name
            top.state = RUNNING
            pu.running = top
            pu.run_start = now
            if top.receiving:
                top.receiving = False
                msg, src, data, buf = top.queue.popleft()
                top.current_buf = buf
                m._count += 2
                if m._trace:
                    # fmt: off
                    m._ext((R_STATE, now, name, pid, ACTIVE, RUNNING, "dispatch", None,
                               R_MSG_RECEIVE, now, name, msg, pid))
                    # fmt: on
                top.resume = Message(src, data, msg)
            else:
                m._count += 1
                if m._trace:
                    m._ext((R_STATE, now, name, pid, ACTIVE, RUNNING, "dispatch", None))
            owed = top.remaining_us + pu.costs.switch_us
            top.remaining_us = 0
            if owed > 0:
                end = now + owed
                top.busy_end = end
                m._n += 1
                heapq.heappush(heap, (end, m._n, m._busy_action, (top, top.token)))
            elif m._advance(top, pu) >= 0:
                m._push_busy(top)
