"""WALW (walk along left walls): the main process of the paper's example task.

"This process makes Yamabico 9 walk in a building as though it were following a
wall with its 'left hand', and is useful for going out of a maze." Its children
are FLW (``children[0]``) and MF (``children[1]``); FLW's child is CD. It knows
the sonar and leg processes beforehand (``servers``).

(1) Input messages:
    ``<0>`` start, ``<1>`` stop (from RCS etc.), ``<2 t:u16ms>`` designate cycle
    time (passed on to FLW as ``<3 t>``, while walking as while waiting); from
    FLW ``<0 wwl0 wwl1 ss>`` section, ``<1 back>`` the left wall disappeared
    ``back`` cm ago, ``<2>`` abnormal, ``<3 psi>`` the heading relative to the
    wall (the answer to stop); from MF ``<0 ssf>`` / ``<1 ssf>``
    obstacle found; from the sonar its watch and read-once reports; from the
    leg ``<0 k>`` done and ``<1 k>`` abnormal stop.
(2) Output messages:
    ``<0>`` start, ``<1>`` stop to FLW and to MF; ``<2 wl:u16cm>`` change distance
    to FLW; motion commands to the leg; watch and read-once requests to the sonar.
(3) Functions:
    a) At first, the robot looks around to find the nearest wall. If there are
       no walls, it stops.
    b) Makes a turn so that it looks at the wall on the left side (walking up to
       it first when it is farther than the reference distance).
    c) Begins to walk straight.  d) Wakes up FLW and MF.
    e) The following tasks e1..e5 are selectively repeated:
    e1) a stop message: quit walking and go to the wait state;
    e2) an abnormal message from FLW or MF (or the leg): quit walking and wait;
    e3) the left wall disappears: go another 100 cm, turn left and walk
        straight again (the first ``blind_cm`` of it past the opening the robot
        came through, before FLW is woken: that opening is on the left there);
    e4) a wall to the front and none to the right: turn right, walk straight;
    e5) walls to the front and to the right: stop, turn 180 and walk straight.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Generator, Sequence
from typing import Any

from yamabico.kernel import SVC, Compute, Context, Message, Send, Wait
from yamabico.programs import protocol as p
from yamabico.programs.flw import ABNORMAL as FLW_ABNORMAL
from yamabico.programs.flw import DISAPPEARED, HEADING
from yamabico.programs.util import child, server

SCAN_STEP_DEG = 10  # the look-around turns by this much between readings
SCAN_STEPS = 9  # 9 x 10 degrees with four transducers 90 degrees apart: all round
DECIDE_US = 500  # [us] WALW's own bookkeeping per decision


class Quit(Exception):
    """Rules e1/e2: quit walking and go to the wait state."""


def nearest_wall(
    ranges: Sequence[float | None], step_deg: float, mount_m: float
) -> tuple[float, float] | None:
    """The direction [deg] and range [m] of the nearest *flat* wall, or None.

    ``ranges[k]`` is the range seen at ``k * step_deg``. A flat wall is also seen,
    a little farther, 30 degrees to either side; a wall's end (a corner post)
    is not, so the robot does not line up with a corner.
    """
    n = len(ranges)
    off = max(1, round(30 / step_deg))
    best: int | None = None
    for k, r in enumerate(ranges):
        if r is None:
            continue
        a, b = ranges[(k - off) % n], ranges[(k + off) % n]
        limit = 1.25 * (r + mount_m)
        if a is None or b is None or a > limit or b > limit:
            continue
        if best is None or r < (ranges[best] or math.inf):
            best = k
    if best is None:
        return None
    r_min = ranges[best]
    assert r_min is not None
    # The flat bottom of the beam's view is centred on the wall's normal.
    near = [
        j
        for j in range(-2, 3)
        if (rj := ranges[(best + j) % n]) is not None and rj <= r_min + 0.015
    ]
    centre = (best + sum(near) / len(near)) * step_deg
    return (centre + 180.0) % 360.0 - 180.0, r_min


def _wrap_deg(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def walw(ctx: Context) -> Generator[SVC, Any, None]:
    """Walk along left walls: e1..e5 until stopped."""
    prm = ctx.params
    flw, mf = child(ctx, 0), child(ctx, 1)
    sonar, leg = server(ctx, "sonar"), server(ctx, "leg")
    v = int(prm.get("speed_cm_s", 30))
    wall_cm = int(prm.get("wall_cm", 80))  # the reference line, as the left sonar sees it
    front_cm = int(prm.get("front_cm", 80))  # a wall this near in front: e4 or e5
    go_cm = int(prm.get("go_cm", 100))  # e3: "continue to go another 100cm"
    blind_cm = int(prm.get("blind_cm", 120))
    right_open_cm = int(prm.get("right_open_cm", 140))
    approach_cm = int(prm.get("approach_cm", 20))
    mount_m = float(prm.get("mount_cm", 20)) / 100.0
    mine = (flw, mf, leg, sonar)

    def check(msg: Message) -> None:
        if msg.sender == mf:
            raise Quit("e2: MF found an obstacle")
        if msg.sender == flw and msg.key == FLW_ABNORMAL:
            raise Quit("e2: FLW abnormal")
        if msg.sender == leg and msg.key == p.L_ABNORMAL:
            raise Quit("e2: the leg stopped abnormally")
        if msg.sender not in mine and msg.key == 1:
            raise Quit("e1: stop")

    def designate(msg: Message) -> Generator[SVC, Any, bool]:
        """``<2 t>`` designate cycle time, from RCS etc.: pass it to FLW as ``<3 t>``."""
        if msg.sender in mine or msg.key != 2 or len(msg.data) < 3:
            return False
        yield Send(flw, b"\x03" + msg.data[1:3])
        return True

    def expect(pred: Callable[[Message], bool]) -> Generator[SVC, Any, Message]:
        while True:
            msg: Message = yield Wait()
            check(msg)
            # An input message of WALW's, honoured while it walks as while it waits.
            if (yield from designate(msg)):
                continue
            if pred(msg):
                return msg

    def done(key: int) -> Callable[[Message], bool]:
        return lambda m: m.sender == leg and m.key == p.L_DONE and m.body[:1] == bytes([key])

    def turn(deg: float) -> Generator[SVC, Any, None]:
        d = p.deci_degrees(deg)
        if d == 0:
            return
        yield Send(leg, bytes([p.L_TURN]) + p.s16(d) + p.u16(0) + p.u16(v) + b"\x01")
        yield from expect(done(p.L_TURN))

    def go(cm: int) -> Generator[SVC, Any, None]:
        if cm <= 0:
            return
        yield Send(leg, bytes([p.L_GO]) + p.u16(cm) + p.u16(v) + b"\x01")
        yield from expect(done(p.L_GO))

    def walk() -> Generator[SVC, Any, None]:
        yield Send(leg, bytes([p.L_WALK]) + p.u16(v))
        yield Send(flw, b"\x00")
        yield Send(sonar, bytes([p.S_WATCH, p.FRONT]) + p.u16(front_cm) + bytes([p.RIGHT]))

    def pause() -> Generator[SVC, Any, float]:
        """Stop FLW and the watch; FLW answers the heading relative to the wall [deg]."""
        yield Send(flw, b"\x01")
        yield Send(sonar, bytes([p.S_STOP]))  # cancels this process's watch
        got = yield from expect(lambda m: m.sender == flw and m.key == HEADING)
        return p.get_s16(got.data, 1) / 10.0 if len(got.data) >= 3 else 0.0

    def look_around() -> Generator[SVC, Any, list[float | None]]:
        ranges: list[float | None] = [None] * (360 // SCAN_STEP_DEG)
        for i in range(SCAN_STEPS):
            yield Send(sonar, bytes([p.S_ONCE, p.ALL]))
            got = yield from expect(lambda m: m.sender == sonar and m.key == p.S_ONCE)
            report = p.decode_report(got.data)
            if report is not None:
                for bit, angle in ((p.LEFT, 90), (p.FRONT, 0), (p.RIGHT, -90), (p.REAR, 180)):
                    k = ((i * SCAN_STEP_DEG + angle) % 360) // SCAN_STEP_DEG
                    ranges[k] = report.get(bit)
            if i < SCAN_STEPS - 1:
                yield from turn(SCAN_STEP_DEG)
        return ranges

    def run() -> Generator[SVC, Any, None]:
        yield Send(flw, b"\x02" + p.u16(wall_cm))  # change distance
        ranges = yield from look_around()  # a)
        yield Compute(DECIDE_US)
        found = nearest_wall(ranges, SCAN_STEP_DEG, mount_m)
        if found is None:
            return  # "If there are no walls, it stops."
        angle, r = found
        here = (SCAN_STEPS - 1) * SCAN_STEP_DEG
        if r * 100 > wall_cm + approach_cm:  # b) walk up to the wall first
            yield from turn(_wrap_deg(angle - here))
            yield from go(round(r * 100 - wall_cm))
            yield from turn(-90)
        else:
            yield from turn(_wrap_deg(angle - 90 - here))
        yield from walk()  # c)
        yield Send(mf, b"\x00")  # d) FLW was woken by walk()
        while True:  # e)
            msg = yield from expect(lambda m: True)
            if msg.sender == flw and msg.key == DISAPPEARED:  # e3
                yield Compute(DECIDE_US)
                back = p.get_u16(msg.data, 1) if len(msg.data) >= 3 else 0
                psi = yield from pause()
                yield from go(go_cm - back)  # counted from where the wall ended
                yield from turn(90 - psi)  # relative to the wall, not to the heading
                yield from go(blind_cm)
                yield from walk()
            elif msg.sender == sonar and msg.key == p.S_WATCH:
                yield Compute(DECIDE_US)
                report = p.decode_report(msg.data)
                right = None if report is None else report.get(p.RIGHT)
                psi = yield from pause()
                if right is None or right * 100 > right_open_cm:  # e4
                    yield from turn(-90 - psi)
                else:  # e5
                    yield Send(leg, bytes([p.L_STOP]))
                    yield from turn(180 - psi)
                yield from walk()

    def quit_all() -> Generator[SVC, Any, None]:
        yield Send(leg, bytes([p.L_STOP]))
        yield Send(flw, b"\x01")
        yield Send(mf, b"\x01")
        yield Send(sonar, bytes([p.S_STOP]))

    while True:
        msg = yield Wait()
        if msg.sender in mine:
            continue  # late news from a walk that has ended
        if msg.key == 0:
            with contextlib.suppress(Quit):  # e1, e2: quit walking
                yield from run()
            yield from quit_all()
        else:
            yield from designate(msg)
