"""``yamabico info LOG``: the summary of a log, plain and rich, and its errors."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from click.testing import CliRunner
from rich.console import Console

from tests.trace.strategies import ping_pong, write_log
from yamabico.cli import cli, main
from yamabico.cli.info import render_rich, summarize
from yamabico.trace.reader import open_log


def run_main(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    out, err = capsys.readouterr()
    code = exit_info.value.code
    return (code if isinstance(code, int) else 0), out, err


def test_info_summarises_a_complete_log(tmp_path: Path) -> None:
    path = write_log(tmp_path / "run.mcap", ping_pong(2), seed=5)
    result = CliRunner().invoke(cli, ["info", str(path)])
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert lines[:8] == [
        f"path       {path}",
        "format     1",
        "scenario   pingpong",
        "seed       5",
        "yamabico   0.1.0",
        "complete   yes (run_end: duration)",
        "time span  0 .. 2,100 us (0.002 s)",
        "events     37",
    ]
    assert "messages   2 sent (msg_send)" in lines
    assert "channels   /rcs/events 37" in lines
    kinds_at = lines.index("events by kind")
    assert lines[kinds_at + 1 : kinds_at + 4] == [
        "  proc                  2",
        "  state                11",
        "  svc                   5",
    ]
    assert lines[-3:] == [
        "  pu         pid  name         priority  program",
        "  brain        1  WALW               10  walw",
        "  legs         2  FLW                20  flw",
    ]


def test_info_says_why_a_log_is_incomplete(tmp_path: Path) -> None:
    path = write_log(tmp_path / "run.mcap", ping_pong(300), chunk_size=2048)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    result = CliRunner().invoke(cli, ["info", str(cut)])
    assert result.exit_code == 0
    (line,) = [x for x in result.output.splitlines() if x.startswith("complete")]
    assert line.startswith("complete   no: the file is cut short at byte")


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (None, "no such file"),
        (b"hello", "is not an MCAP file"),
    ],
)
def test_info_on_a_bad_file_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: bytes | None, message: str
) -> None:
    path = tmp_path / "bad.mcap"
    if content is not None:
        path.write_bytes(content)
    code, out, err = run_main(["info", str(path)], capsys)
    assert code == 2 and out == ""
    assert err.startswith("error: ") and message in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_info_renders_rich_tables_on_a_terminal(tmp_path: Path) -> None:
    path = write_log(tmp_path / "run.mcap", ping_pong(1))
    with open_log(path) as log:
        summary = summarize(log)
    buffer = io.StringIO()
    render_rich(summary, Console(file=buffer, force_terminal=True, width=100, color_system=None))
    text = buffer.getvalue()
    for expected in ("pingpong", "events by kind", "msg_deliver", "WALW", "FLW", "processes (2)"):
        assert expected in text
