"""The reference model agrees with the kernel on generated one-PU machines, exactly."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings

from yamabico.fuzz.model import Observed, OnePuModel, observe
from yamabico.fuzz.ops import OpCompute, OpSend, OpSleep, OpWait
from yamabico.fuzz.scenario import (
    FuzzScenario,
    JobSpec,
    LinkSpec,
    ProcessSpec,
    PuSpec,
    build_machine,
)
from yamabico.fuzz.strategies import GenConfig, one_pu_machines
from yamabico.trace.sink import ListSink

from .helpers import plant_fifo_reversed


def kernel_observed(scenario: FuzzScenario) -> Observed:
    sink = ListSink()
    build_machine(scenario, sink=sink).run(scenario.until_us)
    return observe(sink.events)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(one_pu_machines(GenConfig(max_processes=4, max_ops=20)))
def test_the_model_predicts_the_kernel_exactly(scenario: FuzzScenario) -> None:
    assert kernel_observed(scenario) == OnePuModel(scenario).run()


def preemption_by_alarm() -> FuzzScenario:
    """Low computes; high sleeps and, woken by its alarm, preempts low mid-compute."""
    return FuzzScenario(
        pus=(PuSpec("pu0"),),
        processes=(
            ProcessSpec("pu0", 1, "low", 1, ops=(OpCompute(1000),)),
            ProcessSpec("pu0", 2, "high", 5, ops=(OpSleep(200), OpCompute(10))),
        ),
    )


def test_the_model_follows_the_papers_rules_on_a_hand_made_machine() -> None:
    obs = OnePuModel(preemption_by_alarm()).run()
    # Boot: both active; high (priority 5) dispatched first; it sleeps; low runs.
    assert [(pid, to, cause) for _, pid, _, to, cause in obs.states] == [
        (1, "active", "boot"),
        (2, "active", "boot"),
        (2, "running", "dispatch"),
        (2, "wait", "wait"),
        (1, "running", "dispatch"),
        (2, "active", "message"),  # the alarm (from RCS, pid 0) wakes high ...
        (1, "active", "preempt"),  # ... which preempts low at once
        (2, "running", "dispatch"),
        (2, "wait", "wait"),
        (1, "running", "dispatch"),
        (1, "wait", "wait"),
    ]
    assert [(src, dst) for _, _, src, dst, _ in obs.sends] == [(0, 2)]
    assert [kind for kind, _, _ in obs.buffers] == ["alloc", "free"]


def test_the_model_covers_one_pu_only() -> None:
    two = FuzzScenario(
        pus=(PuSpec("pu0"), PuSpec("pu1")),
        links=(LinkSpec("pu0", "pu1"),),
        processes=(ProcessSpec("pu0", 1, "a", 1),),
    )
    with pytest.raises(ValueError, match="one PU"):
        OnePuModel(two)


def test_the_model_disagrees_with_a_broken_kernel(monkeypatch: pytest.MonkeyPatch) -> None:
    three = FuzzScenario(
        pus=(PuSpec("pu0"),),
        processes=(
            ProcessSpec("pu0", 1, "a", 1, ops=(OpWait(), OpSend("sender", 1, 0))),
            ProcessSpec("pu0", 2, "b", 1, ops=(OpWait(),)),
            ProcessSpec("pu0", 3, "c", 1, ops=(OpWait(),)),
        ),
        jobs=(JobSpec(1000, ("pu0", 1), b"\x00"), JobSpec(1000, ("pu0", 2), b"\x00")),
    )
    model = OnePuModel(three).run()
    assert kernel_observed(three) == model
    plant_fifo_reversed(monkeypatch)
    broken = kernel_observed(three)
    assert broken.states != model.states
