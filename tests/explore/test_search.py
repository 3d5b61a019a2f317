"""The explorer finds planted races that the default schedule passes; dfs, random, pct."""

from __future__ import annotations

import pytest

from tests.explore.races import answer_before_alarm, two_senders
from yamabico.explore.run import Target, run_once
from yamabico.explore.search import Limits, dfs, sample
from yamabico.explore.shrink import shrink


def _default_passes(target: Target) -> None:
    out = run_once(target, [], lambda c, i: 0)
    assert out.failed == ()
    assert out.deviations == ()


@pytest.mark.parametrize("make", [two_senders, answer_before_alarm])
def test_dfs_finds_a_planted_race_within_two_deviations(make: object) -> None:
    target = make()  # type: ignore[operator]
    _default_passes(target)
    stats = dfs(target, Limits(max_deviations=2))
    assert stats.failures, "the race was not found"
    best, _ = shrink(target, stats.failures[0])
    assert best.failed == ("fault",)
    assert len(best.deviations) == 1  # one choice away from the default
    assert "AssertionError" in best.detail


def test_dfs_with_no_deviation_runs_the_default_only() -> None:
    stats = dfs(two_senders(), Limits(max_deviations=0))
    assert stats.runs == 1
    assert not stats.failures
    assert stats.complete


def test_keep_going_counts_every_schedule() -> None:
    stats = dfs(two_senders(700), Limits(max_deviations=3, keep_going=True))
    assert stats.complete
    assert len(stats.final_states) == 2  # A's first, or B's first
    assert len(stats.failing_states) == 1
    assert len(stats.schedules) == stats.runs - stats.pruned


def test_max_runs_stops_an_exploration() -> None:
    stats = dfs(two_senders(700), Limits(max_deviations=3, max_runs=5, keep_going=True))
    assert stats.runs == 5
    assert not stats.complete


@pytest.mark.parametrize("strategy", ["random", "pct"])
def test_sampling_is_seeded_and_finds_the_race(strategy: str) -> None:
    limits = Limits(max_runs=60, keep_going=True, max_deviations=2)
    one = sample(two_senders(700), limits, seed=3, strategy=strategy)
    two = sample(two_senders(700), limits, seed=3, strategy=strategy)
    assert one.schedules == two.schedules
    assert one.runs == 60
    assert one.failures
