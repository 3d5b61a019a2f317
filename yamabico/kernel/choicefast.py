"""The fast loop with a chooser: run-ahead and bursts wherever no choice is possible.

Discussion: a machine with a chooser must ask it at every tie of the heap between
actions due at the same instant that touch different PUs, and at every declared
latency range or stall of a link (:mod:`yamabico.kernel.choice`). Everywhere
else it does what the machine without a chooser does, so it can take the same
fast path (``kernel/loop.py``): the end of a busy period goes to a burst
(``kernel/burst.py``), RCS's messages and link arrivals to their fast twins. Two
things differ from :func:`yamabico.kernel.loop.fast_loop`:

- *ties*: after the head is popped, an entry due at the same instant makes a
  choice point, asked by :func:`pick` exactly as :func:`choice._pick` asks it (the
  same :class:`Choice`, the same options in the same order, the same entry taken
  for each option). A burst is told that a chooser is present and then runs ahead
  only to a busy end *before* the heap's head, never to one that ties with it: a
  tie goes back through the loop and so through :func:`pick`.
- *links*: a burst's remote ``Send`` asks :func:`choice.wire_us` for the wire
  time, as ``transport.start_tx`` does, with the clock, the event count and the
  insertion counter written back first (an explorer's chooser reads the count,
  flushes the sink, may stop the run).

:func:`pick` finds the tied entries without popping them: the entries due at the
heap's least instant form a subtree at its root, so a walk from the root over
children due at the same instant finds them all. When the default (the first in
insertion order) is taken, the heap is left as it is; otherwise the head goes back
and the one taken is cut out. The touch keys of the kernel's own actions are found
by the action's identity (the name test of :func:`choice.touch_key` remains for
anything else), and each set of keys' :class:`Choice` is built once per run. The general
:func:`choice.choice_loop` stays as the reference (``Machine(fast=False)``);
``tests/kernel/test_choice_fast.py`` holds this loop to it.
"""

from __future__ import annotations

import heapq
from typing import TYPE_CHECKING, Any

from yamabico.kernel import fast, transport
from yamabico.kernel.burst import run_burst
from yamabico.kernel.choice import ORDER, Choice, Chooser, touch_key
from yamabico.kernel.settle import settle_fast

if TYPE_CHECKING:
    from yamabico.kernel.machine import Machine


def pick(
    heap: list[Any],
    first: Any,
    chooser: Chooser,
    t_us: int,
    busy_done: Any,
    choices: dict[tuple[str, ...], Choice],
) -> Any:
    """The entry to carry out among ``first`` (just popped) and the others due at ``t_us``.

    As ``choice._pick``: the candidates are the first entry of each touch key, in
    insertion order; with more than one key the chooser picks. The others stay on
    the heap.
    """
    size = len(heap)
    if (size < 2 or heap[1][0] != t_us) and (size < 3 or heap[2][0] != t_us):
        # the common case: one other entry is due, the head (busy ends written out)
        key = str(first[3][0].ctx.pu) if first[2] is busy_done else _touch(first, busy_done)
        head = heap[0]
        other = str(head[3][0].ctx.pu) if head[2] is busy_done else _touch(head, busy_done)
        if key == other:
            return first
        options = (key, other)
        choice = choices.get(options)
        if choice is None:
            choice = choices[options] = Choice(ORDER, "order " + "|".join(sorted(options)), options)
        if (0, 1)[chooser.choose(choice)] == 0:  # (indexed as choice._pick indexes)
            return first
        return heapq.heapreplace(heap, first)
    # the entries due at the least instant are a subtree at the root
    found = [(heap[0][1], 0)]  # (insertion number, heap index)
    stack = [0]
    while stack:
        i = 2 * stack.pop() + 1
        if i < size and heap[i][0] == t_us:
            found.append((heap[i][1], i))
            stack.append(i)
        i += 1
        if i < size and heap[i][0] == t_us:
            found.append((heap[i][1], i))
            stack.append(i)
    found.sort()
    keys = [_touch(first, busy_done)]
    heads = [-1]  # heap indices of the candidates (-1: ``first``)
    for _, i in found:
        key = _touch(heap[i], busy_done)
        if key not in keys:
            keys.append(key)
            heads.append(i)
    if len(keys) == 1:
        return first
    many = tuple(keys)
    choice = choices.get(many)
    if choice is None:
        choice = choices[many] = Choice(ORDER, "order " + "|".join(sorted(keys)), many)
    at = heads[chooser.choose(choice)]
    if at < 0:
        return first
    taken = heap[at]
    last = heap.pop()
    if at < len(heap):
        heap[at] = last
        heapq.heapify(heap)
    heapq.heappush(heap, first)
    return taken


def _touch(entry: Any, busy_done: Any) -> str:
    """``touch_key`` of a heap entry, by identity for the kernel's own actions."""
    action = entry[2]
    if action is busy_done:
        return str(entry[3][0].ctx.pu)
    if action is arrive or action is fast_arrive:
        return str(entry[3][1].dst_pu)
    if action is rcs_send or action is fast_rcs_send:
        return str(entry[3][1][0])
    return touch_key(action, entry[3])


arrive = transport.arrive
fast_arrive = fast.arrive
rcs_send = transport.rcs_send
fast_rcs_send = fast.rcs_send


def choice_fast_loop(m: Machine, until_us: int, limit: int, chooser: Chooser) -> str:
    """``fast_loop`` asking ``chooser`` at every tie between PUs (and bursts told so)."""
    heap = m._heap
    pop = heapq.heappop
    busy_done = m._busy_action
    dirty = m._dirty
    trace = m._trace
    flush_at = m._flush_at
    rcs_send = transport.rcs_send
    arrive = transport.arrive
    fast_rcs_send = fast.rcs_send
    fast_arrive = fast.arrive
    choices: dict[tuple[str, ...], Choice] = {}
    while True:
        if m._stop_reason is not None:
            return m._stop_reason
        if m._count >= limit:
            return "max_events"
        if not heap:
            return "idle"
        now = heap[0][0]
        if now > until_us:
            m.now_us = until_us
            return "duration"
        entry = pop(heap)
        if heap and heap[0][0] == now:
            entry = pick(heap, entry, chooser, now, busy_done, choices)
        _, _, action, args = entry
        m.now_us = now
        if action is busy_done:
            proc, token = args
            if token == proc.token and not proc.faulted:
                proc.busy_end = None
                run_burst(m, proc, now, until_us, limit, chooser)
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
