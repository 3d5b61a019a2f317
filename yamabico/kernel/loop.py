"""The fast event loop: ``Machine._loop`` with bursts of run-ahead.

Discussion: the plain loop (``Machine._loop`` with ``fast=False``) pops an action,
calls it and settles the dispatcher; the end of a busy period is the action
``Machine._busy_done``, which calls ``Machine._advance``: let the pending SVC take
effect, step the program to its next SVC, schedule the end of that SVC's cost.
Here the end of a busy period is handed to :func:`burst.run_burst` (compiled for a
machine without a chooser, ``kernel/specialize.py``), which does
that step and then goes on with the same PU for as long as nothing else could
come first (``kernel/burst.py``); every other action is called as in the plain
loop. The checks before each pop (a stop, ``max_events``, the duration) and the
flush after each action are the plain loop's.

A machine with a chooser runs this loop's twin, ``choicefast.choice_fast_loop``:
the same dispatch, a choice asked at each tie of the heap between PUs, and bursts
that run ahead only to a busy end before the heap's head (a tie is a choice).
"""

from __future__ import annotations

import heapq
from typing import TYPE_CHECKING, Final

from yamabico.kernel import transport
from yamabico.kernel.fast import arrive as fast_arrive
from yamabico.kernel.fast import rcs_send as fast_rcs_send
from yamabico.kernel.settle import settle_fast
from yamabico.kernel.specialize import run_burst_plain, run_burst_quiet

if TYPE_CHECKING:
    from yamabico.kernel.machine import Machine

#: Fields in the record buffer before it is handed to the sink (~3,000 events).
FLUSH_FIELDS: Final = 1 << 14


def fast_loop(m: Machine, until_us: int, limit: int) -> str:
    """Run ``m`` until the duration, a stop, ``limit`` events or idleness; the reason."""
    heap = m._heap
    pop = heapq.heappop
    busy_done = m._busy_action
    dirty = m._dirty
    trace = m._trace
    flush_at = m._flush_at
    rcs_send = transport.rcs_send
    arrive = transport.arrive
    burst = run_burst_plain if trace else run_burst_quiet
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
        if action is busy_done:
            proc, token = args
            if token == proc.token and not proc.faulted:
                proc.busy_end = None
                burst(m, proc, now, until_us, limit)
        elif action is rcs_send:
            fast_rcs_send(*args)
        elif action is arrive:
            fast_arrive(*args)
        else:
            action(*args)
        if dirty:
            settle_fast(m)
        if trace and len(m._buf) > flush_at:
            m.flush()
