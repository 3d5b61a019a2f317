"""The paper's rules e1-e5, FLW's reference line and CD's turn, each in its own scenario.

Each test reads the trace (the messages between the processes, key first) and
the exact pose on the ``/sim/pose`` and ``/sim/motion`` channels.
"""

from __future__ import annotations

import math

import pytest

from tests.sim.helpers import Result, deg, run_builtin, run_scenario
from yamabico.programs import protocol as p
from yamabico.sim import builtins
from yamabico.sim.scenario import load_text
from yamabico.trace.events import Proc


def turns_by(result: Result, src: str) -> list[tuple[int, float]]:
    """(t, degrees) of every turn command ``src`` sent to the leg."""
    return [
        (t, p.get_s16(d, 1) / 10)
        for t, _s, _d, d in result.messages(src, "LEG")
        if d[:1] == bytes([p.L_TURN])
    ]


def heading_after(result: Result, t_us: int) -> float:
    """The robot's heading [deg] at the first straight motion after ``t_us``."""
    m = next(m for m in result.motions() if m.t > t_us and m.command == "straight")
    return deg(m.theta)


@pytest.fixture(scope="module")
def l_corner() -> Result:
    return run_builtin("l-corner")


def test_e3_left_wall_disappears_go_100_cm_turn_left(l_corner: Result) -> None:
    gone = [(t, d) for t, _s, _d, d in l_corner.messages("FLW", "WALW") if d[:1] == b"\x01"]
    assert gone, "FLW never reported the left wall's disappearance"
    t_gone, data = gone[0]
    back = p.get_u16(data, 1)
    after = [(t, d) for t, _s, _d, d in l_corner.messages("WALW", "LEG") if t >= t_gone]
    keys = [d[0] for _t, d in after[:4]]
    assert keys == [p.L_GO, p.L_TURN, p.L_GO, p.L_WALK]
    assert p.get_u16(after[0][1], 1) == 100 - back  # "another 100 cm" from the wall's end
    assert 85 <= p.get_s16(after[1][1], 1) / 10 <= 95  # turn left
    assert abs(heading_after(l_corner, after[1][0]) - 90) < 3  # now heading north
    corner = l_corner.pose_at(after[1][0] + 1)
    assert abs(corner.x - 7.0) < 0.25  # it turned near the middle of the crossing corridor
    assert l_corner.reason == "exit" and l_corner.min_clearance() > 0.45


def test_e4_wall_ahead_none_to_the_right_turn_right() -> None:
    r = run_builtin("right-turn")
    watch = [(t, d) for t, _s, _d, d in r.messages("SONAR", "WALW") if d[:1] == bytes([p.S_WATCH])]
    assert watch
    report = p.decode_report(watch[0][1])
    assert report is not None
    assert (report.get(p.FRONT) or 9) < 0.8 and (report.get(p.RIGHT) or 9) > 1.4
    turns = [(t, a) for t, a in turns_by(r, "WALW") if t > watch[0][0]]
    assert -95 <= turns[0][1] <= -85
    assert abs(heading_after(r, turns[0][0]) + 90) < 3  # now heading south
    assert r.reason == "exit" and r.min_clearance() > 0.45


def test_e4_does_not_turn_right_into_a_closed_corridor() -> None:
    """Planted fault in the world: the way south is closed 1.3 m after the corner."""
    text = builtins.text("right-turn").replace("[6, 0, 8, 0],", "[6, 0, 8, 0], [6, 5.7, 8, 5.7],")
    r = run_scenario(load_text(text, "planted"))
    assert r.reason != "exit"
    assert not [a for _t, a in turns_by(r, "WALW")[9:] if -95 <= a <= -85]


def test_e5_walls_ahead_and_right_stop_turn_180() -> None:
    r = run_builtin("dead-end")
    watch = [t for t, _s, _d, d in r.messages("SONAR", "WALW") if d[:1] == bytes([p.S_WATCH])]
    after = [d for t, _s, _d, d in r.messages("WALW", "LEG") if t > watch[0]]
    assert after[0] == bytes([p.L_STOP])
    assert after[1][0] == p.L_TURN and 175 <= abs(p.get_s16(after[1], 1) / 10) <= 185
    assert abs(abs(heading_after(r, watch[0])) - 180) < 3  # walking back west
    assert r.reason == "exit"  # the exit lies behind the start


def test_e1_stop_message_quits_walking() -> None:
    r = run_builtin("stop")
    stop = [t for t, s, _d, d in r.messages("RCS", "WALW") if d == b"\x01"]
    assert len(stop) == 1 and stop[0] == 12_000_000
    leg = [d for t, _s, _d, d in r.messages("WALW", "LEG") if t >= stop[0]]
    assert leg[0] == bytes([p.L_STOP])
    assert [d for t, _s, d_, d in r.messages("WALW") if t >= stop[0]][1:4] == [b"\x01"] * 3
    still = [q for q in r.poses() if q.t > stop[0] + 100_000]
    assert still and len({(q.x, q.y) for q in still}) == 1  # it stands still
    assert r.reason == "duration"


def test_e2_mf_reports_a_moving_obstacle_and_walw_quits() -> None:
    r = run_builtin("crossing")
    warn = r.messages("MF", "WALW")
    assert len(warn) == 1
    t_warn, data = warn[0][0], warn[0][3]
    assert data[0] == 1  # <1 ssf>: a moving obstacle
    assert 0 < p.get_u16(data, 1) < 30
    first = next(d for t, _s, _d, d in r.messages("WALW", "LEG") if t >= t_warn)
    assert first == bytes([p.L_STOP])
    assert not [m for m in r.motions() if m.command == "contact"]
    end = r.poses()[-1]
    assert end.x < 4.6  # it stopped before the obstacle's path at x = 5
    assert r.reason == "duration"


def test_flw_keeps_its_reference_line_past_a_step_in_the_wall() -> None:
    r = run_builtin("recess")
    sections = [d for _t, _s, _d, d in r.messages("FLW", "WALW") if d[:1] == b"\x00"]
    assert len(sections) == 2
    (a0, a1), (b0, b1) = [(p.get_u16(d, 1), p.get_u16(d, 3)) for d in sections]
    assert a0 == 80 and abs(a1 - 120) <= 3 and abs(b0 - a1) <= 1 and abs(b1 - 80) <= 3
    along = [q for q in r.poses() if 4.0 <= q.x <= 9.5]
    assert along and max(abs(q.y - 1.0) for q in along) < 0.04  # no swerve into the recess
    assert r.reason == "exit"


def test_flw_without_step_detection_swerves_into_the_recess() -> None:
    """Planted fault: with b1 disabled, FLW follows the recess and the line is lost."""
    r = run_builtin("recess", planted="[processes.FLW]\nparams = { step_cm = 1000 }")
    along = [q for q in r.poses() if 4.0 <= q.x <= 9.5]
    assert max(abs(q.y - 1.0) for q in along) >= 0.04


def test_cd_changes_the_heading_by_d_and_reports_finished() -> None:
    r = run_builtin("corridor")
    calls = [(t, p.get_s16(d, 1) / 10) for t, _s, _d, d in r.messages("FLW", "CD")]
    assert calls, "FLW never called CD although the robot starts off its reference line"
    t_call, d_deg = calls[0]
    assert d_deg < 0  # the robot starts too near the left wall: turn right, away from it
    to_leg = [d for t, _s, _d, d in r.messages("CD", "LEG") if t >= t_call][:4]
    assert [d[0] for d in to_leg] == [p.L_STOP, p.L_TURN, p.L_WALK, p.L_NOTIFY]
    assert p.get_s16(to_leg[1], 1) / 10 == d_deg
    straight = next(t for t, _s, _d, d in r.messages("LEG", "CD") if t > t_call)
    finished = next(d for t, _s, _d, d in r.messages("CD", "FLW") if t >= straight)
    assert finished == b""  # the null message
    before = [m for m in r.motions() if m.t <= t_call][-1]
    after = next(m for m in r.motions() if m.t > t_call and m.command == "straight")
    assert math.isclose(deg(after.theta - before.theta), d_deg, abs_tol=0.01)


def test_a_child_learns_its_parent_from_the_start_message() -> None:
    r = run_builtin("corridor")
    procs = {e.name: e for e in r.events if isinstance(e, Proc)}
    assert procs["WALW"].children == [("brain", 2), ("brain", 3)]
    assert procs["FLW"].children == [("brain", 4)]
    assert procs["FLW"].servers == [("sonar", 1)]
    # FLW's first report goes to the sender of its first start message.
    start = r.messages(dst="FLW")
    first = next(s for _t, s, _d, d in start if d == b"\x00")
    assert first == "WALW"
