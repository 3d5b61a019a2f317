"""The dispatcher's settle, written out for the fast path.

Discussion: after each action the machine *settles*: every PU marked dirty is
re-dispatched, in the order it was marked (``Machine._settle``). The general
methods do it in several calls per PU (``_reschedule``, ``top_ready``,
``_dispatch``, ``_preempt``); :func:`settle_fast` does the same steps in the same
order in one function. The differential test (``tests/kernel/test_fast_path.py``)
holds it to the general methods.
"""

from __future__ import annotations

import heapq
from typing import TYPE_CHECKING

from yamabico.kernel.svc import Message
from yamabico.trace.events import ACTIVE, RUNNING
from yamabico.trace.records import R_MSG_RECEIVE, R_STATE

if TYPE_CHECKING:
    from yamabico.kernel.machine import Machine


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
