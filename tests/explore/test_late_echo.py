"""WALW's sonar under a late echo: a planted assumption the default schedule passes.

The SONAR process is planted with the assumption that the echo of a firing always
comes back within its cycle (before its next cycle alarm): true with the nominal
round trip of the sound, false when the scenario declares ``echo_delay_us = [0,
300000]`` and the explorer takes the late bound once.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

import pytest

from yamabico.explore import Limits, dfs, shrink
from yamabico.explore.scenario import scenario_target
from yamabico.kernel import SVC, Context, Message
from yamabico.programs import protocol as p
from yamabico.programs import sonar
from yamabico.sim import build as wiring
from yamabico.sim.builtins import load
from yamabico.sim.scenario import load_text

TICK = 0xA0


def planted_sonar(ctx: Context) -> Generator[SVC, Any, None]:
    """SONAR, asserting that no two cycle alarms come without an echo between them."""
    gen = sonar(ctx)
    armed = False
    alarms = 0
    value: Any = None
    while True:
        value = yield gen.send(value)
        if isinstance(value, Message) and value.from_rcs and value.data:
            if value.data[0] == p.IRQ_ECHO:
                armed, alarms = True, 0
            elif value.data[0] == TICK and armed:
                alarms += 1
                assert alarms <= 1, "a cycle alarm came before the echo of the last firing"


@pytest.fixture
def planted(monkeypatch: pytest.MonkeyPatch) -> None:
    pu, pid, _program, children, servers = wiring.ROBOT["SONAR"]
    monkeypatch.setitem(wiring.ROBOT, "SONAR", (pu, pid, planted_sonar, children, servers))


def _scenario(delay: str) -> Any:
    text = load("maze").text.replace("duration_s = 900", "duration_s = 3")
    return load_text(text + f"\n[sonar]\necho_delay_us = {delay}\n", "late-echo.toml")


def test_a_late_echo_breaks_the_planted_sonar_within_two_deviations(planted: None) -> None:
    target = scenario_target(_scenario("[0, 300000]"), 0)
    default = dfs(target, Limits(max_deviations=0))
    assert default.runs == 1 and not default.failures  # the default schedule passes
    stats = dfs(target, Limits(max_deviations=2))
    assert stats.failures
    best, _ = shrink(target, stats.failures[0])
    assert best.failed == ("fault",)
    assert len(best.deviations) == 1
    ((i, _option),) = best.deviations
    assert best.labels[i] == "sonar echo delay"


def test_without_the_declared_range_nothing_fails(planted: None) -> None:
    stats = dfs(scenario_target(_scenario("0"), 0), Limits(max_deviations=2, max_runs=30))
    assert not stats.failures
