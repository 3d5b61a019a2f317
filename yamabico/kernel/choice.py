"""The chooser seam: where the model leaves a choice, the kernel asks.

Discussion: a recorded run shows one schedule. Where the paper leaves the order or
the timing open, a machine with a *chooser* asks it instead of deciding:

- *order*: actions due at the same virtual instant that touch different PUs (or the
  world and a PU). Each PU is one processor, so its own actions keep their insertion
  order; between PUs, "communication between pu's" happens over serial lines whose
  relative timing the paper does not fix.
- *latency*: a link's wire time when the scenario declares a range.
- *delay* and *fault*: asked by the simulator's devices and fault injection through
  :func:`choose` (the kernel itself never injects a fault).

Option 0 of every choice is today's choice, so a machine without a chooser, or with
:class:`DefaultChooser`, gives the same events byte for byte. The default machine
never enters :func:`choice_loop`: the seam costs nothing on the usual path. A machine
with a chooser runs the fast path where no choice is possible
(``kernel/choicefast.py``); :func:`choice_loop` is the general loop it is held to
(``Machine(fast=False)``).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from yamabico.kernel.link import Direction
    from yamabico.kernel.machine import Machine

ORDER = "order"
LATENCY = "latency"
DELAY = "delay"
FAULT = "fault"

#: The touch key of actions that are not a PU's: the world's updates and devices.
WORLD = "world"


@dataclass(frozen=True, slots=True)
class Choice:
    """One choice point: what is chosen, and its options (option 0 is the default).

    ``label`` names the point stably across runs (for reports of which points were
    taken); ``options`` name the options (for ``order``: the touch key of each
    candidate, a PU name or ``world``); ``values`` are what a latency or delay
    option means [us]; ``prob`` is a fault's declared probability (random runs).
    """

    kind: str
    label: str
    options: tuple[str, ...]
    values: tuple[int, ...] = ()
    prob: float = 0.0


class Chooser(Protocol):
    """Anything that picks an option of a choice point (an index into its options)."""

    def choose(self, choice: Choice) -> int:
        """The index of the option taken (0: today's choice)."""


class DefaultChooser:
    """Today's choices: insertion order, the lower bound of a range, no fault."""

    __slots__ = ()

    def choose(self, choice: Choice) -> int:
        """Always option 0."""
        return 0


class ScheduleChooser:
    """Replays a schedule: ``(position, option)`` at each listed point, else option 0."""

    __slots__ = ("at", "position")

    def __init__(self, deviations: tuple[tuple[int, int], ...]) -> None:
        self.at = dict(deviations)
        self.position = 0

    def choose(self, choice: Choice) -> int:
        """The recorded option of this point (0 where the schedule took the default)."""
        pick = self.at.get(self.position, 0)
        self.position += 1
        return pick if pick < len(choice.options) else 0


def choose(m: Machine, choice: Choice) -> int:
    """Ask ``m``'s chooser (option 0 when it has none): for devices and faults."""
    chooser = m.chooser
    return 0 if chooser is None else chooser.choose(choice)


def span_values(lo: int, hi: int) -> tuple[int, ...]:
    """The options of a range [lo, hi]: its bounds and its middle (lo is the default)."""
    if hi <= lo:
        return (lo,)
    mid = (lo + hi) // 2
    return (lo, hi) if mid in (lo, hi) else (lo, hi, mid)


def wire_us(m: Machine, direction: Direction, size: int) -> int:
    """The wire time of a message of ``size`` bytes on ``direction`` [us].

    With a declared range ``[per_msg_us, per_msg_max_us]`` the chooser picks the
    per-message part; a declared stall (``stall_us``) is a fault choice per message.
    """
    base = direction.latency_us(size)
    chooser = m.chooser
    if chooser is None:
        return base
    per_msg = direction.per_msg_us
    if direction.per_msg_max_us > per_msg:
        values = span_values(per_msg, direction.per_msg_max_us)
        label = f"latency {direction.src_pu}>{direction.dst_pu}"
        pick = chooser.choose(Choice(LATENCY, label, tuple(map(str, values)), values))
        base += values[pick] - per_msg
    if direction.stall_us > 0:
        label = f"stall {direction.src_pu}>{direction.dst_pu}"
        choice = Choice(FAULT, label, ("none", "stall"), prob=direction.stall_p)
        if chooser.choose(choice):
            base += direction.stall_us
    return base


def touch_key(action: Any, args: tuple[Any, ...]) -> str:
    """The PU an action of the heap touches first (``world`` for the simulator's)."""
    name = getattr(action, "__name__", "")
    if name == "_busy_done":
        return str(args[0].ctx.pu)
    if name == "arrive":
        return str(args[1].dst_pu)
    if name == "rcs_send":
        return str(args[1][0])
    if name == "retry_waiting":
        return str(args[1].name)
    return WORLD


def choice_loop(m: Machine, until_us: int, limit: int, chooser: Chooser) -> str:
    """The general event loop, asking ``chooser`` at every tie between PUs.

    The reference for :func:`yamabico.kernel.choicefast.choice_fast_loop`, which the
    machine runs instead unless ``fast`` is off.
    """
    heap = m._heap
    pop = heapq.heappop
    while True:
        if m._stop_reason is not None:
            return m._stop_reason
        if m.events_emitted >= limit:
            return "max_events"
        if not heap:
            return "idle"
        t_us = heap[0][0]
        if t_us > until_us:
            m.now_us = until_us
            return "duration"
        entry = pop(heap)
        if heap and heap[0][0] == t_us:
            entry = _pick(heap, entry, chooser, t_us)
        m.now_us = t_us
        entry[2](*entry[3])
        if m._dirty:
            m._settle()
        if len(m._buf) > m._flush_at:  # an EventSink: each action's events at its end
            m.flush()


def _pick(heap: list[Any], first: Any, chooser: Chooser, t_us: int) -> Any:
    """Choose among the entries due at ``t_us``: the first of each PU, in insertion order."""
    tied = [first]
    while heap and heap[0][0] == t_us:
        tied.append(heapq.heappop(heap))
    keys: list[str] = []
    heads: list[Any] = []
    for entry in tied:
        key = touch_key(entry[2], entry[3])
        if key not in keys:
            keys.append(key)
            heads.append(entry)
    pick = first
    if len(keys) > 1:
        pick = heads[chooser.choose(Choice(ORDER, "order " + "|".join(sorted(keys)), tuple(keys)))]
    for entry in tied:
        if entry is not pick:
            heapq.heappush(heap, entry)
    return pick
