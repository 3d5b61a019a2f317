"""Recording: every built-in records a complete log that obeys the kernel rules; same bytes."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from yamabico.sim import builtins
from yamabico.sim.recording import record
from yamabico.trace.events import RunEnd
from yamabico.trace.reader import open_log
from yamabico.verify.api import verify_log


@pytest.mark.parametrize("name", builtins.names())
def test_every_built_in_records_and_obeys_the_kernel_rules(name: str, tmp_path: Path) -> None:
    path = tmp_path / f"{name}.mcap"
    summary = record(builtins.load(name), 0, path)
    assert summary.events > 0 and summary.messages > 0
    with open_log(path) as log:
        assert log.metadata["scenario"] == name
        assert log.scenario_text == builtins.text(name)
        topics = {topic for topic, _t, _o in log.channel_messages(["/sim/world", "/sim/pose"])}
        events = list(log.events())
        assert log.complete
    assert isinstance(events[-1], RunEnd)
    assert events[-1].reason == ("duration" if name in ("crossing", "relay", "stop") else "exit")
    if name != "relay":
        assert topics == {"/sim/world", "/sim/pose"}
    report = verify_log(path)
    assert report.ok, report


def test_same_scenario_and_seed_same_bytes(tmp_path: Path) -> None:
    a, b, c = tmp_path / "a.mcap", tmp_path / "b.mcap", tmp_path / "c.mcap"
    record(builtins.load("l-corner"), 3, a)
    record(builtins.load("l-corner"), 3, b)
    record(builtins.load("l-corner"), 4, c)
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() != c.read_bytes()


def test_sigint_finishes_the_file_as_interrupted(tmp_path: Path) -> None:
    path = tmp_path / "i.mcap"

    def interrupt(t_us: int) -> None:
        if t_us == 5_000_000:
            os.kill(os.getpid(), signal.SIGINT)

    summary = record(builtins.load("maze"), 0, path, on_progress=interrupt)
    assert summary.reason == "interrupted"
    with open_log(path) as log:
        last = list(log.events())[-1]
        assert log.complete
    assert last.reason == "interrupted"  # type: ignore[union-attr]
