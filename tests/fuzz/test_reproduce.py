"""reproduce(): re-run a log's scenario and seed, compare event by event."""

from __future__ import annotations

from pathlib import Path

import msgspec
import pytest

from yamabico.fuzz.campaign import KERNEL_ERROR, CampaignConfig, run_campaign
from yamabico.fuzz.counterexample import write_counterexample
from yamabico.fuzz.reproduce import NoScenarioError, reproduce
from yamabico.trace.events import MsgSend, RunEnd, State
from yamabico.trace.writer import McapWriter

from .helpers import ping_pong, plant, rewrite_log


@pytest.fixture
def log(tmp_path: Path) -> Path:
    return write_counterexample(ping_pong(), tmp_path / "ce").log


def test_an_untouched_log_reproduces_identically(log: Path) -> None:
    result = reproduce(log)
    assert result.identical
    assert result.divergence is None
    assert result.compared > 30
    assert result.seed == 0


def test_one_altered_event_diverges_at_its_seq(log: Path, tmp_path: Path) -> None:
    target: list[int] = []

    def alter(ev: object) -> object:
        if isinstance(ev, MsgSend) and not target:
            target.append(ev.seq)
            return msgspec.structs.replace(ev, data="ff" * ev.len)
        return ev

    edited = tmp_path / "edited.mcap"
    rewrite_log(log, edited, alter)
    result = reproduce(edited)
    d = result.divergence
    assert d is not None and d.seq == target[0]
    assert result.compared == target[0]
    assert isinstance(d.recorded, MsgSend) and isinstance(d.rerun, MsgSend)
    assert d.recorded.data != d.rerun.data


def test_a_log_that_stops_before_run_end_is_compared_up_to_where_it_ends(
    log: Path, tmp_path: Path
) -> None:
    # (an incomplete log holds no more to compare: identical up to its last event)
    short = tmp_path / "short.mcap"
    rewrite_log(log, short, lambda ev: ev if ev.seq < 10 else None)
    result = reproduce(short)
    assert result.divergence is None and result.compared == 10 and result.last_seq == 9
    assert result.cut is not None and "not run_end" in result.cut


def test_a_log_with_events_past_the_rerun_diverges_too(log: Path, tmp_path: Path) -> None:
    longer = tmp_path / "longer.mcap"

    def alter(ev: object) -> object:
        if isinstance(ev, RunEnd):
            return msgspec.structs.replace(ev, reason="max_events")  # the re-run says "idle"
        return ev

    rewrite_log(log, longer, alter)
    d = reproduce(longer).divergence
    assert d is not None and isinstance(d.recorded, RunEnd) and isinstance(d.rerun, RunEnd)


def test_an_interrupted_log_reproduces_up_to_its_interruption(log: Path, tmp_path: Path) -> None:
    from yamabico.trace.reader import open_log

    stopped = tmp_path / "stopped.mcap"
    with (
        open_log(log) as src,
        McapWriter(stopped, scenario_name="x", scenario_text=src.scenario_text, seed=0) as w,
    ):
        for ev in src.events():
            if ev.seq < 20:
                w.emit(ev)
        w.finish_interrupted()
    result = reproduce(stopped)
    assert result.identical and result.interrupted and result.compared == 20


def test_a_log_without_a_scenario_cannot_be_reproduced(tmp_path: Path) -> None:
    bare = tmp_path / "bare.mcap"
    with McapWriter(bare, scenario_name="none", seed=0) as w:
        w.emit(RunEnd(seq=0, t=0, pu="pu0", reason="idle", t_end=0))
    with pytest.raises(NoScenarioError, match="no scenario"):
        reproduce(bare)


def test_a_state_event_altered_is_found_too(log: Path, tmp_path: Path) -> None:
    target: list[int] = []

    def alter(ev: object) -> object:
        if isinstance(ev, State) and ev.cause == "dispatch" and ev.seq > 10 and not target:
            target.append(ev.seq)
            return msgspec.structs.replace(ev, pid=ev.pid + 1)
        return ev

    edited = tmp_path / "edited.mcap"
    rewrite_log(log, edited, alter)
    d = reproduce(edited).divergence
    assert d is not None and d.seq == target[0]


def test_a_kernel_crash_recorded_reproduces_as_the_same_crash(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    plant(monkeypatch, "message-delivered-twice")  # the second wait frees a buffer twice
    result = run_campaign(CampaignConfig(examples=50, seed=0, model=False))
    assert result.failure is not None and KERNEL_ERROR in result.failure.failed
    files = write_counterexample(result.failure.scenario, tmp_path)
    again = reproduce(files.log)
    assert again.identical and again.crash is not None and "KeyError" in again.crash
    monkeypatch.undo()  # repaired: the re-run goes past the point where the log ends
    fixed = reproduce(files.log)
    assert not fixed.identical
