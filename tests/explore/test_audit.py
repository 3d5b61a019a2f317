"""A child's audit from its parent's verifier state is the audit of its whole run.

``yamabico.explore.audit`` feeds the verifier a run's events from a copy of the
state its parent reached at the branch point; the report must be the report of
``verify`` over the whole run, a planted fault after the branch point included, and
an exploration must find the same with the copies as without.
"""

from __future__ import annotations

from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.explore.races import answer_before_alarm, two_senders
from yamabico.explore import audit as audit_mod
from yamabico.explore import units
from yamabico.explore.audit import Snapshot, audit, events_from
from yamabico.explore.scenario import scenario_target
from yamabico.explore.search import Limits, dfs
from yamabico.fuzz.scenario import FuzzScenario, build_machine
from yamabico.fuzz.strategies import GenConfig, machines
from yamabico.kernel.choice import ScheduleChooser
from yamabico.sim.builtins import load
from yamabico.trace.events import Event
from yamabico.trace.sink import ListSink
from yamabico.verify import verify

SMALL = GenConfig(max_pus=3, max_processes=4, max_ops=8, max_jobs=2)


def _events(scenario: FuzzScenario) -> tuple[list[tuple[int, list[Any]]], list[Event]]:
    sink = ListSink()
    m = build_machine(scenario, seed=0, sink=sink)
    m.chooser = ScheduleChooser(())
    m.run(20_000, max_events=5_000)
    batches = list(sink.batches())
    return batches, events_from(batches, 0)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(machines(SMALL), st.data())
def test_an_audit_from_a_copy_is_the_audit_of_the_whole_run(
    scenario: FuzzScenario, data: st.DataObject
) -> None:
    batches, events = _events(scenario)
    whole = verify(events).to_dict()
    marks = sorted(data.draw(st.sets(st.integers(0, len(events)), max_size=4)))
    report, copies = audit(events, None, marks)
    assert report.to_dict() == whole
    for mark in marks:
        assert events_from(batches, mark) == events[mark:]
        child, _ = audit(events[mark:], Snapshot(mark, copies[mark], 2), [])
        assert child.to_dict() == whole
        again, _ = audit(events[mark:], Snapshot(mark, copies[mark], 1), [])
        assert again.to_dict() == whole  # the first child took a copy, not the state


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(machines(SMALL), st.data())
def test_a_fault_after_the_branch_point_is_found_from_the_copy(
    scenario: FuzzScenario, data: st.DataObject
) -> None:
    _, events = _events(scenario)
    mark = data.draw(st.integers(0, len(events) - 1))
    dropped = data.draw(st.integers(mark, len(events) - 1))
    planted = events[:dropped] + events[dropped + 1 :]  # one event lost after the mark
    _, copies = audit(events, None, [mark])
    child, _ = audit(planted[mark:], Snapshot(mark, copies[mark], 1), [])
    assert not child.ok
    assert child.to_dict() == verify(planted).to_dict()
    _, copies = audit(events, None, [mark])
    repaired, _ = audit(events[mark:], Snapshot(mark, copies[mark], 1), [])
    assert repaired.ok == verify(events).ok


@pytest.mark.parametrize(
    "target",
    [two_senders(), answer_before_alarm(), scenario_target(load("relay"), 0, 3_000_000)],
    ids=["two-senders", "answer-before-alarm", "relay"],
)
def test_an_exploration_finds_the_same_with_copies(
    target: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    limits = Limits(max_deviations=2, max_runs=60, keep_going=True)
    monkeypatch.setattr(units, "MIN_SHARED", 1 << 40)  # no copy
    without = dfs(target, limits)
    taken: list[int] = []
    take = audit_mod.Snapshot.take

    def counted(self: Snapshot) -> Any:
        taken.append(self.mark)
        return take(self)

    monkeypatch.setattr(units, "MIN_SHARED", 1)  # a copy at every branch point
    monkeypatch.setattr(audit_mod.Snapshot, "take", counted)
    with_copies = dfs(target, limits)
    assert taken  # the children were audited from their parents' states
    assert with_copies.found() == without.found()
    unbounded = Limits(max_deviations=None, max_runs=60, keep_going=True)  # sleep sets
    reduced_with_copies = dfs(target, unbounded)
    monkeypatch.setattr(units, "MIN_SHARED", 1 << 40)
    assert reduced_with_copies.found() == dfs(target, unbounded).found()
