"""``--workers``/``--resume``/``yamabico ledger``/``verify --jsonl``: the same campaign and
the same verdicts on any number of workers, a ledger row per slice, resumable."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from tests.cli.test_verify_cli import run, write
from tests.fuzz.helpers import plant
from tests.verify.builder import baseline, find, replace


def fuzz_json(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, dict[str, Any]]:
    code, out, _ = run(["fuzz", "--json", *args], capsys)
    obj = json.loads(out)
    del obj["elapsed_s"]
    return code, obj


def ledger_rows(path: Path, capsys: pytest.CaptureFixture[str]) -> list[dict[str, Any]]:
    code, out, _ = run(["ledger", str(path), "--json"], capsys)
    assert code in (0, 1)
    rows: list[dict[str, Any]] = json.loads(out)["rows"]
    for r in rows:
        del r["duration_s"]  # measured
    return rows


def test_two_workers_give_the_campaign_and_the_ledger_rows_of_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    got = {}
    for n in ("1", "2"):
        out = tmp_path / n
        code, obj = fuzz_json(["--examples", "110", "--workers", n, "--out", str(out)], capsys)
        assert code == 0
        assert obj.pop("ledger") == str(out / "ledger.sqlite")
        got[n] = (obj, ledger_rows(out / "ledger.sqlite", capsys))
    assert got["1"] == got["2"]
    rows = got["1"][1]
    assert [r["runs"] for r in rows] == [50, 50, 10]
    assert rows[0]["unit"] == "seed 0 examples 50" and {r["verdict"] for r in rows} == {"pass"}


def test_resume_skips_the_slices_that_passed_and_a_rerun_keeps_the_same_rows(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["--examples", "60", "--workers", "1", "--out", str(tmp_path)]
    ledger = tmp_path / "ledger.sqlite"
    code, first = fuzz_json(args, capsys)
    rows = ledger_rows(ledger, capsys)
    code, again = fuzz_json(args, capsys)
    assert (code, again) == (0, first) and ledger_rows(ledger, capsys) == rows
    code, resumed = fuzz_json([*args, "--resume"], capsys)
    assert code == 0 and resumed["resumed"] == 60 and resumed["examples"] == 60
    assert resumed["kernel_events"] == 0  # nothing ran again
    # A longer campaign resumes after the slices done: only the new ones run.
    code, longer = fuzz_json(["--examples", "110", *args[2:], "--resume"], capsys)
    assert longer["resumed"] == 50 and longer["examples"] == 110


def test_a_failed_slice_is_a_ledger_row_with_its_counterexample(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    plant(monkeypatch, "buffer-not-freed")
    code, obj = fuzz_json(["--examples", "100", "--workers", "2", "--out", str(tmp_path)], capsys)
    assert code == 1
    code, out, _ = run(["ledger", str(tmp_path / "ledger.sqlite"), "--failures", "--json"], capsys)
    assert code == 1
    (row,) = json.loads(out)["rows"]
    assert row["verdict"] == "fail" and "buffers-freed" in row["failed"].split(",")
    assert row["counterexample"] == obj["failure"]["log"]
    code, out, _ = run(["ledger", str(tmp_path / "ledger.sqlite")], capsys)
    assert code == 1 and "FAIL" in out and obj["failure"]["log"] in out


def test_ledger_of_no_file_is_one_error_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(["ledger", str(tmp_path / "none.sqlite")], capsys)
    assert (code, out) == (2, "") and err.startswith("error: no ledger at ")


@pytest.fixture(scope="module")
def fleet_logs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    folder = tmp_path_factory.mktemp("fleet")
    events = baseline()
    bad = replace(events, find(events, "msg_send", msg=2), len=3)
    noise = folder / "noise.mcap"
    noise.write_bytes(b"not a log" * 9)
    logs = [write(folder / f"good{i}.mcap", events) for i in range(4)]
    return [*logs[:2], write(folder / "bad.mcap", bad), noise, *logs[2:], folder / "gone.mcap"]


def test_verify_on_two_workers_streams_the_verdicts_of_one_in_the_logs_order(
    fleet_logs: list[Path], capsys: pytest.CaptureFixture[str]
) -> None:
    paths = [str(p) for p in fleet_logs]
    one = run(["verify", "--jsonl", "--workers", "1", *paths], capsys)
    two = run(["verify", "--jsonl", "--workers", "2", *paths], capsys)
    assert one == two  # exit code, stdout and stderr
    code, out, err = two
    assert code == 2 and err.count("error: ") == 2
    entries = [json.loads(line) for line in out.splitlines()]
    assert [e["path"] for e in entries] == paths
    assert [e["ok"] for e in entries] == [True, True, False, False, True, True, False]
    assert "error" in entries[3] and "error" in entries[6]
    # --json is the same entries in one object, ok after them.
    code, out, _ = run(["verify", "--json", "--workers", "2", *paths], capsys)
    assert json.loads(out) == {"logs": entries, "ok": False}


def test_verify_json_and_jsonl_together_is_a_usage_error(
    fleet_logs: list[Path], capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run(["verify", "--json", "--jsonl", str(fleet_logs[0])], capsys)
    assert code == 2 and err.startswith("error: --json and --jsonl")


def test_an_examples_folder_that_is_a_file_is_one_error_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    args = ["fuzz", "--examples", "5", "--out", str(tmp_path), "--examples-db", str(blocker)]
    code, out, err = run(args, capsys)
    assert (code, out) == (2, "") and err.startswith("error: ") and err.count("\n") == 1
    assert "--examples-db" in err
    code, out, err = run([*args[:-1], str(blocker / "sub")], capsys)  # under a file
    assert (code, out) == (2, "") and err.startswith("error: --examples-db ")
