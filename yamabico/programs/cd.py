"""CD (change direction): the grandchild of WALW, the child of FLW.

"This process is called when Yamabico 9 is walking and changes its direction by
a given value. Terminate the currently executing command in the locomotion
system and send two motion commands so that the heading direction is changed
by d. Ask the leg to send a message as soon as the locus becomes straight
again; the process then sends a 'finished' message to the parent."

(1) Input messages:
    ``<0 d:s16>`` start to change the direction by ``d`` (tenths of a degree;
    "the value may be negative"), ``<1>`` stop; from the leg ``<2>`` straight
    again and ``<1 k>`` abnormal stop.
(2) Output messages:
    ``< >`` finished, to the parent (null message); ``<1>`` abnormal: the leg
    stopped on contact during the curve (our addition, so that FLW can tell).
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

from yamabico.kernel import SVC, Context, Send, Wait
from yamabico.programs import protocol as p
from yamabico.programs.util import server
from yamabico.trace.events import Address

ABNORMAL = 1  # key of CD's abnormal report


def cd(ctx: Context) -> Generator[SVC, Any, None]:
    """Turn by d along a curve, then tell the parent once the locus is straight."""
    leg = server(ctx, "leg")
    radius_cm = int(ctx.params.get("radius_cm", 50))
    speed_cm_s = int(ctx.params.get("speed_cm_s", 30))
    parent: Address | None = None
    busy = False
    while True:
        msg = yield Wait()
        if msg.sender == leg:
            if busy and parent is not None and msg.key in (p.L_STRAIGHT, p.L_ABNORMAL):
                busy = False
                yield Send(parent, b"" if msg.key == p.L_STRAIGHT else bytes([ABNORMAL]))
            continue
        if msg.key == 0 and len(msg.data) >= 3:
            parent = msg.sender  # register A: "can be kept for later use"
            d = p.get_s16(msg.data, 1)
            busy = True
            yield Send(leg, bytes([p.L_STOP]))  # terminate the current command
            turn = bytes([p.L_TURN]) + p.s16(d) + p.u16(radius_cm) + p.u16(speed_cm_s) + b"\x00"
            yield Send(leg, turn)  # motion command 1: the curve A..C
            yield Send(leg, bytes([p.L_WALK]) + p.u16(speed_cm_s))  # motion command 2
            yield Send(leg, bytes([p.L_NOTIFY]))
        elif msg.key == 1:
            busy = False
