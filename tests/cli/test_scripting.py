"""Every command the same way: ``-q/--quiet``, plain unwrapped output when piped, numbers."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import click
import pytest

from yamabico.cli import COMMANDS, LazyGroup, cli, main
from yamabico.cli.options import QUIET_HELP


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    out, err = capsys.readouterr()
    code = exit_info.value.code
    return (code if isinstance(code, int) else 0), out, err


def test_quiet_is_the_same_option_with_the_same_help_on_every_command() -> None:
    ctx = click.Context(cli)
    assert isinstance(cli, LazyGroup)
    for name in COMMANDS:
        command = cli.get_command(ctx, name)
        assert command is not None
        (quiet,) = [p for p in command.params if p.name == "quiet"]
        assert isinstance(quiet, click.Option)
        assert sorted(quiet.opts) == ["--quiet", "-q"], name
        assert quiet.is_flag and quiet.help == QUIET_HELP, name


@pytest.fixture(scope="module")
def deep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small log under a path longer than 80 columns."""
    folder = tmp_path_factory.mktemp("piped") / ("a-long-folder-name-" * 4)
    folder.mkdir()
    path = folder / "relay-with-a-long-name.mcap"
    with pytest.raises(SystemExit):
        main(["record", "relay", "--duration", "1", "-q", "-o", str(path)])
    assert len(str(path)) > 100
    return path


def commands(log: Path, tmp: Path) -> list[list[str]]:
    """One invocation of every command, each writing beside ``tmp``."""
    scenario = tmp / "s.toml"
    scenario.write_text('[kernel]\ndemo = "relay"\n[run]\nduration_s = 1\n')
    return [
        ["record", str(scenario), "-o", str(tmp / "r.mcap")],
        ["info", str(log)],
        ["verify", str(log)],
        ["graph", str(log), "-o", str(tmp / "g.json")],
        ["reproduce", str(log)],
        ["scenarios"],
        ["fuzz", "--examples", "5", "--out", str(tmp / "f")],
        ["ledger", str(tmp / "f" / "ledger.sqlite")],  # what the fuzz campaign above wrote
        ["replay", str(log), "--save", str(tmp / "x.rrd")],
        ["export", str(log), "--perfetto", str(tmp / "x.pftrace"), "--no-verify"],
        ["timing", str(log)],
        ["explore", "relay", "--max-deviations", "1", "--out", str(tmp / "x")],
    ]


def test_quiet_prints_nothing_and_keeps_the_exit_code(
    deep: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    invocations = commands(deep, tmp_path)
    assert {argv[0] for argv in invocations} == set(COMMANDS)
    for argv in invocations:
        force = ["--force"] if argv[0] in ("record", "graph", "replay", "export") else []
        loud, _, _ = run([*argv, *force], capsys)
        code, out, err = run([*argv, "-q", *force], capsys)
        assert (code, out, err) == (loud, "", ""), argv


def test_piped_output_is_not_wrapped_and_has_no_trailing_spaces(
    deep: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for argv in commands(deep, tmp_path):
        _, out, _ = run(argv, capsys)
        lines = out.splitlines()
        assert lines, argv
        assert all(line == line.rstrip() for line in lines), argv
        if argv[0] in ("info", "verify", "reproduce"):
            assert any(str(deep) in line for line in lines), argv  # the path on one line
        assert "\x1b[" not in out  # no colour codes
    _, out, _ = run(["verify", str(deep)], capsys)
    title = next(line for line in out.splitlines() if str(deep) in line)
    assert title.startswith(str(deep)) and "events" in title


def test_numbers_are_printed_the_same_way_by_every_command(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "c.mcap"
    _, record_out, _ = run(["record", "corridor", "--duration", "40", "-o", str(log)], capsys)
    events = re.search(r"^events +(\S+)$", record_out, re.M)
    assert events is not None and "," in events.group(1)  # 4-digit counts: separators
    count = events.group(1)
    _, info_out, _ = run(["info", str(log)], capsys)
    _, verify_out, _ = run(["verify", str(log)], capsys)
    _, replay_out, _ = run(["replay", str(log), "--save", str(tmp_path / "c.rrd")], capsys)
    _, reproduce_out, _ = run(["reproduce", str(log)], capsys)
    for out in (info_out, verify_out, replay_out, reproduce_out):
        assert f"{count} events" in out or re.search(rf"^events +{count}$", out, re.M), out
    seconds = re.search(r"at (\d+\.\d{3}) s simulated", record_out)
    assert seconds is not None
    assert f"{seconds.group(1)} s of virtual time" in replay_out
    share = re.search(r"brain (\d+\.\d\d)%", record_out)
    assert share is not None and f"{share.group(1)}% of the run" in verify_out
    shutil.rmtree(tmp_path)
