"""MF (monitor front, the paper's MNTF): a child of WALW.

"This is a simple process to monitor any obstacle in front, and send a warning
to the parent. Monitor the distance to the front all the time and determine if
the object is stationary or not; if the distance is less than the given value,
send a message to the parent. That discriminating facility is a part of the
sonic range finding system of Yamabico."

(1) Input messages:
    ``<0>`` start, ``<1>`` stop, ``<2 ssf:u16cm>`` designate minimum distance
    (the default value = 30 cm); from the sonar ``<2 seq mask flags r>`` watch report.
(2) Output messages:
    ``<0 ssf:u16cm>`` stationary obstacle found, ``<1 ssf:u16cm>`` moving obstacle
    found (``ssf`` is the distance measured). One warning per start.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

from yamabico.kernel import SVC, Context, Send, Wait
from yamabico.programs import protocol as p
from yamabico.programs.util import server
from yamabico.trace.events import Address


def mf(ctx: Context) -> Generator[SVC, Any, None]:
    """Ask the sonar to watch the front; warn the parent when something is too near."""
    sonar = server(ctx, "sonar")
    ssf_cm = int(ctx.params.get("min_cm", 30))
    parent: Address | None = None
    on = False
    while True:
        msg = yield Wait()
        if msg.sender == sonar:
            report = p.decode_report(msg.data)
            if not on or parent is None or report is None or report.key != p.S_WATCH:
                continue
            front = report.get(p.FRONT)
            on = False
            found = 1 if report.moving else 0
            yield Send(parent, bytes([found]) + p.u16(0 if front is None else round(front * 100)))
            continue
        key = msg.key
        if key == 0:
            parent, on = msg.sender, True
            yield Send(sonar, bytes([p.S_WATCH, p.FRONT]) + p.u16(ssf_cm) + bytes([0]))
        elif key == 1:
            on = False
            yield Send(sonar, bytes([p.S_STOP]))
        elif key == 2 and len(msg.data) >= 3:
            ssf_cm = p.get_u16(msg.data, 1)
            if on:
                yield Send(sonar, bytes([p.S_WATCH, p.FRONT]) + p.u16(ssf_cm) + bytes([0]))
