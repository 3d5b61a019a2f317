"""``yamabico explore`` stopped by Ctrl-C saves its progress; ``--resume`` goes on from it
and finds what one uninterrupted exploration finds; a save is never replaced unasked."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from tests.cli.test_explore_cli import run_main
from yamabico.explore.checkpoint import SUFFIX, Checkpointer
from yamabico.explore.search import Progress

#: What a summary says of what was found (not how long it took nor in how many units).
FOUND = ("runs", "pruned", "schedules", "final_states", "failures", "complete", "stopped_by",
         "run_end", "transitions", "choice_points", "counterexample")  # fmt: skip


def _interrupt_after(monkeypatch: pytest.MonkeyPatch, rounds: int) -> None:
    """Ctrl-C once the exploration has reported ``rounds`` rounds of progress."""
    offer = Checkpointer.offer
    seen: list[int] = []

    def offer_then_interrupt(self: Checkpointer, progress: Progress) -> None:
        offer(self, progress)
        seen.append(progress.runs)
        if len(seen) == rounds:
            raise KeyboardInterrupt

    monkeypatch.setattr(Checkpointer, "offer", offer_then_interrupt)


def _found(out: str) -> dict[str, Any]:
    summary = json.loads(out)
    return {k: summary[k] for k in FOUND}


@pytest.mark.parametrize(
    "how",
    [
        ["--strategy", "random", "--max-runs", "150", "--seed", "4"],
        ["--max-deviations", "3"],
    ],
)
def test_an_interrupted_exploration_resumes_where_it_stopped(
    how: list[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    args = ["explore", "relay", "--duration", "1", *how, "--json"]
    code, out, _ = run_main([*args, "--out", str(tmp_path / "whole")], capsys)
    assert code == 0
    whole = _found(out)

    out_dir = tmp_path / "cut"
    run = [*args, "--out", str(out_dir), "--save-every", "1e-6"]
    with monkeypatch.context() as m:
        _interrupt_after(m, 2)
        code, out, err = run_main(run, capsys)
    assert code == 130 and out == ""
    saved = sorted(out_dir.glob(f"*{SUFFIX}"))
    assert len(saved) == 1
    assert f"runs saved in {saved[0]}; the same command with --resume goes on" in err

    # Without --resume the save is not explored over.
    code, out, err = run_main(run, capsys)
    assert (code, out) == (2, "") and err.count("\n") == 1
    assert "--resume goes on from there, --force explores from the start" in err
    assert saved[0].is_file()

    code, out, _ = run_main([*run, "--resume"], capsys)
    assert code == 0
    assert _found(out) == whole  # what one pass finds, though it ran in two
    assert not saved[0].exists()  # the exploration ended: its row is in the ledger


def test_a_save_of_other_code_is_refused_unless_forced(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    run = ["explore", "relay", "--duration", "1", "--strategy", "random", "--max-runs", "40",
           "--out", str(tmp_path), "--save-every", "1e-6", "--json"]  # fmt: skip
    with monkeypatch.context() as m:
        _interrupt_after(m, 1)
        code, _, _ = run_main(run, capsys)
    assert code == 130
    with monkeypatch.context() as m:
        m.setattr("yamabico.fleet.ledger.source_commit", lambda: "f" * 40)
        code, out, err = run_main([*run, "--resume"], capsys)
        assert (code, out) == (2, "") and err.count("\n") == 1
        assert "was saved by other code" in err
        code, out, _ = run_main([*run, "--resume", "--force"], capsys)
    assert code == 0 and json.loads(out)["runs"] == 40  # explored from the start
    assert not list(tmp_path.glob(f"*{SUFFIX}"))


def test_a_short_exploration_saves_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = ["explore", "relay", "--duration", "1", "--max-deviations", "1", "--out", str(tmp_path)]
    code, _, _ = run_main(run, capsys)
    assert code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ledger.sqlite"]


def test_a_real_ctrl_c_saves_the_exploration(tmp_path: Path) -> None:
    """The whole path of a Ctrl-C: the signal, click's abort, the save, exit 130."""
    args = [sys.executable, "-m", "yamabico", "explore", "relay", "--duration", "1",
            "--strategy", "random", "--max-runs", "100000", "--out", str(tmp_path),
            "--save-every", "0.05"]  # fmt: skip
    proc = subprocess.Popen(
        args,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 60
        while not list(tmp_path.glob(f"*{SUFFIX}")) and proc.poll() is None:
            assert time.monotonic() < deadline, "no progress saved within 60 s"
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert out == "" and "runs saved in" in err and "Traceback" not in err
    (saved,) = tmp_path.glob(f"*{SUFFIX}")
    assert saved.stat().st_size > 0
    assert not list(tmp_path.glob("*.part"))  # each save renamed into place


@pytest.mark.parametrize("every", ["0", "-1", "soon"])
def test_a_bad_save_interval_is_one_error_line(
    every: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = ["explore", "relay", "--out", str(tmp_path), "--save-every", every]
    code, out, err = run_main(run, capsys)
    assert (code, out) == (2, "") and err.startswith("error: ") and err.count("\n") == 1
    assert "--save-every" in err
    assert not tmp_path.exists() or not any(tmp_path.iterdir())  # nothing run, nothing written
