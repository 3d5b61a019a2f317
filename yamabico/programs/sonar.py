"""SONAR: the ultrasonic range-finding system's process on the ``sonar`` PU.

"A 6809 processor system has been added to the supersonic range finding system
to be an independent processing unit." SONAR samples the transducers on its own
cycle (an ``Alarm``), condenses the echoes and sends "a small amount of
condensed information" to the processes that asked for it. It tells stationary
from moving obstacles by successive front readings, the facility the paper's MF
relies on: a stationary obstacle can only come nearer as fast as the robot
walks, so a front range that shrinks faster than that, grows, or jumps in from
nowhere belongs to something moving.

(1) Input messages (any sender; the reply goes to the sender, register A):
    ``<0 mask>`` start periodic readings, ``<1>`` stop, ``<2 trig near:u16cm mask>``
    watch (one report when a transducer of ``trig`` reads below ``near``, with
    the ranges of ``trig | mask``), ``<3 mask>`` read once, ``<4 t:u16ms>``
    designate cycle time; interrupts ``<0xE0 ...>`` echoes, ``<0xA0>`` cycle.
(2) Output messages: ``<k seq mask flags r...>`` (see :mod:`.protocol`).
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

from yamabico.kernel import SVC, Alarm, Compute, Context, Io, Send, Wait
from yamabico.programs import protocol as p
from yamabico.trace.events import Address

TICK = 0xA0  # the alarm's key
CONDENSE_US = 800  # [us] turning echo counts into ranges and flags


def sonar(ctx: Context) -> Generator[SVC, Any, None]:
    """Sample on a cycle while anyone listens; send each listener what it asked for."""
    cycle_us = int(ctx.params.get("cycle_ms", 200)) * 1000
    speed = float(ctx.params.get("speed_mps", 0.30))  # the fastest the robot walks
    tol = float(ctx.params.get("moving_tol_m", 0.05))
    max_range = float(ctx.params.get("max_range_m", 4.0))
    periodic: dict[Address, int] = {}
    watches: dict[Address, tuple[int, float, int]] = {}  # trig, near [m], mask
    once: dict[Address, int] = {}
    seq = 0
    cycling = False  # an alarm is pending
    firing = False  # an echo is pending
    fired_mask = 0
    last_front: tuple[int, float | None] | None = None  # (seq, range) of the last cycle

    def wanted() -> int:
        mask = 0
        for m in periodic.values():
            mask |= m
        for trig, _near, m in watches.values():
            mask |= trig | m
        for m in once.values():
            mask |= m
        return mask

    while True:
        msg = yield Wait()
        data = msg.data
        fire = False
        if msg.from_rcs and data[:1] == bytes([TICK]):
            cycling = False
            fire = wanted() != 0
        elif msg.from_rcs and data[:1] == bytes([p.IRQ_ECHO]):
            firing = False
            yield Compute(CONDENSE_US)
            ranges = p.decode_echo(data)
            seq = (seq + 1) & 0xFF
            flags = 0
            if fired_mask & p.FRONT:
                front_mm = ranges.get(p.FRONT, p.NO_ECHO)
                front = None if front_mm == p.NO_ECHO else front_mm / 1000.0
                if (
                    last_front is not None
                    and last_front[0] == (seq - 1) & 0xFF
                    and front is not None
                ):
                    before = max_range if last_front[1] is None else last_front[1]
                    step = front - before
                    if step < -(speed * cycle_us / 1e6 + tol) or step > tol:
                        flags |= p.MOVING
                last_front = (seq, front)
            # The most urgent first: the nearest watch, then the periodic readings.
            for addr, (trig, near, mask) in sorted(watches.items(), key=lambda kv: kv[1][1]):
                hit = any(
                    b in ranges and ranges[b] != p.NO_ECHO and ranges[b] / 1000.0 < near
                    for b in p.bits_of(trig)
                )
                if hit and (trig | mask) & fired_mask == trig | mask:
                    del watches[addr]
                    yield Send(addr, p.encode_report(p.S_WATCH, seq, trig | mask, flags, ranges))
            for addr, mask in list(periodic.items()):
                if mask & fired_mask == mask:  # a newcomer waits for a cycle that fired its bits
                    yield Send(addr, p.encode_report(p.S_START, seq, mask, flags, ranges))
            for addr, mask in list(once.items()):
                if mask & fired_mask == mask:
                    del once[addr]
                    yield Send(addr, p.encode_report(p.S_ONCE, seq, mask, flags, ranges))
        elif not msg.from_rcs and data:
            key, who = data[0], msg.sender
            if key == p.S_START and len(data) >= 2:
                periodic[who] = data[1] & p.ALL
            elif key == p.S_STOP:
                periodic.pop(who, None)
                watches.pop(who, None)
                once.pop(who, None)
            elif key == p.S_WATCH and len(data) >= 5:
                watches[who] = (data[1] & p.ALL, p.get_u16(data, 2) / 100.0, data[4] & p.ALL)
            elif key == p.S_ONCE and len(data) >= 2:
                once[who] = data[1] & p.ALL
            elif key == p.S_CYCLE and len(data) >= 3:
                cycle_us = max(10, p.get_u16(data, 1)) * 1000
            fire = not cycling and wanted() != 0
        if fire and not firing:
            fired_mask = wanted()
            result = yield Io("sonar", bytes([p.DEV_FIRE, fired_mask]))
            firing = result.status == "ok"
        if fire and not cycling:
            yield Alarm(cycle_us, bytes([TICK]))
            cycling = True
