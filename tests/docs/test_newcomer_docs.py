"""What a newcomer reads is what the tools do: the README's exit codes, the trace
format's example, the README's ``with`` example."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import msgspec
import pytest

from tests.cli.test_reproduce import alter_middle_message
from tests.cli.test_verify_cli import write
from tests.fuzz.helpers import plant
from tests.verify.builder import baseline, find, replace
from yamabico.cli import main
from yamabico.trace.reader import open_log

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text(encoding="utf-8")
TRACE_FORMAT = (ROOT / "docs" / "trace-format.md").read_text(encoding="utf-8")


def ping_pong_blocks() -> tuple[str, str]:
    blocks = re.findall(r"```python\n(.*?)```", README, flags=re.S)
    (first,) = [b for b in blocks if "def ping" in b]
    (second,) = [b for b in blocks if "with McapWriter(" in b]
    return first, second


def test_the_trace_format_example_is_the_readme_ping_pong_as_recorded() -> None:
    first, _ = ping_pong_blocks()
    scope: dict[str, object] = {}
    exec(compile(first.replace("print(", "(lambda *a: None)("), "README", "exec"), scope)
    events = scope["sink"].events  # type: ignore[attr-defined]
    recorded = [msgspec.json.encode(e).decode() for e in events]
    example = TRACE_FORMAT.split("## An example", 1)[1].split("```json\n", 1)[1]
    lines = example.split("```", 1)[0].splitlines()
    cut = lines.index("...")
    assert lines[:cut] == recorded[:cut]
    assert lines[cut + 1 :] == recorded[len(recorded) - len(lines[cut + 1 :]) :]  # the real end


def test_the_readme_records_its_own_program_with_a_with_block(tmp_path: Path) -> None:
    first, second = ping_pong_blocks()
    script = tmp_path / "mine.py"
    script.write_text(first + "\n" + second, encoding="utf-8")
    subprocess.run([sys.executable, str(script)], cwd=tmp_path, check=True, capture_output=True)
    with open_log(tmp_path / "pingpong.mcap") as log:
        assert log.complete and sum(1 for _ in log.events()) > 50


def readme_exit_codes() -> dict[str, str]:
    table = README.split("## Exit codes", 1)[1].split("\n\n", 2)[1]
    rows = [line.split("|")[1:3] for line in table.splitlines()[2:]]
    return {code.strip(): meaning.strip() for code, meaning in rows}


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> int:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    capsys.readouterr()
    code = exit_info.value.code
    return code if isinstance(code, int) else 0


def test_the_readme_exit_code_table_is_what_the_commands_do(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    codes = readme_exit_codes()
    assert set(codes) == {"0", "1", "2", "130", "128 + n"}
    log = tmp_path / "relay.mcap"
    closed = tmp_path / "closed.toml"
    closed.write_text(
        "[world]\nwalls = [[0, 0, 6, 0], [6, 0, 6, 6], [6, 6, 0, 6], [0, 6, 0, 0], [3, 0, 3, 6]]\n"
        "exit = [5.0, 5.0, 0.6]\n[robot]\nstart = [1.0, 1.0, 90]\n[run]\nduration_s = 1\n"
    )
    events = baseline()
    bad = write(tmp_path / "bad.mcap", replace(events, find(events, "msg_send", msg=2), len=3))
    noise = tmp_path / "noise.mcap"
    noise.write_bytes(b"noise" * 20)
    cases: list[tuple[list[str], int]] = [
        (["record", "relay", "--duration", "1", "-o", str(log)], 0),
        (["record", str(closed), "-o", str(tmp_path / "closed.mcap")], 0),  # warnings only
        (["verify", str(log)], 0),
        (["reproduce", str(log)], 0),
        (["replay", str(log), "--save", str(tmp_path / "r.rrd")], 0),
        (["fuzz", "--examples", "5", "--out", str(tmp_path / "f")], 0),
        (["verify", str(log), str(bad)], 1),
        (["verify", str(tmp_path / "missing.mcap")], 2),
        (["verify", str(log), str(noise), str(bad)], 2),  # any unreadable one
        (["record", str(closed), "-o", str(closed)], 2),  # an input
        (["record", "relay", "-o", str(log)], 2),  # exists, no --force
        (["record", "relay", "-o", str(tmp_path / "x.rrd")], 2),  # another format's suffix
        (["record", str(closed), "--strict", "-o", str(tmp_path / "s.mcap")], 2),
        (["record", "--duration", "inf"], 2),
    ]
    for argv, code in cases:
        assert run(argv, capsys) == code, argv
    alter_middle_message(log, tmp_path / "diverged.mcap")
    assert run(["reproduce", str(tmp_path / "diverged.mcap")], capsys) == 1
    assert "`--strict`" in codes["2"] and "exists (without `--force`)" in codes["2"]
    from yamabico.cli import info

    def interrupted(*args: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(info, "summarize", interrupted)
    assert run(["info", str(log)], capsys) == 130
    plant(monkeypatch, "buffer-not-freed")
    assert run(["fuzz", "--examples", "200", "--out", str(tmp_path / "f")], capsys) == 1
    # 128 + n: tests/cli/test_replay_serve.py sends SIGTERM and SIGHUP to replay --serve.
    assert "SIGTERM 143, SIGHUP 129" in codes["128 + n"]
