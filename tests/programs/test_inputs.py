"""Input messages the paper lists, honoured whatever the process is doing.

WALW's ``<2 t>`` (designate cycle time) reaches FLW while the robot walks, not
only while WALW waits; FLW, stopped while its child CD is turning, stops CD
(CD's inputs are ``<0 d>`` start and ``<1>`` stop).
"""

from __future__ import annotations

import itertools

from tests.sim.helpers import Result, deg, run_scenario
from yamabico.programs import protocol as p
from yamabico.sim import builtins
from yamabico.sim.scenario import load_text

US = 1_000_000


def corridor(*jobs: tuple[float, str, str]) -> Result:
    """The corridor built-in with WALW started at 0 s and these (t_s, process, hex) jobs."""
    text = builtins.text("corridor") + '\n[[jobs]]\nt_s = 0\nprocess = "WALW"\ndata = "00"\n'
    for t_s, process, data in jobs:
        text += f'\n[[jobs]]\nt_s = {t_s}\nprocess = "{process}"\ndata = "{data}"\n'
    return run_scenario(load_text(text, "corridor with jobs"))


def report_gaps_ms(result: Result, after_us: int) -> list[float]:
    """The time between SONAR's successive periodic reports to FLW after ``after_us`` [ms]."""
    times = [
        t
        for t, _s, _d, d in result.messages("SONAR", "FLW")
        if t > after_us and d[:1] == bytes([p.S_START])
    ]
    return [(b - a) / 1000 for a, b in itertools.pairwise(times)]


def test_walw_passes_designate_cycle_time_to_flw_while_walking() -> None:
    r = corridor((6.0, "WALW", "020064"))  # <2 100>: a 100 ms cycle, sent during the walk
    (job,) = [t for t, _s, _d, d in r.messages("RCS", "WALW") if d[:1] == b"\x02"]
    started = [t for t, _s, _d, d in r.messages("WALW", "FLW") if d == b"\x00"]
    assert started and started[0] < job  # WALW is walking when <2 t> comes
    forwarded = [
        (t, d) for t, _s, _d, d in r.messages("WALW", "FLW") if t >= job and d[:1] == b"\x03"
    ]
    assert [d for _t, d in forwarded] == [b"\x03" + p.u16(100)]  # <3 t> to FLW
    to_sonar = [d for t, _s, _d, d in r.messages("FLW", "SONAR") if t >= forwarded[0][0]]
    assert to_sonar[0] == bytes([p.S_CYCLE]) + p.u16(100)  # FLW designates the sonar's cycle
    before = report_gaps_ms(r, started[0])[:10]
    assert before and all(abs(g - 200) < 25 for g in before)  # the standard 200 ms cycle
    after = report_gaps_ms(r, job + 500_000)[:10]
    assert after and all(abs(g - 100) < 20 for g in after)  # FLW's readings come every 100 ms
    assert r.reason == "exit" and r.min_clearance() > 0.75


def test_walw_still_passes_designate_cycle_time_while_waiting() -> None:
    r = corridor((5.0, "WALW", "01"), (6.0, "WALW", "020064"))  # stopped (e1), then <2 100>
    forwarded = [d for t, _s, _d, d in r.messages("WALW", "FLW") if t >= 6 * US]
    assert forwarded == [b"\x03" + p.u16(100)]


def first_curve(result: Result) -> tuple[int, int]:
    """When FLW first called CD and when CD reported finished [us]."""
    (t_call, _s, _d, _data) = result.messages("FLW", "CD")[0]
    t_done = next(t for t, _s, _d, d in result.messages("CD", "FLW") if t > t_call)
    return t_call, t_done


def test_flw_stopped_during_a_curve_stops_cd_and_the_robot_stands_at_its_end() -> None:
    t_call, t_done = first_curve(corridor())  # FLW steers at about 3.38 s, CD done at 3.54 s
    t_stop = (t_call + t_done) // 2
    r = corridor((t_stop / US, "FLW", "01"))  # a job stops FLW half way along the curve
    assert first_curve(r)[0] == t_call
    after = [(t, s, d, data) for t, s, d, data in r.messages() if t >= t_stop]
    flw_out = [(d, data) for _t, s, d, data in after if s == "FLW"]
    assert flw_out[:2] == [("SONAR", bytes([p.S_STOP])), ("CD", b"\x01")]  # <1> stop to CD
    straight = next(t for t, s, d, data in after if (s, d, data) == ("LEG", "CD", b"\x02"))
    cd_out = [(d, data) for t, s, d, data in after if s == "CD" and t >= straight]
    assert cd_out == [("LEG", bytes([p.L_STOP])), ("FLW", b"")]  # halt, then "finished"
    (answer,) = [data for _t, s, d, data in after if (s, d) == ("FLW", "WALW")]
    assert answer[:1] == b"\x03"  # <3 psi> to the parent once the curve is done
    # The curve was let finish: the heading changed by exactly d, then the robot stood still.
    d_deg = p.get_s16(r.messages("FLW", "CD")[0][3], 1) / 10
    turn = next(m for m in r.motions() if m.t > t_call and m.command == "turn")
    halt = next(m for m in r.motions() if m.t > straight and m.command == "halt")
    assert abs(deg(halt.theta - turn.theta) - d_deg) < 0.01
    still = [(q.x, q.y) for q in r.poses() if q.t > halt.t]
    assert len(set(still)) == 1 and r.reason == "duration"


def test_walw_stopped_during_a_curve_stops_flw_and_flw_stops_cd() -> None:
    t_call, t_done = first_curve(corridor())
    t_stop = (t_call + t_done) // 2
    r = corridor((t_stop / US, "WALW", "01"))  # e1 half way along FLW's curve
    chain = [(s, d, data) for t, s, d, data in r.messages() if t >= t_stop and data[:1] == b"\x01"]
    assert ("WALW", "FLW", b"\x01") in chain and ("FLW", "CD", b"\x01") in chain
    assert chain.index(("WALW", "FLW", b"\x01")) < chain.index(("FLW", "CD", b"\x01"))
