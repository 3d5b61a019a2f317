"""LEG: the locomotion system's process on the ``leg`` PU.

"The function of the 'turn' command of the Yamabico locomotion system is fully
utilized." LEG accepts motion commands from any process (go straight, stop, turn
by an angle along a curve), queues them, drives the motor controller through
the ``leg`` device, and reports back: a command finished, an abnormal stop
(contact), and "the locus is straight again". The protocol is in
:mod:`yamabico.programs.protocol`.

(1) Input messages: ``<0 v>`` walk, ``<1>`` stop, ``<2 d r v f>`` turn,
``<3 l v f>`` go ``l`` cm, ``<4>`` report when straight; interrupts ``<0xF0>``,
``<0xF1>`` from the device.
(2) Output messages: ``<0 k>`` done, ``<1 k>`` abnormal stop, ``<2>`` straight again.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Generator
from typing import Any

from yamabico.kernel import SVC, Compute, Context, Io, Send, Wait
from yamabico.programs import protocol as p
from yamabico.trace.events import Address

COMMAND_US = 400  # [us] translating a command into motor set-points on the 6809


def _device_command(data: bytes) -> bytes | None:
    """The ``leg`` device register write for a LEG command; None if malformed."""
    key = data[0]
    if key == p.L_WALK and len(data) >= 3:
        return bytes([p.DEV_STRAIGHT]) + p.u16(p.get_u16(data, 1) * 10) + (0).to_bytes(4, "big")
    if key == p.L_GO and len(data) >= 5:
        length_mm = p.get_u16(data, 1) * 10
        return (
            bytes([p.DEV_STRAIGHT]) + p.u16(p.get_u16(data, 3) * 10) + length_mm.to_bytes(4, "big")
        )
    if key == p.L_TURN and len(data) >= 7:
        return (
            bytes([p.DEV_TURN])
            + p.s16(p.get_s16(data, 1))
            + p.u16(p.get_u16(data, 3) * 10)
            + p.u16(p.get_u16(data, 5) * 10)
        )
    return None


def leg(ctx: Context) -> Generator[SVC, Any, None]:
    """Serve motion commands one after another; an endless walk yields to the next."""
    queue: deque[tuple[bytes, Address]] = deque()
    current: tuple[bytes, Address] | None = None
    notify: Address | None = None

    def flagged(data: bytes) -> bool:
        at = {p.L_TURN: 7, p.L_GO: 5}.get(data[0])
        return at is not None and len(data) > at and bool(data[at] & p.REPORT_DONE)

    while True:
        msg = yield Wait()
        data = msg.data
        if not data:
            continue
        start_next = False
        if msg.from_rcs and data[0] in (p.IRQ_DONE, p.IRQ_CONTACT):
            if current is None:
                continue
            cdata, csender = current
            if data[0] == p.IRQ_DONE:
                if flagged(cdata):
                    yield Send(csender, bytes([p.L_DONE, cdata[0]]))
                current = None
                start_next = True
            elif data[0] == p.IRQ_CONTACT:
                report = bytes([p.L_ABNORMAL, cdata[0]])
                yield Send(csender, report)
                if notify is not None and notify != csender:
                    yield Send(notify, report)
                queue.clear()
                current, notify = None, None
        elif data[0] == p.L_STOP:
            queue.clear()
            current, notify = None, None
            yield Compute(COMMAND_US)
            yield Io("leg", bytes([p.DEV_HALT]))
        elif data[0] == p.L_NOTIFY:
            notify = msg.sender
            if current is not None and current[0][0] in (p.L_WALK, p.L_GO):
                yield Send(notify, bytes([p.L_STRAIGHT]))
                notify = None
        elif data[0] in (p.L_WALK, p.L_TURN, p.L_GO) and _device_command(data) is not None:
            queue.append((data, msg.sender))
            # "Go straight" lasts until another command comes.
            start_next = current is None or current[0][0] == p.L_WALK
        if start_next and queue:
            current = queue.popleft()
            yield Compute(COMMAND_US)
            command = _device_command(current[0])
            assert command is not None  # checked when queued
            yield Io("leg", command)
            if notify is not None and current[0][0] in (p.L_WALK, p.L_GO):
                yield Send(notify, bytes([p.L_STRAIGHT]))
                notify = None
