"""Bugs of several PUs, links and full pools: the campaign finds them, small, at two seeds."""

from __future__ import annotations

import pytest

from yamabico.fuzz.campaign import CampaignConfig, run_campaign
from yamabico.fuzz.scenario import to_toml

from .helpers import MACHINE_BUGS, plant

BUDGET = 200  # examples
FEW_PROCESSES = 3


@pytest.mark.parametrize("campaign_seed", [0, 2])
@pytest.mark.parametrize("bug", sorted(MACHINE_BUGS))
def test_the_campaign_catches_the_planted_machine_bug(
    monkeypatch: pytest.MonkeyPatch, bug: str, campaign_seed: int
) -> None:
    plant(monkeypatch, bug)
    result = run_campaign(CampaignConfig(examples=BUDGET, seed=campaign_seed, model=False))
    failure = result.failure
    assert failure is not None, f"{bug} was not caught in {BUDGET} examples"
    assert MACHINE_BUGS[bug] in failure.failed, failure.reasons
    assert len(failure.scenario.processes) <= FEW_PROCESSES, to_toml(failure.scenario)
    assert len(failure.scenario.pus) >= 2  # it needs a link


def test_the_repaired_kernel_produces_the_corners_of_several_pus() -> None:
    produced: set[str] = set()
    for campaign_seed in (0, 1):
        result = run_campaign(CampaignConfig(examples=BUDGET, seed=campaign_seed))
        assert result.ok, result.failure and result.failure.reasons
        produced |= set(result.coverage.situations)
        assert result.coverage.peak_pool > 0.9  # the target pushes pools to the brim
        assert result.coverage.most_held >= 3  # and lines on the links
    assert {
        "link-held-for-full-pool",
        "held-then-freed",
        "pool-exactly-full",
        "rcs-backlog",
        "two-rcs-at-one-instant",
        "alarm-at-delivery",
        "remote-message",
    } <= produced
