"""Coverage: what a campaign put at risk, and what it never exercised."""

from __future__ import annotations

from yamabico.fuzz.coverage import AT_RISK, Coverage, at_risk
from yamabico.fuzz.ops import OpCompute, OpSend, OpSleep, OpWait
from yamabico.fuzz.scenario import FuzzScenario, ProcessSpec, PuSpec, build_machine
from yamabico.trace.events import Event
from yamabico.trace.sink import ListSink
from yamabico.verify import IDS

from .helpers import ping_pong


def events_of(scenario: FuzzScenario) -> list[Event]:
    sink = ListSink()
    build_machine(scenario, sink=sink).run(scenario.until_us)
    return sink.events


def test_every_invariant_has_a_definition_of_risk() -> None:
    assert set(AT_RISK) == set(IDS)


def test_a_lone_computing_process_risks_little() -> None:
    lone = FuzzScenario(
        pus=(PuSpec("pu0"),), processes=(ProcessSpec("pu0", 1, "a", 1, ops=(OpCompute(10),)),)
    )
    risk = at_risk(events_of(lone))
    assert "legal-transitions" in risk and "wait-by-svc" in risk
    for never in (
        "single-running",
        "priority-dispatch",
        "message-length",
        "buffers-freed",
        "exactly-once-delivery",
        "known-addressees",
        "hierarchy-acyclic",
        "no-self-wake",
    ):
        assert never not in risk


def test_two_processes_and_a_hierarchy_risk_more() -> None:
    risk = at_risk(events_of(ping_pong()))
    assert {
        "single-running",
        "priority-dispatch",
        "message-length",
        "buffers-freed",
        "exactly-once-delivery",
        "known-addressees",
        "hierarchy-acyclic",
        "no-self-wake",
    } <= risk


def test_coverage_adds_up_and_names_what_was_never_seen() -> None:
    cov = Coverage()
    sleeper = FuzzScenario(
        pus=(PuSpec("pu0"),),
        processes=(ProcessSpec("pu0", 1, "a", 1, ops=(OpSleep(10), OpWait())),),
    )
    cov.add(events_of(sleeper))
    assert cov.runs == 1
    assert "fault" in cov.kinds_never() and "link_tx" in cov.kinds_never()
    assert "ESELF" in cov.statuses_never() and "ok" not in cov.statuses_never()
    assert cov.svcs_never() == ["send", "compute", "io"]
    assert "hierarchy-acyclic" in cov.never_at_risk()
    selfish = FuzzScenario(
        pus=(PuSpec("pu0"),),
        processes=(ProcessSpec("pu0", 1, "a", 1, ops=(OpSend("self", 0, 0),)),),
    )
    cov.add(events_of(selfish))
    assert "ESELF" not in cov.statuses_never()
    assert cov.runs == 2 and cov.events > 0
