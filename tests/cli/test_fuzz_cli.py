"""``yamabico fuzz``: exit 0 when nothing fails, 1 with a counterexample on disk, 2 on bad flags."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.fuzz.helpers import plant
from yamabico.cli import main
from yamabico.trace.reader import open_log


def run_main(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    out, err = capsys.readouterr()
    code = exit_info.value.code
    return (code if isinstance(code, int) else 0), out, err


def test_a_clean_kernel_exits_0_and_reports_coverage(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run_main(["fuzz", "--examples", "60", "--out", str(tmp_path)], capsys)
    assert code == 0, out
    lines = out.splitlines()
    assert lines[0].startswith("60 examples, seed 0, ")
    assert lines[1].startswith("event kinds seen: ")
    assert lines[2].startswith("invariants at risk: ")
    assert lines[3].startswith("SVC statuses produced: ok")
    assert "not checked (rules about programs, not RCS): occupancy-under-100" in out
    assert lines[-1] == "no invariant failed"
    # Nothing but the seed ledger: no counterexample.
    assert [p.name for p in tmp_path.iterdir()] == ["ledger.sqlite"]


def test_a_planted_bug_exits_1_with_a_counterexample_and_commands(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    plant(monkeypatch, "buffer-not-freed")
    code, out, _ = run_main(
        ["fuzz", "--examples", "100", "--seed", "0", "--out", str(tmp_path)], capsys
    )
    assert code == 1, out
    logs = sorted(tmp_path.glob("counterexample-*.mcap"))
    assert len(logs) == 1
    log = logs[0]
    assert log.with_suffix(".toml").exists()
    with open_log(log) as reader:
        assert reader.scenario_text == log.with_suffix(".toml").read_text()
    assert "FAILED buffers-freed at example " in out
    assert f"counterexample: {log}" in out
    assert f"replay:         yamabico replay {log}" in out
    assert f"re-run:         yamabico reproduce {log}" in out
    # The printed re-run command works: with the bug still there, the log reproduces.
    code, out, _ = run_main(["reproduce", str(log)], capsys)
    assert code == 0, out


def test_the_same_seed_writes_the_same_counterexample(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    plant(monkeypatch, "send-to-self-accepted")
    for d in ("a", "b"):
        code, _, _ = run_main(
            ["fuzz", "--quiet", "--seed", "6", "--out", str(tmp_path / d)], capsys
        )
        assert code == 1
    (a,) = (tmp_path / "a").glob("*.mcap")
    (b,) = (tmp_path / "b").glob("*.mcap")
    assert a.name == b.name
    assert a.read_bytes() == b.read_bytes()


def test_quiet_prints_nothing_the_exit_code_is_the_result(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run_main(["fuzz", "-q", "--examples", "20", "--out", str(tmp_path)], capsys)
    assert (code, out, err) == (0, "", "")


@pytest.mark.parametrize(
    "args", [["--examples", "0"], ["--seed", "x"], ["--max-events", "1"], ["--frobnicate"]]
)
def test_bad_flags_exit_2_with_one_line(
    args: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run_main(["fuzz", *args], capsys)
    assert code == 2
    assert err.startswith("error: ") and err.count("\n") == 1


def test_an_out_dir_that_cannot_be_made_fails_before_the_campaign(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    code, out, err = run_main(["fuzz", "--examples", "5", "--out", str(blocker / "sub")], capsys)
    assert code == 2 and out == ""
    assert err.startswith("error: cannot write counterexamples to ") and "Traceback" not in err
