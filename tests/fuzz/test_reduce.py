"""The last reduction keeps a counterexample failing and leaves nothing it can remove."""

from __future__ import annotations

import dataclasses

from hypothesis import HealthCheck, given, settings

from yamabico.fuzz.ops import OpFault, OpSleep
from yamabico.fuzz.reduce import builds, candidates, reduce
from yamabico.fuzz.scenario import FuzzScenario, JobSpec, ProcessSpec
from yamabico.fuzz.strategies import machines

from .helpers import ping_pong


def _faults(s: FuzzScenario) -> list[str]:
    """A stand-in check: fails while some process still holds a fault op."""
    return ["planted"] if any(OpFault() in p.ops for p in s.processes) else []


def _bloated() -> FuzzScenario:
    base = ping_pong()
    first = base.processes[0]
    extra = tuple(
        ProcessSpec(first.pu, 50 + i, f"idle{i}", 0, ops=(OpSleep(10),)) for i in range(3)
    )
    faulty = dataclasses.replace(first, ops=(*first.ops, OpFault()), children=((first.pu, 50),))
    return dataclasses.replace(
        base,
        processes=(faulty, *base.processes[1:], *extra),
        jobs=(JobSpec(100, (first.pu, 51), b"\x00"),),
    )


def test_a_process_nothing_needs_is_removed_with_every_reference_to_it() -> None:
    small, runs = reduce(_bloated(), ["planted"], _faults)
    assert runs > 0
    assert [p.ops for p in small.processes] == [(OpFault(),)]
    assert small.jobs == () and small.processes[0].children == ()


def test_what_the_failure_needs_is_kept() -> None:
    bloated = _bloated()
    small, _ = reduce(bloated, ["planted"], _faults)
    assert _faults(small) == ["planted"]
    # A check that needs every process: nothing can go.
    everyone = len(bloated.processes)

    def needs_all(s: FuzzScenario) -> list[str]:
        return ["planted"] if len(s.processes) == everyone else []

    kept, _ = reduce(bloated, ["planted"], needs_all)
    assert len(kept.processes) == everyone


def test_a_different_failure_is_not_the_same_counterexample() -> None:
    def other_failure_once_smaller(s: FuzzScenario) -> list[str]:
        return ["planted"] if s == _bloated() else ["other"]

    small, _ = reduce(_bloated(), ["planted"], other_failure_once_smaller)
    assert small == _bloated()


def test_the_run_budget_bounds_the_reduction() -> None:
    calls: list[int] = []

    def counted(s: FuzzScenario) -> list[str]:
        calls.append(1)
        return _faults(s)

    reduce(_bloated(), ["planted"], counted, max_runs=3)
    assert len(calls) == 3


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(machines())
def test_the_result_is_one_minimal_and_the_same_every_time(scenario: FuzzScenario) -> None:
    def many_ops(s: FuzzScenario) -> list[str]:
        return ["big"] if sum(len(p.ops) for p in s.processes) >= 2 else []

    if not many_ops(scenario):
        return
    small, _ = reduce(scenario, ["big"], many_ops)
    assert many_ops(small) == ["big"]
    assert reduce(scenario, ["big"], many_ops)[0] == small
    assert not any(many_ops(c) == ["big"] for c in candidates(small) if builds(c))
