"""Counterexamples on disk: a self-contained log plus its scenario, under a stable name."""

from __future__ import annotations

from pathlib import Path

import pytest

from yamabico.fuzz.campaign import CampaignConfig, run_campaign
from yamabico.fuzz.counterexample import counterexample_name, write_counterexample
from yamabico.fuzz.reproduce import reproduce
from yamabico.fuzz.scenario import parse_scenario
from yamabico.trace.reader import open_log
from yamabico.verify import verify_log

from .helpers import ping_pong, plant


def test_the_name_depends_on_the_machine_only() -> None:
    a = ping_pong()
    assert counterexample_name(a) == counterexample_name(a.renamed("other"))
    assert counterexample_name(a) != counterexample_name(
        a.renamed("x").__class__(pus=a.pus, processes=a.processes[:1], links=a.links)
    )
    assert len(counterexample_name(a)) == len("counterexample-") + 12


def test_the_log_carries_the_scenario_that_rebuilds_it(tmp_path: Path) -> None:
    files = write_counterexample(ping_pong(), tmp_path, failed=("x",), campaign_seed=4)
    assert files.log.exists() and files.scenario.exists()
    assert files.log.name == files.name + ".mcap"
    with open_log(files.log) as log:
        assert log.scenario_text == files.scenario.read_text()
        assert log.metadata["scenario"] == files.name
        assert log.metadata["fuzz_seed"] == "4"
        assert log.metadata["failed"] == "x"
        assert sum(1 for _ in log.events()) > 30
        assert log.complete
    assert parse_scenario(files.scenario.read_text()).name == files.name
    assert reproduce(files.log).identical
    assert [cmd for _, cmd in files.commands()] == [
        f"yamabico replay {files.log}",
        f"yamabico verify {files.log}",
        f"yamabico reproduce {files.log}",
    ]
    failing = write_counterexample(ping_pong(), tmp_path, failed=("buffers-freed", "kernel-error"))
    assert failing.commands()[1] == ("audit", f"yamabico verify {files.log} --only buffers-freed")


def test_a_shrunk_failure_written_out_still_fails_the_audit(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    plant(monkeypatch, "send-to-self-accepted")
    result = run_campaign(CampaignConfig(examples=50, seed=0))
    assert result.failure is not None
    files = write_counterexample(result.failure.scenario, tmp_path)
    report = verify_log(files.log)
    assert "no-self-wake" in report.failed
    # The same bug, the same re-run: identical. Repaired: the re-run diverges.
    assert reproduce(files.log).identical
    monkeypatch.undo()
    assert not reproduce(files.log).identical
