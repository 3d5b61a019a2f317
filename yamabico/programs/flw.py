"""FLW (follow left walls): a basic process that works under any parent; its child is CD.

"The robot tries to be on an imaginary reference line." FLW asks the sonar for
the left range every cycle. The reference line is a straight line parallel to
the left wall; ``WWL00`` is its distance from the wall as the sonar measures it.
Successive readings on a straight stretch give the robot's drift (the slope of
range against distance walked) and so "the expected position ahead".

(1) Input messages:
    ``<0>`` start (the sender is the parent, register A), ``<1>`` stop,
    ``<2 wl:u16cm>`` change parameter: the distance of the reference line from
    the wall (0: where the robot is when it finds the wall), ``<3 t:u16ms>``
    designate cycle time; ``< >`` finished and ``<1>`` abnormal from CD; sonar
    reports ``<0 seq mask flags r>``.
(2) Output messages:
    ``<0 wwl0:u16cm wwl1:u16cm ss>`` to the parent: the left wall changed
    suddenly, ``WWL00`` went from ``wwl0`` to ``wwl1`` at sonar cycle ``ss``;
    ``<1 back:u16cm>`` the left wall disappeared (or there is none at the start);
    it ended ``back`` cm behind the robot, as the beam's cone still heard the
    wall's end for a while (our addition, so that "another 100 cm" is counted
    from the wall's end);
    ``<2>`` abnormal: CD's curve ended on contact; ``<3 psi:s16>`` in answer to
    stop: the robot's heading relative to the wall (tenths of a degree, positive
    = towards it), so that the parent can turn relative to the wall (our
    addition; a stop during a CD curve is answered when the curve is done);
    ``<0 d:s16>`` to CD (b4), ``<1>`` stop to CD when FLW itself is stopped
    while CD is turning.
(3) Function:
    a) At first if there is a flat wall, go straight and define the reference line.
    b1) If the distance to the left wall suddenly changes, tell the parent and
        update WWL00 (the line stays where it is in the world).
    b2) If the left wall disappears, tell the parent.
    b3) If a "change parameter" message comes in, change the parameter.
    b4) Otherwise, if the expected position ahead is significantly away from the
        reference line, call CD to change the direction.
"""

from __future__ import annotations

import math
from collections.abc import Generator, Sequence
from typing import Any

from yamabico.kernel import SVC, Compute, Context, Send, Wait
from yamabico.programs import protocol as p
from yamabico.programs.util import child, server
from yamabico.trace.events import Address

SECTION, DISAPPEARED, ABNORMAL, HEADING = 0, 1, 2, 3  # keys of FLW's reports
FIT_US = 3000  # [us] a least-squares fit on the 6809 (16-bit fixed point)


def fit_line(points: Sequence[tuple[float, float]]) -> tuple[float, float]:
    """Least-squares ``r = a + b*x`` over (x, r): returns (value at the last x, slope b)."""
    n = len(points)
    mx = sum(x for x, _ in points) / n
    mr = sum(r for _, r in points) / n
    sxx = sum((x - mx) ** 2 for x, _ in points)
    b = 0.0 if sxx == 0.0 else sum((x - mx) * (r - mr) for x, r in points) / sxx
    return mr + b * (points[-1][0] - mx), b


def correction(
    e_now: float, slope: float, *, lookahead: float, tol: float, converge: float, max_turn: float
) -> float | None:
    """The heading change [rad] that aims back at the line, or None when on course.

    ``e_now`` is how far the robot is beyond the line (away from the wall) [m],
    ``slope`` how fast that grows per metre walked. Positive = turn left.
    """
    e_ahead = e_now + lookahead * slope
    if abs(e_ahead) <= tol:
        return None
    limit = math.sin(max_turn)
    wanted = max(-limit, min(limit, -e_now / converge))
    return math.asin(max(-1.0, min(1.0, slope))) - math.asin(wanted)


def flw(ctx: Context) -> Generator[SVC, Any, None]:
    """Hold the robot on a reference line along the left wall."""
    prm = ctx.params
    sonar = server(ctx, "sonar")
    cd = child(ctx, 0)
    wl = float(prm.get("wl_cm", 0)) / 100.0
    cycle_ms = int(prm.get("cycle_ms", 200))
    speed = float(prm.get("speed_cm_s", 30)) / 100.0
    lookahead = float(prm.get("lookahead_cm", 100)) / 100.0
    tol = float(prm.get("tol_cm", 4)) / 100.0
    converge = float(prm.get("converge_cm", 100)) / 100.0
    max_turn = math.radians(float(prm.get("max_turn_deg", 6)))
    min_turn = math.radians(float(prm.get("min_turn_deg", 1)))
    step = float(prm.get("step_cm", 15)) / 100.0
    lost = float(prm.get("lost_cm", 60)) / 100.0
    gate = float(prm.get("gate_cm", 1.0)) / 100.0
    beam = math.radians(float(prm.get("beam_deg", 10)))  # the sonar's half-width
    mount = float(prm.get("mount_cm", 20)) / 100.0  # transducers on the rim

    def lag() -> bytes:
        """How far back the wall ended [cm], from the last range and heading."""
        if not hist:
            return p.u16(0)
        d = hist[-1][1]
        back = d * math.tan(beam + psi) - mount * math.sin(psi) + speed * cycle_ms / 2000.0
        return p.u16(round(max(0.0, back) * 100))

    window = int(prm.get("window", 10))
    min_points = int(prm.get("min_readings", 5))

    parent: Address | None = None
    state = "idle"  # idle, acquire, follow, turning, stopping, lost
    psi = 0.0  # heading relative to the wall [rad], positive = towards it
    turning_by = 0.0  # the d of the CD curve under way [rad]
    wwl00 = 0.0
    hist: list[tuple[float, float]] = []  # (distance walked [m], left range [m])
    jump: list[tuple[float, float]] = []  # readings far off the line: maybe a new wall
    doubt: list[tuple[float, float]] = []  # readings a little off the line
    x = 0.0
    last_seq: int | None = None

    while True:
        msg = yield Wait()
        data = msg.data
        if msg.sender == sonar:
            report = p.decode_report(data)
            if (
                report is None
                or report.key != p.S_START
                or state not in ("acquire", "follow", "lost")
            ):
                continue
            if last_seq is not None:
                x += ((report.seq - last_seq) & 0xFF) * speed * cycle_ms / 1000.0
            last_seq = report.seq
            r = report.get(p.LEFT)
            assert parent is not None  # set by the start message
            if state in ("acquire", "lost"):
                far = (wl if wl > 0 else 0.8) + lost
                if r is None or r > far:
                    if state == "acquire":
                        state = "lost"  # b2: there is no left wall to follow
                        yield Send(parent, bytes([DISAPPEARED]) + p.u16(0))
                    hist = []
                    continue
                hist.append((x, r))
                if (
                    len(hist) >= 3
                    and max(h[1] for h in hist[-3:]) - min(h[1] for h in hist[-3:]) < 0.03
                ):
                    # a) a flat wall: define the reference line.
                    wwl00 = wl if wl > 0 else sum(h[1] for h in hist[-3:]) / 3
                    hist = hist[-3:]
                    state = "follow"
                continue
            # state == "follow"
            if r is None or r > wwl00 + lost:
                state = "lost"  # b2
                yield Send(parent, bytes([DISAPPEARED]) + lag())
                hist, jump, doubt = [], [], []
                continue
            yield Compute(FIT_US)
            if len(hist) >= 2:
                value, slope = fit_line(hist)
                predicted = value + slope * (x - hist[-1][0])
            else:
                predicted = hist[-1][1] if hist else r
            if abs(r - predicted) > step:
                jump.append((x, r))
                if len(jump) >= 2 and abs(jump[-1][1] - jump[-2][1]) < 0.03:
                    # b1: the wall stepped; the reference line stays put in the world.
                    new = wwl00 + (sum(j[1] for j in jump[-2:]) / 2 - predicted)
                    yield Send(
                        parent,
                        bytes([SECTION])
                        + p.u16(round(wwl00 * 100))
                        + p.u16(round(new * 100))
                        + bytes([report.seq]),
                    )
                    wwl00, hist, jump, doubt = new, jump[-2:], [], []
                continue
            jump = []
            if len(hist) >= 2 and abs(r - predicted) > gate:
                # Off the line but no step: a wall's end passing through the beam, or a
                # wall that is not straight. Do not steer on it; three in a row start a
                # new line.
                doubt.append((x, r))
                if len(doubt) < 3:
                    continue
                hist, doubt = doubt, []
                continue
            doubt = []
            hist = [*hist, (x, r)][-window:]
            if len(hist) < min_points:
                continue
            value, slope = fit_line(hist)
            psi = -math.asin(max(-1.0, min(1.0, slope)))
            d = correction(
                value - wwl00,
                slope,
                lookahead=lookahead,
                tol=tol,
                converge=converge,
                max_turn=max_turn,
            )
            if d is not None and abs(d) >= min_turn:
                state, hist, doubt, turning_by = "turning", [], [], d  # b4: a curve is no line
                yield Send(cd, bytes([0]) + p.s16(round(math.degrees(d) * 10)))
        elif msg.sender == cd:
            if state not in ("turning", "stopping"):
                continue
            psi += turning_by
            stopping = state == "stopping"
            if data and data[0] == 1:
                state = "idle"
                yield Send(sonar, bytes([p.S_STOP]))
                if parent is not None:
                    yield Send(parent, bytes([ABNORMAL]))
            elif stopping:
                state = "idle"
                if parent is not None:
                    yield Send(parent, bytes([HEADING]) + p.s16(round(math.degrees(psi) * 10)))
            else:
                state = "follow"
        elif data[:1] == b"\x00":
            parent = msg.sender  # "the parent's pid is given on register A"
            state, hist, jump, doubt, last_seq, psi = "acquire", [], [], [], None, 0.0
            yield Send(sonar, bytes([p.S_START, p.LEFT]))
        elif data[:1] == b"\x01":
            if state != "idle":
                yield Send(sonar, bytes([p.S_STOP]))
            if state == "turning":
                # A stopped FLW stops its child: CD's inputs are "<0 d> start" and "<1> stop".
                yield Send(cd, b"\x01")
            if state in ("turning", "stopping"):
                state = "stopping"  # answer when CD's curve is done
                continue
            state = "idle"
            yield Send(msg.sender, bytes([HEADING]) + p.s16(round(math.degrees(psi) * 10)))
        elif data[:1] == b"\x02" and len(data) >= 3:
            wl = p.get_u16(data, 1) / 100.0  # b3
            if state in ("follow", "turning"):
                wwl00 = wl
        elif data[:1] == b"\x03" and len(data) >= 3:
            cycle_ms = max(10, p.get_u16(data, 1))
            yield Send(sonar, bytes([p.S_CYCLE]) + p.u16(cycle_ms))
