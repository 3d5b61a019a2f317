"""Bugs no invariant sees: the reference model of the whole machine names the first
event where the kernel goes wrong, small, at two seeds."""

from __future__ import annotations

import pytest

from yamabico.fuzz.campaign import MODEL_AGREEMENT, CampaignConfig, run_campaign
from yamabico.fuzz.machine_model import MachineModel, first_difference, observe_machine
from yamabico.fuzz.model import OnePuModel
from yamabico.fuzz.scenario import to_toml
from yamabico.trace.sink import ListSink

from .helpers import MODEL_BUGS, ping_pong, plant

BUDGET = 200  # examples
FEW_PROCESSES = 3


@pytest.mark.parametrize("campaign_seed", [0, 1])
@pytest.mark.parametrize("bug", MODEL_BUGS)
def test_the_model_catches_the_planted_bug(
    monkeypatch: pytest.MonkeyPatch, bug: str, campaign_seed: int
) -> None:
    plant(monkeypatch, bug)
    result = run_campaign(CampaignConfig(examples=BUDGET, seed=campaign_seed))
    failure = result.failure
    assert failure is not None, f"{bug} was not caught in {BUDGET} examples"
    assert failure.failed in ([MODEL_AGREEMENT], ["known-addressees"]), failure.reasons
    assert len(failure.scenario.processes) <= FEW_PROCESSES, to_toml(failure.scenario)


def test_the_model_agrees_with_the_repaired_kernel_on_two_pus() -> None:
    from yamabico.fuzz.scenario import build_machine

    scenario = ping_pong()
    sink = ListSink()
    build_machine(scenario, sink=sink).run(scenario.until_us)
    assert first_difference(observe_machine(sink.events), MachineModel(scenario).run()) is None


def test_a_disagreement_names_the_pu_the_kind_and_the_first_differing_event(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from yamabico.fuzz.scenario import build_machine

    plant(monkeypatch, "link-time-ignores-bytes")
    scenario = ping_pong()
    sink = ListSink()
    build_machine(scenario, sink=sink).run(scenario.until_us)
    diff = first_difference(observe_machine(sink.events), MachineModel(scenario).run())
    assert diff is not None
    assert diff.startswith("pu") and "#" in diff and "kernel" in diff and "model" in diff


def test_the_two_models_agree_on_one_pu() -> None:
    from yamabico.fuzz.ops import OpAlarm, OpSend, OpSleep, OpWait
    from yamabico.fuzz.scenario import FuzzScenario, JobSpec, ProcessSpec, PuSpec

    one = FuzzScenario(
        pus=(PuSpec("pu0", 24),),
        processes=(
            ProcessSpec("pu0", 1, "a", 3, children=(("pu0", 2),), ops=(OpSend(("pu0", 2), 4, 0),)),
            ProcessSpec("pu0", 2, "b", 1, ops=(OpSleep(100), OpAlarm(50, 3, 1), OpWait())),
        ),
        jobs=(JobSpec(40, ("pu0", 2)),),
    )
    whole = MachineModel(one).run()["pu0"]
    single = OnePuModel(one).run()
    assert whole.states == single.states and whole.svcs == single.svcs
    assert whole.receives == single.receives and whole.buffers == single.buffers
