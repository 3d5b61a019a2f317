"""The fast event loop: ``Machine._loop`` with the step of a process inlined and run-ahead.

Discussion: the plain loop (``Machine._loop`` with ``fast=False``) pops an action,
calls it and settles the dispatcher; the end of a busy period is the action
``Machine._busy_done``, which calls ``Machine._advance``: let the pending SVC take
effect, step the program to its next SVC, schedule the end of that SVC's cost.
Here that step is written out in the loop itself (the same statements as
``_advance``, one Python call fewer per SVC), and it is followed by *run-ahead*:
when the process's next busy period would be the very next action of the heap
anyway (nothing due before its end, nothing due at the same instant with an
earlier insertion number), the loop makes the checks it makes before every pop
(a stop, ``max_events``, the duration), settles the dispatcher and goes on with
that process at once, without pushing the busy end and popping it again. The
insertion number is taken when the plain loop would take it, so whatever is
scheduled later keeps its place. A process busy for a long stretch of SVCs that
nothing can interrupt runs through it in one pass of this inner loop.

A chooser (a choice at each tie of the heap between actions due at the same
instant) would be asked where the heap's head is compared with the end of the
busy period: run-ahead happens only when there is no tie, so no choice is lost.
"""

from __future__ import annotations

import heapq
from typing import TYPE_CHECKING, Any, Final

from yamabico.kernel import calls
from yamabico.kernel.svc import Compute, Send, Wait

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
    settle = m._settle_fast
    trace = m._trace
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
                    if svc is not None:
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
                    else:
                        value = proc.resume
                        proc.resume = None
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
                    proc.busy_end = end
                    n = m._n + 1
                    m._n = n
                    # -- run-ahead, or schedule the end as the plain loop does
                    token = proc.token
                    if dirty:
                        settle()
                    if (
                        token == proc.token
                        and end <= until_us
                        and m._stop_reason is None
                        and m._count < limit
                        and (not heap or heap[0][0] > end or (heap[0][0] == end and heap[0][1] > n))
                    ):
                        now = end
                        m.now_us = end
                        proc.busy_end = None
                        if trace and len(m._buf) > FLUSH_FIELDS:
                            m.flush()
                        continue
                    push(heap, (end, n, busy_done, (proc, token)))
                    break
        if dirty:
            settle()
        if trace and len(m._buf) > FLUSH_FIELDS:
            m.flush()
