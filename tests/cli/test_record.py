"""``yamabico record`` and ``yamabico scenarios``: summaries, defaults and one-line errors."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from yamabico.cli import main


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    out, err = capsys.readouterr()
    code = exit_info.value.code
    return (code if isinstance(code, int) else 0), out, err


def test_record_a_built_in_prints_its_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out_path = tmp_path / "c.mcap"
    code, out, err = run(["record", "corridor", "--seed", "2", "-o", str(out_path)], capsys)
    assert code == 0, err
    assert out_path.is_file()
    for line in (
        "scenario   corridor (seed 2)",
        "run_end    exit",
        "events ",
        "messages ",
        "occupancy  brain",
        f"output     {out_path}",
    ):
        assert line in out


def test_default_scenario_and_output_path(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "logs").mkdir()
    code, out, err = run(["record", "--duration", "5"], capsys)
    assert code == 0, err
    assert (tmp_path / "logs" / "maze-s0-5s.mcap").is_file()  # the name says the duration
    assert "run_end    duration at 5.000 s" in out


def test_record_a_toml_path(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "mine.toml"
    path.write_text('name = "mine"\n[kernel]\ndemo = "relay"\n[run]\nduration_s = 2\n')
    code, out, _err = run(["record", str(path), "-o", str(tmp_path / "m.mcap")], capsys)
    assert code == 0 and "scenario   mine (seed 0)" in out


def test_unknown_built_in_lists_the_built_ins(capsys: pytest.CaptureFixture[str]) -> None:
    code, _out, err = run(["record", "mazee"], capsys)
    assert code == 2
    assert err.startswith("error: no built-in scenario 'mazee'; did you mean 'maze'?")
    assert "corridor" in err and len(err.strip().splitlines()) == 1


def test_missing_or_read_only_output_folder_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _out, err = run(["record", "corridor", "-o", str(tmp_path / "no" / "x.mcap")], capsys)
    assert code == 2 and err.count("\n") == 1
    assert err.startswith("error: cannot write") and "does not exist" in err
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if not os.access(locked, os.W_OK):  # root may write anyway
            code, _out, err = run(["record", "corridor", "-o", str(locked / "x.mcap")], capsys)
            assert code == 2 and "not writable" in err
    finally:
        locked.chmod(0o700)


def test_bad_scenario_file_is_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("[world]\nwals = []\n[robot]\nstart = [1, 1, 0]\n")
    code, _out, err = run(["record", str(path), "-o", str(tmp_path / "b.mcap")], capsys)
    assert code == 2
    assert err == f"error: {path}:2: world.wals: unknown key; did you mean 'walls'?\n"


def test_scenarios_lists_every_built_in(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _err = run(["scenarios"], capsys)
    assert code == 0
    for name in ("corridor", "l-corner", "right-turn", "dead-end", "crossing", "maze", "relay"):
        assert name in out
    assert "maze (default)" in out


def test_no_foxglove_records_only_the_trace_and_the_simulator(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from yamabico.trace.reader import open_log

    topics = {}
    for flag in ([], ["--no-foxglove"]):
        out_path = tmp_path / f"c{len(flag)}.mcap"
        code, _out, err = run(
            ["record", "corridor", "--duration", "1", "-o", str(out_path), *flag], capsys
        )
        assert code == 0, err
        with open_log(out_path) as log:
            list(log.events())
            topics[bool(flag)] = set(log.message_counts)
    assert {t for t in topics[False] if t.startswith("/foxglove/")} == {
        "/foxglove/scene",
        "/foxglove/tf",
        "/foxglove/pose",
        "/foxglove/log",
    }
    assert topics[True] == {t for t in topics[False] if not t.startswith("/foxglove/")}
