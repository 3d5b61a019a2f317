"""``yamabico reproduce LOG``: exit 0 identical, 1 at the first divergent seq, 2 without a scenario.

Every built-in scenario is recorded (``yamabico record``), reproduced (exit 0),
then reproduced again with one event altered (exit 1 at that event's seq).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import msgspec
import pytest

from tests.fuzz.helpers import ping_pong, rewrite_log
from yamabico.cli import main
from yamabico.fuzz.counterexample import write_counterexample
from yamabico.trace.events import MsgSend, RunEnd
from yamabico.trace.writer import McapWriter

BUILT_IN = sorted(
    p.name.removesuffix(".toml")
    for p in resources.files("yamabico.scenarios").iterdir()
    if p.name.endswith(".toml")
)
DURATION_S = "3"  # simulated seconds: enough for every process to talk


def run_main(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    out, err = capsys.readouterr()
    code = exit_info.value.code
    return (code if isinstance(code, int) else 0), out, err


def alter_middle_message(src: Path, dst: Path) -> int:
    """Copy ``src`` with the middle message's data changed; returns that event's seq."""
    from yamabico.trace.reader import open_log

    with open_log(src) as log:
        sends = [ev.seq for ev in log.events() if isinstance(ev, MsgSend) and ev.len > 0]
    assert sends, "the log sends no message with data"
    target = sends[len(sends) // 2]

    def alter(ev: object) -> object:
        if isinstance(ev, MsgSend) and ev.seq == target:
            flipped = bytes(b ^ 0xFF for b in bytes.fromhex(ev.data)).hex()
            return msgspec.structs.replace(ev, data=flipped)
        return ev

    rewrite_log(src, dst, alter)
    return target


def check_reproduce(log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_main(["reproduce", str(log)], capsys)
    assert code == 0, out
    assert ": identical, " in out
    edited = tmp_path / f"edited-{log.name}"
    seq = alter_middle_message(log, edited)
    code, out, _ = run_main(["reproduce", str(edited)], capsys)
    assert code == 1, out
    assert f"diverged at seq {seq} after {seq} identical events" in out
    assert "recorded" in out and "re-run" in out and "data" in out


@pytest.mark.parametrize("scenario", BUILT_IN)
def test_every_built_in_scenario_reproduces(
    scenario: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / f"{scenario}.mcap"
    code, out, err = run_main(
        ["record", scenario, "--seed", "3", "--duration", DURATION_S, "-o", str(log)], capsys
    )
    assert code == 0, out + err
    check_reproduce(log, tmp_path, capsys)


def test_a_fuzz_counterexample_reproduces(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = write_counterexample(ping_pong(), tmp_path / "ce").log
    check_reproduce(log, tmp_path, capsys)


def test_a_log_without_a_scenario_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bare = tmp_path / "bare.mcap"
    with McapWriter(bare, scenario_name="none", seed=0) as w:
        w.emit(RunEnd(seq=0, t=0, pu="pu0", reason="idle", t_end=0))
    code, _, err = run_main(["reproduce", str(bare)], capsys)
    assert code == 2
    assert err.startswith("error: ") and "carries no scenario" in err and err.count("\n") == 1


@pytest.mark.parametrize("content", [None, b"not an mcap file at all"])
def test_a_file_that_is_not_a_log_exits_2(
    content: bytes | None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "x.mcap"
    if content is not None:
        path.write_bytes(content)
    code, _, err = run_main(["reproduce", str(path)], capsys)
    assert code == 2
    assert err.startswith("error: ") and err.count("\n") == 1
