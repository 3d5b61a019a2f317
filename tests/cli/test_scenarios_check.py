"""Scenario warnings on the command line: ``record`` and ``scenarios --check``, ``--strict``."""

from __future__ import annotations

from pathlib import Path

import pytest

from yamabico.cli import main

CLOSED = """
[world]
walls = [[0, 0, 6, 0], [6, 0, 6, 6], [6, 6, 0, 6], [0, 6, 0, 0], [3, 0, 3, 6]]
exit = [5.0, 5.0, 0.6]
[robot]
start = [1.0, 1.0, 90]
[run]
duration_s = 1
"""


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    out, err = capsys.readouterr()
    code = exit_info.value.code
    return (code if isinstance(code, int) else 0), out, err


@pytest.fixture
def closed(tmp_path: Path) -> Path:
    path = tmp_path / "closed.toml"
    path.write_text(CLOSED)
    return path


def test_record_warns_and_records(closed: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_path = closed.with_suffix(".mcap")
    code, out, err = run(["record", str(closed), "-o", str(out_path)], capsys)
    assert code == 0 and out_path.is_file() and "run_end" in out
    assert err == (
        f"warning: {closed}: the exit at (5, 5) cannot be reached from the start: "
        "the walls close it off for a robot of radius 0.2 m\n"
    )


def test_record_strict_exits_2_and_records_nothing(
    closed: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out_path = closed.with_suffix(".mcap")
    code, out, err = run(["record", str(closed), "--strict", "-o", str(out_path)], capsys)
    assert code == 2 and out == "" and not out_path.exists()
    warning, error = err.splitlines()
    assert warning.startswith("warning: ") and error.startswith("error: ")


def test_scenarios_check_warns_with_exit_0_and_strict_exit_2(
    closed: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(["scenarios", "--check", str(closed)], capsys)
    assert code == 0 and out == f"{closed}: 1 warning(s)\n"
    assert err.startswith(f"warning: {closed}: the exit")
    code, _, err = run(["scenarios", "--check", str(closed), "--strict"], capsys)
    assert code == 2 and err.splitlines()[-1].startswith("error: ")
    repaired = closed.parent / "open.toml"
    repaired.write_text(CLOSED.replace("[3, 0, 3, 6]", "[3, 0, 3, 4]"))
    code, out, err = run(["scenarios", "--check", str(repaired), "--strict"], capsys)
    assert (code, out, err) == (0, f"{repaired}: it can work\n", "")


def test_scenarios_check_a_built_in_and_a_bad_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run(["scenarios", "--check", "maze", "--strict"], capsys)
    assert code == 0 and "it can work" in out
    bad = tmp_path / "bad.toml"
    bad.write_text("[world]\nwals = []\n")
    code, _, err = run(["scenarios", "--check", str(bad)], capsys)
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1


def test_strict_without_check_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(["scenarios", "--strict"], capsys)
    assert code == 2 and "--strict needs --check FILE" in err
