"""The kernel-only demonstration: a parent and its children on two PUs.

No world, no robot: a parent process drives two children (one on its own PU,
one across a link) with the paper's input messages "start", "stop" and
"change parameter", on its own alarm cycle; each running child reports a tick
to its parent, whose pid it learned from the start message (register A).

PARENT (1) input: ``<0>`` start, ``<1>`` stop (from RCS), ``<0 n>`` ticks from
children, its alarm ``<0xA0>``. (2) output: ``<0>`` start, ``<1>`` stop,
``<2 t:u16ms>`` change parameter (the child's cycle time) to each child.

CHILD (1) input: ``<0>`` start, ``<1>`` stop, ``<2 t:u16ms>`` change parameter,
its alarm ``<0xA0 gen>``. (2) output: ``<0 n>`` tick number ``n`` to the parent.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

from yamabico.kernel import SVC, Alarm, Compute, Context, Send, Wait
from yamabico.programs import protocol as p
from yamabico.trace.events import Address

TICK = 0xA0


def parent(ctx: Context) -> Generator[SVC, Any, None]:
    """Every ``period_ms``, send the next of start / change parameter / stop to each child."""
    period_us = int(ctx.params.get("period_ms", 500)) * 1000
    script = [b"\x00", b"\x02" + p.u16(120), b"\x02" + p.u16(60), b"\x01"]
    step = 0
    on = False
    while True:
        msg = yield Wait()
        if msg.from_rcs and msg.data[:1] == bytes([TICK]):
            if not on:
                continue
            for kid in ctx.children:
                yield Send(kid, script[step % len(script)])
            step += 1
            yield Alarm(period_us, bytes([TICK]))
        elif msg.sender in ctx.children:
            yield Compute(200)  # count the child's tick
        elif msg.key == 0 and not on:
            on = True
            yield Alarm(period_us, bytes([TICK]))
        elif msg.key == 1:
            on = False
            for kid in ctx.children:
                yield Send(kid, b"\x01")


def child(ctx: Context) -> Generator[SVC, Any, None]:
    """While started, tick to the parent every ``t`` ms (default 100)."""
    cycle_us = int(ctx.params.get("cycle_ms", 100)) * 1000
    boss: Address | None = None
    gen = 0
    n = 0
    while True:
        msg = yield Wait()
        data = msg.data
        if msg.from_rcs and data[:1] == bytes([TICK]):
            if boss is None or data[1:2] != bytes([gen]):
                continue  # the alarm of a run that was stopped
            n = (n + 1) & 0xFF
            yield Send(boss, bytes([0, n]))
            yield Alarm(cycle_us, bytes([TICK, gen]))
        elif data[:1] == b"\x00":
            boss = msg.sender  # register A
            gen = (gen + 1) & 0xFF
            yield Alarm(cycle_us, bytes([TICK, gen]))
        elif data[:1] == b"\x01":
            boss = None
            gen = (gen + 1) & 0xFF
        elif data[:1] == b"\x02" and len(data) >= 3:
            cycle_us = max(1, p.get_u16(data, 1)) * 1000
