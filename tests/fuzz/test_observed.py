"""What the campaign reads from the kernel's records is what it would read from its events:
the observations compared with the model, and the survey of situations."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings

from yamabico.fuzz.budget import BudgetSink
from yamabico.fuzz.observed import observe_machine, observe_records
from yamabico.fuzz.scenario import FuzzScenario, build_machine
from yamabico.fuzz.situations import survey
from yamabico.fuzz.situations_records import survey_records
from yamabico.fuzz.strategies import GenConfig, machines

from .helpers import ping_pong


def _run(scenario: FuzzScenario) -> BudgetSink:
    sink = BudgetSink(20_000)
    build_machine(scenario, sink=sink).run(scenario.until_us)
    return sink


def test_the_records_give_the_events_observations_on_two_pus() -> None:
    sink = _run(ping_pong())
    seen = observe_records(sink.batches())
    assert seen == observe_machine(sink.events)
    assert seen["pu0"].links and seen["pu1"].sends  # a message crossed and was answered


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(machines(GenConfig(max_processes=4, max_ops=20)))
def test_the_records_give_the_events_observations(scenario: FuzzScenario) -> None:
    sink = _run(scenario)
    assert observe_records(sink.batches()) == observe_machine(sink.events)


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(machines(GenConfig(max_processes=4, max_ops=20)))
def test_the_records_give_the_events_survey(scenario: FuzzScenario) -> None:
    sink = _run(scenario)
    assert survey_records(scenario, sink.batches()) == survey(scenario, sink.events)


def test_the_records_give_the_events_survey_of_a_remote_reply() -> None:
    scenario = ping_pong()
    sink = _run(scenario)
    seen = survey_records(scenario, sink.batches())
    assert seen == survey(scenario, sink.events)
    assert {"remote-message", "remote-reply"} <= seen.situations
