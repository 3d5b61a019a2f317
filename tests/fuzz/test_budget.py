"""Runs that do not end are failures: the event budget, the memory bound, the watchdog."""

from __future__ import annotations

from pathlib import Path

import pytest

from yamabico.fuzz.budget import (
    BudgetSink,
    ForwardingBudget,
    LivelockError,
    RunDidNotEnd,
    watchdog,
)
from yamabico.fuzz.campaign import RUN_ENDS, CampaignConfig, run_campaign, run_example
from yamabico.fuzz.counterexample import write_counterexample
from yamabico.fuzz.record import record_fuzz
from yamabico.fuzz.reproduce import reproduce
from yamabico.fuzz.scenario import to_toml
from yamabico.trace.events import MsgSend, RunEnd
from yamabico.trace.sink import ListSink

from .helpers import ping_pong, plant


def _end(seq: int) -> RunEnd:
    return RunEnd(seq=seq, t=0, pu="pu0", reason="idle", t_end=0)


def test_the_budget_sink_stops_the_event_after_the_budget() -> None:
    sink = BudgetSink(3)
    for seq in range(3):
        sink.emit(_end(seq))
    with pytest.raises(RunDidNotEnd, match="did not finish within 3 events: a livelock") as info:
        sink.emit(_end(3))
    assert info.value.seq == 3
    assert len(sink.events) == 3


def test_the_memory_bound_counts_message_bytes() -> None:
    big = MsgSend(
        seq=0, t=0, pu="p", msg=1, src_pu="p", src_pid=1, dst_pu="p", dst_pid=2, len=255,
        key=0, data="00" * 255, buf=1,
    )  # fmt: skip
    sink = BudgetSink(1000, max_bytes=2000)
    sink.emit(big)
    sink.emit(big)
    with pytest.raises(RunDidNotEnd, match="grew past 2000 bytes"):
        sink.emit(big)
    roomy = BudgetSink(1000, max_bytes=10_000)
    for _ in range(3):
        roomy.emit(big)  # the repaired bound: the same events fit
    assert len(roomy.events) == 3


def test_the_forwarding_budget_passes_events_on_within_the_budget() -> None:
    inner = ListSink()
    sink = ForwardingBudget(inner, 2)
    sink.emit(_end(0))
    sink.emit(_end(1))
    with pytest.raises(RunDidNotEnd):
        sink.emit(_end(2))
    assert [e.seq for e in inner.events] == [0, 1]


def test_the_watchdog_stops_a_loop_that_emits_nothing() -> None:
    with pytest.raises(RunDidNotEnd, match="processor time"), watchdog(0.05):
        while True:
            pass
    with watchdog(5.0):
        pass  # the repaired loop ends: nothing fires later
    assert True


def test_a_sane_run_ends_within_its_budget() -> None:
    assert run_example(ping_pong(), max_events=5000).ok


def test_a_run_past_its_budget_is_a_failure() -> None:
    out = run_example(ping_pong(), max_events=10)
    assert out.failed == [RUN_ENDS]
    assert "did not finish within 10 events" in out.reasons[0]


@pytest.mark.parametrize("campaign_seed", [0, 1])
def test_a_kernel_that_loops_within_an_instant_is_caught_and_shrunk(
    monkeypatch: pytest.MonkeyPatch, campaign_seed: int
) -> None:
    plant(monkeypatch, "equal-priority-preempts")
    result = run_campaign(CampaignConfig(examples=200, seed=campaign_seed, model=False))
    failure = result.failure
    assert failure is not None
    assert failure.failed == [RUN_ENDS]
    assert "a livelock?" in failure.reasons[0]
    assert len(failure.scenario.processes) <= 2  # two equal priorities are enough
    assert len(failure.events) == result.config.max_events  # the memory stayed bounded


def test_a_livelock_counterexample_is_written_and_reproduced(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    plant(monkeypatch, "equal-priority-preempts")
    result = run_campaign(CampaignConfig(examples=200, seed=0, max_events=300, model=False))
    assert result.failure is not None
    files = write_counterexample(result.failure.scenario, tmp_path, failed=(RUN_ENDS,))
    assert files.log.stat().st_size > 0
    again = reproduce(files.log)  # the re-run stops at the same budget, where the log ends
    assert again.identical, again.divergence


def test_recording_a_livelock_is_one_error_and_keeps_the_log(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import dataclasses

    text = to_toml(dataclasses.replace(ping_pong(), max_events=200))
    assert record_fuzz(text, 0, tmp_path / "sane.mcap").reason == "idle"
    plant(monkeypatch, "equal-priority-preempts")
    two_equal = text.replace("priority = 3", "priority = 1")  # child and low: equal now
    with pytest.raises(LivelockError, match="did not finish within 201 events") as info:
        record_fuzz(two_equal, 0, tmp_path / "loop.mcap")
    assert not (tmp_path / "loop.mcap").exists()  # not the run that was asked for
    (part,) = tmp_path.glob("loop.mcap.*.part")  # kept aside, as after any kernel bug
    assert part.stat().st_size > 0
    assert str(part) in str(info.value)


def test_the_budget_on_records_stops_where_the_budget_on_events_stops() -> None:
    from yamabico.fuzz.scenario import build_machine

    scenario = ping_pong()
    whole = ListSink()
    build_machine(scenario, sink=whole).run(scenario.until_us)
    batches = list(whole.batches())
    events = whole.events
    for limit in (1, 7, len(events) // 2, len(events) - 1):
        on_records, on_events = BudgetSink(limit), BudgetSink(limit)
        with pytest.raises(RunDidNotEnd) as got:
            for seq, records in batches:
                on_records.emit_batch(seq, list(records))
        with pytest.raises(RunDidNotEnd) as want:
            for e in events:
                on_events.emit(e)
        assert (
            (got.value.seq, got.value.t_us)
            == (want.value.seq, want.value.t_us)
            == (
                limit,
                events[limit].t,
            )
        )
        assert on_records.events == on_events.events == events[:limit]
    roomy = BudgetSink(len(events))  # the repaired budget: every event fits
    for seq, records in batches:
        roomy.emit_batch(seq, list(records))
    assert roomy.events == events
