"""The sonar PU's moving/stationary discrimination and the relay demo's messages."""

from __future__ import annotations

from tests.sim.helpers import run_builtin
from yamabico.programs import protocol as p


def test_sonar_flags_the_crossing_obstacle_as_moving_and_walls_as_stationary() -> None:
    r = run_builtin("crossing")
    reports = [p.decode_report(d) for _t, _s, _d, d in r.messages("SONAR")]
    watches = [x for x in reports if x is not None and x.key == p.S_WATCH]
    assert watches and all(x.moving for x in watches)  # the obstacle jumped into the beam
    walls = run_builtin("dead-end")
    seen = [p.decode_report(d) for _t, _s, _d, d in walls.messages("SONAR", "WALW")]
    front = [x for x in seen if x is not None and x.key == p.S_WATCH]
    assert front and not any(x.moving for x in front)  # a wall comes nearer at walking speed


def test_relay_parent_drives_children_on_two_pus() -> None:
    r = run_builtin("relay")
    sent = {(s, d, data[:1]) for _t, s, d, data in r.messages("PARENT")}
    for kid in ("LOCAL", "REMOTE"):
        assert {(kid, b"\x00"), (kid, b"\x01"), (kid, b"\x02")} <= {(d, k) for _s, d, k in sent}
    ticks = r.messages("REMOTE", "PARENT")
    assert ticks and all(d[0] == 0 for *_x, d in ticks)
    assert any(type(e).__name__ == "LinkTx" for e in r.events)
    assert r.reason == "duration"
