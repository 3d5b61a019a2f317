"""``yamabico verify`` over many logs: every readable one is audited, an unreadable one
is an entry with its error, and the exit code says the worst."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from tests.cli.test_verify_cli import run, write
from tests.verify.builder import baseline, find, replace
from yamabico.verify import IDS


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("batch")
    events = baseline()
    noise = folder / "noise.mcap"
    noise.write_bytes(b"not a log at all" * 8)
    return {
        "good": write(folder / "good.mcap", events),
        "bad": write(folder / "bad.mcap", replace(events, find(events, "msg_send", msg=2), len=3)),
        "noise": noise,
        "missing": folder / "missing.mcap",
    }


@pytest.mark.parametrize(
    ("which", "code"),
    [
        (["good"], 0),
        (["good", "bad"], 1),
        (["good", "noise"], 2),
        (["noise", "bad", "good"], 2),  # unreadable beats failed
        (["missing", "good"], 2),
    ],
)
def test_the_exit_code_is_2_for_any_unreadable_log_else_1_for_any_failure(
    which: list[str], code: int, logs: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    paths = [str(logs[w]) for w in which]
    got, out, err = run(["verify", "--json", *paths], capsys)
    assert got == code, err
    obj = json.loads(out)
    assert [e["path"] for e in obj["logs"]] == paths  # every log has its entry, in order
    assert obj["ok"] is (code == 0)
    unreadable = [w for w in which if w in ("noise", "missing")]
    assert err.count("error: ") == len(unreadable)  # one line each, nothing else
    for w, entry in zip(which, obj["logs"], strict=True):
        if w in unreadable:
            assert set(entry) == {"path", "ok", "error"} and entry["ok"] is False
            assert entry["error"]
        else:
            assert len(entry["invariants"]) == len(IDS)


def test_the_table_shows_the_good_log_and_the_unreadable_one(
    logs: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(["verify", str(logs["good"]), str(logs["noise"])], capsys)
    assert code == 2
    assert f"{logs['good']}: " in out and "all invariants hold" in out
    assert "unreadable:" in out and str(logs["noise"]) in out
    assert err.startswith("error: ") and err.count("\n") == 1


def test_junit_has_an_errored_case_for_an_unreadable_log(
    logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    junit = tmp_path / "audit.xml"
    code, _, _ = run(
        ["verify", str(logs["good"]), str(logs["noise"]), "--junit", str(junit)], capsys
    )
    assert code == 2
    root = ET.parse(junit).getroot()
    assert root.get("errors") == "1"
    suites = {s.get("name"): s for s in root.iter("testsuite")}
    assert set(suites) == {str(logs["good"]), str(logs["noise"])}
    noise = suites[str(logs["noise"])]
    assert noise.get("errors") == "1"
    (case,) = noise.iter("testcase")
    error = case.find("error")
    assert error is not None and error.get("type") == "unreadable" and error.get("message")
    assert len(list(suites[str(logs["good"])].iter("testcase"))) == len(IDS)


def test_only_says_how_many_of_the_invariants_were_selected(
    logs: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run(["verify", str(logs["good"]), "--only", "buffers-freed"], capsys)
    assert code == 0
    assert f"all selected invariants hold (1 of {len(IDS)} checked)" in out
    assert "all invariants hold" not in out
    code, out, _ = run(["verify", str(logs["good"])], capsys)
    assert "all invariants hold" in out and "selected" not in out
