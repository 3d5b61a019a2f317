"""Proof that the campaign finds kernel bugs: plant one at a time, fuzz a little, catch it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from yamabico.fuzz.campaign import MODEL_AGREEMENT, CampaignConfig, run_campaign
from yamabico.fuzz.counterexample import counterexample_name
from yamabico.fuzz.scenario import to_toml

from .helpers import BUGS, plant, plant_fifo_reversed

BUDGET = 200  # examples: each bug must show long before
FOUND_WITHIN = 60  # examples
FEW_PROCESSES = 3


@pytest.mark.parametrize("campaign_seed", [0, 1])
@pytest.mark.parametrize("bug", sorted(BUGS))
def test_a_small_budget_catches_the_planted_bug(
    monkeypatch: pytest.MonkeyPatch, bug: str, campaign_seed: int
) -> None:
    plant(monkeypatch, bug)
    # Without the reference model: the verifier's invariants alone must catch it.
    result = run_campaign(CampaignConfig(examples=BUDGET, seed=campaign_seed, model=False))
    failure = result.failure
    assert failure is not None, f"{bug} was not caught in {BUDGET} examples"
    assert BUGS[bug] in failure.failed, failure.reasons
    assert result.found_at is not None and result.found_at <= FOUND_WITHIN
    assert len(failure.scenario.processes) <= FEW_PROCESSES, to_toml(failure.scenario)


def test_the_repaired_kernel_passes_the_same_campaign() -> None:
    result = run_campaign(CampaignConfig(examples=BUDGET, seed=0))
    assert result.ok, result.failure and result.failure.reasons
    assert result.examples == BUDGET
    assert result.coverage.kinds_never() == []
    assert result.coverage.never_at_risk(result.config.invariants) == []


def test_the_reference_model_catches_what_no_invariant_sees(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # "Equal priorities in the order they became active" is not an invariant of the
    # verifier; only the comparison with the model can see it broken.
    plant_fifo_reversed(monkeypatch)
    result = run_campaign(CampaignConfig(examples=BUDGET, seed=0))
    assert result.failure is not None
    assert result.failure.failed == [MODEL_AGREEMENT]
    without_model = run_campaign(CampaignConfig(examples=BUDGET, seed=0, model=False))
    assert without_model.ok


def test_the_same_seed_gives_the_same_campaign(monkeypatch: pytest.MonkeyPatch) -> None:
    plant(monkeypatch, "send-to-self-accepted")
    first = run_campaign(CampaignConfig(examples=BUDGET, seed=3))
    second = run_campaign(CampaignConfig(examples=BUDGET, seed=3))
    assert first.failure is not None and second.failure is not None
    assert first.found_at == second.found_at
    assert first.shrinks == second.shrinks
    assert to_toml(first.failure.scenario) == to_toml(second.failure.scenario)
    assert first.failure.events == second.failure.events


def test_different_seeds_give_different_campaigns() -> None:
    a = run_campaign(CampaignConfig(examples=30, seed=1))
    b = run_campaign(CampaignConfig(examples=30, seed=2))
    assert a.coverage.events != b.coverage.events or a.coverage.svcs != b.coverage.svcs


def test_the_command_and_the_test_suite_run_the_same_campaign(tmp_path: Path) -> None:
    # A fresh interpreter loads far fewer modules than this test session: the
    # campaign must not depend on what is loaded (nor on the suite's settings).
    bug = "send-to-self-accepted"
    code = (
        "import sys, pytest\n"
        "from tests.fuzz.helpers import plant\n"
        f"plant(pytest.MonkeyPatch(), {bug!r})\n"
        "from yamabico.cli import main\n"
        "main(sys.argv[1:])\n"
    )
    args = ["fuzz", "--quiet", "--seed", "3", "--out", str(tmp_path)]
    root = Path(__file__).resolve().parents[2]
    done = subprocess.run([sys.executable, "-c", code, *args], cwd=root, capture_output=True)
    assert done.returncode == 1, done.stderr
    (written,) = tmp_path.glob("counterexample-*.mcap")
    with pytest.MonkeyPatch.context() as mp:
        plant(mp, bug)
        here = run_campaign(CampaignConfig(seed=3))
    assert here.failure is not None
    assert written.stem == counterexample_name(here.failure.scenario)
