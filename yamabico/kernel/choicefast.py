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
and the one taken is cut out. Touch keys come from a table keyed by the action
itself (the name test of :func:`choice.touch_key` remains for anything else), and
each set of keys' :class:`Choice` is built once per run. The general
:func:`choice.choice_loop` stays as the reference (``Machine(fast=False)``);
``tests/kernel/test_choice_fast.py`` holds this loop to it.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from yamabico.kernel import fast, transport
from yamabico.kernel.burst import run_burst
from yamabico.kernel.choice import ORDER, Choice, Chooser, touch_key
from yamabico.kernel.settle import settle_fast

if TYPE_CHECKING:
    from yamabico.kernel.machine import Machine

Keyer = Callable[[tuple[Any, ...]], str]


def _busy_key(args: tuple[Any, ...]) -> str:
    return str(args[0].ctx.pu)


def _arrive_key(args: tuple[Any, ...]) -> str:
    return str(args[1].dst_pu)


def _rcs_key(args: tuple[Any, ...]) -> str:
    return str(args[1][0])


def _retry_key(args: tuple[Any, ...]) -> str:
    return str(args[1].name)


def touch_table(m: Machine) -> dict[Any, Keyer]:
    """The touch key of each kernel action, by the action itself (as ``touch_key``)."""
    return {
        m._busy_action: _busy_key,
        transport.arrive: _arrive_key,
        fast.arrive: _arrive_key,
        transport.rcs_send: _rcs_key,
        fast.rcs_send: _rcs_key,
        transport.retry_waiting: _retry_key,
    }


def key_of(table: dict[Any, Keyer], action: Any, args: tuple[Any, ...]) -> str:
    """``touch_key(action, args)``, by the table where it knows the action."""
    try:
        keyer = table.get(action)
    except TypeError:  # an unhashable callable of the world
        keyer = None
    return touch_key(action, args) if keyer is None else keyer(args)


def pick(
    heap: list[Any],
    first: Any,
    chooser: Chooser,
    t_us: int,
    table: dict[Any, Keyer],
    choices: dict[tuple[str, ...], Choice],
) -> Any:
    """The entry to carry out among ``first`` (just popped) and the others due at ``t_us``.

    As ``choice._pick``: the candidates are the first entry of each touch key, in
    insertion order; with more than one key the chooser picks. The others stay on
    the heap.
    """
    found: list[tuple[int, int]] = []  # (insertion number, heap index)
    size = len(heap)
    stack = [0]
    while stack:
        i = stack.pop()
        if i < size and heap[i][0] == t_us:
            found.append((heap[i][1], i))
            stack.append(2 * i + 1)
            stack.append(2 * i + 2)
    found.sort()
    first_key = key_of(table, first[2], first[3])
    keys = [first_key]
    heads = [-1]  # heap indices of the candidates (-1: ``first``)
    for _, i in found:
        entry = heap[i]
        key = key_of(table, entry[2], entry[3])
        if key not in keys:
            keys.append(key)
            heads.append(i)
    if len(keys) == 1:
        return first
    options = tuple(keys)
    choice = choices.get(options)
    if choice is None:
        choice = choices[options] = Choice(ORDER, "order " + "|".join(sorted(keys)), options)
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
    table = touch_table(m)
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
            entry = pick(heap, entry, chooser, now, table, choices)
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
