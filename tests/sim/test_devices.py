"""The leg device stops at contact and the leg reports an abnormal stop; the sonar's echo time."""

from __future__ import annotations

import math

from tests.sim.helpers import run_scenario
from yamabico.sim.scenario import load_text
from yamabico.trace.events import Svc

INTO_THE_WALL = """
name = "bump"
[run]
duration_s = 20
[world]
walls = [[3, -1, 3, 1]]
[robot]
start = [0, 0, 0]
[[jobs]]
t_s = 0
process = "LEG"
data = [0, 0, 30]      # <0 v=30 cm/s>: walk straight, towards the wall
"""


def test_a_walk_into_a_wall_stops_at_contact_and_reports_abnormal() -> None:
    r = run_scenario(load_text(INTO_THE_WALL, "bump.toml"))
    contact = [m for m in r.motions() if m.command == "contact"]
    assert len(contact) == 1
    assert math.isclose(contact[0].x, 3.0 - 0.2, abs_tol=1e-6)  # touching, not through
    reports = [
        e
        for e in r.events
        if isinstance(e, Svc) and e.pu == "leg" and e.svc == "send" and e.args.get("key") == 1
    ]
    assert len(reports) == 1  # <1 k>: abnormal stop, to the sender of the command (here RCS)
    assert max(q.x for q in r.poses()) <= 2.8 + 1e-9


def test_sonar_echo_interrupt_comes_after_the_round_trip() -> None:
    r = run_scenario(
        load_text(
            INTO_THE_WALL.replace('process = "LEG"', 'process = "WALW"').replace(
                "data = [0, 0, 30]", "data = [0]"
            ),
            "bump.toml",
        ),
        duration_us=100_000,
    )
    fires = r.obs.of("/sim/sonar")
    assert fires
    for s in fires:
        expected = 23_324 if s.range is None else math.ceil(2 * s.range / 343 * 1e6)
        assert s.t_echo - s.t == expected
