"""MF on its own: the watch it asks of the sonar and the warning it sends its parent.

"Monitor the distance to the front all the time and determine if the object is
stationary or not; if the distance is less than the given value, send a message
to the parent." In the scenarios WALW's own front watch fires first, so MF's
two warnings (``<0 ssf>`` stationary, ``<1 ssf>`` moving) are checked here with
a scripted parent and a scripted sonar around the real MF program.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

from tests.kernel.helpers import machine
from yamabico.kernel import SVC, Alarm, Context, Send, Wait
from yamabico.programs import protocol as p
from yamabico.programs.mf import mf

MF = ("brain", 2)
SONAR = ("sonar", 1)


def parent(ctx: Context) -> Generator[SVC, Any, None]:
    """Send MF the messages of ``script``, 100 ms apart; keep what MF sends in ``got``."""
    got: list[bytes] = ctx.params["got"]
    for data in ctx.params["script"]:
        yield Send(MF, data)
        yield Alarm(100_000)
        while not (msg := (yield Wait())).from_rcs:  # MF's warnings until the alarm
            got.append(msg.data)
    while True:
        got.append((yield Wait()).data)


def sonar(ctx: Context) -> Generator[SVC, Any, None]:
    """Answer every watch request with the next scripted report (flags, front range [mm])."""
    reports: list[tuple[int, int]] = list(ctx.params["reports"])
    asked: list[bytes] = ctx.params["asked"]
    seq = 0
    while True:
        msg = yield Wait()
        asked.append(msg.data)
        if msg.key == p.S_WATCH and reports:
            flags, front_mm = reports.pop(0)
            seq += 1
            report = p.encode_report(p.S_WATCH, seq, p.FRONT, flags, {p.FRONT: front_mm})
            yield Send(msg.sender, report)
            yield Send(msg.sender, report)  # a second report of the same watch


def run(script: list[bytes], reports: list[tuple[int, int]]) -> tuple[list[bytes], list[bytes]]:
    """What the parent got from MF and what MF asked of the sonar."""
    m, _sink = machine("brain", "sonar")
    m.add_link("brain", "sonar")
    got: list[bytes] = []
    asked: list[bytes] = []
    m.add_process(
        "brain",
        1,
        "WALW",
        parent,
        priority=20,
        children=[MF],
        params={"script": script, "got": got},
    )
    m.add_process("brain", 2, "MF", mf, priority=30, servers=[SONAR])
    m.add_process(
        "sonar", 1, "SONAR", sonar, priority=50, params={"reports": reports, "asked": asked}
    )
    m.run(2_000_000)
    return got, asked


def watch(ssf_cm: int) -> bytes:
    return bytes([p.S_WATCH, p.FRONT]) + p.u16(ssf_cm) + bytes([0])


def test_a_stationary_obstacle_is_warned_with_key_0_and_its_distance() -> None:
    got, asked = run([b"\x00"], [(0, 250)])
    assert asked == [watch(30)]  # the default minimum distance, 30 cm
    assert got == [b"\x00" + p.u16(25)]  # one warning per start, though two reports came


def test_a_moving_obstacle_is_warned_with_key_1() -> None:
    got, _asked = run([b"\x00"], [(p.MOVING, 120)])
    assert got == [b"\x01" + p.u16(12)]


def test_a_designated_distance_is_what_mf_asks_the_sonar_to_watch() -> None:
    got, asked = run([b"\x02" + p.u16(45), b"\x00"], [])
    assert asked == [watch(45)] and got == []


def test_each_start_arms_one_more_warning() -> None:
    got, asked = run([b"\x00", b"\x00"], [(0, 250), (p.MOVING, 200)])
    assert asked == [watch(30), watch(30)]
    assert got == [b"\x00" + p.u16(25), b"\x01" + p.u16(20)]


def test_stop_stops_the_sonar_watch() -> None:
    got, asked = run([b"\x00", b"\x01"], [(0, 250)])
    assert got == [b"\x00" + p.u16(25)]
    assert asked == [watch(30), bytes([p.S_STOP])]
