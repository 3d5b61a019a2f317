"""CD (change direction): the grandchild of WALW, the child of FLW.

"This process is called when Yamabico 9 is walking and changes its direction by
a given value. Terminate the currently executing command in the locomotion
system and send two motion commands so that the heading direction is changed
by d. Ask the leg to send a message as soon as the locus becomes straight
again; the process then sends a 'finished' message to the parent."

(1) Input messages:
    ``<0 d:s16>`` start to change the direction by ``d`` (tenths of a degree;
    "the value may be negative"), ``<1>`` stop (FLW sends it when FLW itself is
    stopped during the curve); from the leg ``<2>`` straight again and ``<1 k>``
    abnormal stop.
(2) Output messages:
    ``< >`` finished, to the parent (null message); ``<1>`` abnormal: the leg
    stopped on contact during the curve (our addition, so that FLW can tell).

A stop during the curve lets the curve finish, so that the heading changes by
exactly ``d`` (FLW tells its parent the heading relative to the wall, counting
``d``); then, instead of walking on with motion command 2, CD stops the leg and
sends ``< >`` finished. Nobody is left steering a robot that walks on.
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
    busy = False  # a curve is under way: from A to C
    stopping = False  # stopped during the curve: halt at C instead of walking on
    while True:
        msg = yield Wait()
        if msg.sender == leg:
            if busy and parent is not None and msg.key in (p.L_STRAIGHT, p.L_ABNORMAL):
                busy = False
                if stopping and msg.key == p.L_STRAIGHT:
                    yield Send(leg, bytes([p.L_STOP]))  # the end of motion command 2
                yield Send(parent, b"" if msg.key == p.L_STRAIGHT else bytes([ABNORMAL]))
            continue
        if msg.key == 0 and len(msg.data) >= 3:
            parent = msg.sender  # register A: "can be kept for later use"
            d = p.get_s16(msg.data, 1)
            busy, stopping = True, False
            yield Send(leg, bytes([p.L_STOP]))  # terminate the current command
            turn = bytes([p.L_TURN]) + p.s16(d) + p.u16(radius_cm) + p.u16(speed_cm_s) + b"\x00"
            yield Send(leg, turn)  # motion command 1: the curve A..C
            yield Send(leg, bytes([p.L_WALK]) + p.u16(speed_cm_s))  # motion command 2
            yield Send(leg, bytes([p.L_NOTIFY]))
        elif msg.key == 1:
            stopping = busy  # idle: nothing to stop
