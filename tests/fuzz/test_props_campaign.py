"""A property failing in a fuzz campaign is a counterexample, shrunk like an invariant's."""

from __future__ import annotations

from yamabico.fuzz.campaign import CampaignConfig, run_campaign, run_example
from yamabico.fuzz.scenario import total_ops
from yamabico.props import properties


def test_a_failing_property_is_a_shrunk_counterexample() -> None:
    props = tuple(properties("# id: few-messages\nglobally: at most 3 msg_send within 1 s"))
    result = run_campaign(CampaignConfig(examples=40, seed=0, props=props))
    failure = result.failure
    assert failure is not None and failure.failed == ["few-messages"]
    assert failure.reasons[0].startswith("few-messages: seq ")
    assert total_ops(failure.scenario) <= 6  # shrunk to a few sends
    # the same machine passes without the property, and with one that holds
    assert run_example(failure.scenario).ok
    holds = tuple(properties("# id: any\nglobally: no msg_send {len > 255}"))
    assert run_example(failure.scenario, props=holds).ok
