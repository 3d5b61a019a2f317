"""docs/scripting.md: every ``--json`` shape it shows is the shape the command prints."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

from tests.cli.test_reproduce import alter_middle_message
from tests.cli.test_verify_cli import write
from tests.fuzz.helpers import plant
from tests.verify.builder import baseline, find, replace
from yamabico.cli import main

PAGE = Path(__file__).resolve().parents[2] / "docs" / "scripting.md"
#: Objects whose keys are data (PU names, kinds, channels, event fields), not a shape.
MAPS = {"occupancy", "metadata", "by_kind", "channels", "statuses", "details"}
MAPS |= {"recorded", "rerun"}


def documented() -> dict[str, Any]:
    """``command -> the JSON object`` of each ``### `yamabico ... --json``` section."""
    text = PAGE.read_text(encoding="utf-8")
    found = re.findall(r"^### `yamabico ([^`]*?) --json`\n+```json\n(.*?)```", text, re.M | re.S)
    return {cmd: json.loads(body) for cmd, body in found}


def problems(doc: Any, actual: Any, where: str = "") -> list[str]:
    """Where ``actual`` has other keys than ``doc`` (recursively; ``MAPS`` are data)."""
    name = where.rsplit(".", 1)[-1]
    out: list[str] = []
    if isinstance(doc, dict) and isinstance(actual, dict) and name not in MAPS:
        if set(doc) != set(actual):
            missing, extra = sorted(set(actual) - set(doc)), sorted(set(doc) - set(actual))
            out.append(f"{where or '<top>'}: undocumented {missing}, not printed {extra}")
        for key in set(doc) & set(actual):
            out += problems(doc[key], actual[key], f"{where}.{key}")
    elif isinstance(doc, list) and isinstance(actual, list):
        shapes = [d for d in doc if isinstance(d, dict)]
        for i, item in enumerate(actual):
            if not isinstance(item, dict) or not shapes:
                continue
            same = [d for d in shapes if set(d) == set(item)]
            if not same:
                out.append(f"{where}[{i}]: no documented entry has the keys {sorted(item)}")
            else:
                out += problems(same[0], item, f"{where}[]")
    return out


def run_json(argv: list[str], capsys: pytest.CaptureFixture[str]) -> Any:
    with pytest.raises(SystemExit):
        main([*argv, "--json"])
    out, _ = capsys.readouterr()
    assert out.count("\n") == 1  # one object on one line
    return json.loads(out)


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("json") / "c.mcap"
    with pytest.raises(SystemExit):
        main(["record", "corridor", "--duration", "3", "-q", "-o", str(path)])
    return path


def outputs(
    log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> dict[str, list[Any]]:
    """What each command prints with --json, in its success and its failure cases."""
    events = baseline()
    bad = write(tmp_path / "bad.mcap", replace(events, find(events, "msg_send", msg=2), len=3))
    noise = tmp_path / "noise.mcap"
    noise.write_bytes(b"noise" * 20)
    diverged = tmp_path / "diverged.mcap"
    alter_middle_message(log, diverged)
    scenario = tmp_path / "closed.toml"
    scenario.write_text(
        "[world]\nwalls = [[0, 0, 6, 0], [6, 0, 6, 6], [6, 6, 0, 6], [0, 6, 0, 0], [3, 0, 3, 6]]\n"
        "exit = [5.0, 5.0, 0.6]\n[robot]\nstart = [1.0, 1.0, 90]\n"
    )
    got = {
        "record": [run_json(["record", "relay", "-o", str(tmp_path / "r.mcap")], capsys)],
        "info": [run_json(["info", str(log)], capsys)],
        "verify": [run_json(["verify", str(log), str(bad), str(noise)], capsys)],
        "graph": [run_json(["graph", str(log), "-o", str(tmp_path / "g.json")], capsys)],
        "reproduce": [
            run_json(["reproduce", str(log)], capsys),
            run_json(["reproduce", str(diverged)], capsys),
        ],
        "scenarios": [run_json(["scenarios"], capsys)],
        "timing": [run_json(["timing", str(log), "--chain", "WALW,FLW"], capsys)],
        "export": [
            run_json(["export", str(log), "--perfetto", str(tmp_path / "c.pftrace")], capsys)
        ],
        "replay": [
            run_json(["replay", str(log), "--save", str(tmp_path / "c.rrd")], capsys),
            run_json(
                ["replay", str(bad), "--no-verify", "--save", str(tmp_path / "b.rrd")], capsys
            ),
        ],
        "scenarios --check FILE": [run_json(["scenarios", "--check", str(scenario)], capsys)],
    }
    props = tmp_path / "quiet.props"
    props.write_text('globally:\n  no msg_send {src_name = "LOCAL" and key = 0}\n')
    explored = tmp_path / "x"
    got["explore"] = [
        run_json(["explore", "relay", "--out", str(explored)], capsys),
        run_json(["explore", "relay", "--props", str(props), "--out", str(explored)], capsys),
    ]
    clean = run_json(["fuzz", "--examples", "5", "--out", str(tmp_path / "f")], capsys)
    plant(monkeypatch, "buffer-not-freed")
    failed = run_json(["fuzz", "--examples", "200", "--out", str(tmp_path / "f")], capsys)
    got["fuzz"] = [clean, failed]
    got["ledger"] = [run_json(["ledger", str(tmp_path / "f" / "ledger.sqlite")], capsys)]
    return got


def test_every_json_shape_on_the_page_is_what_the_command_prints(
    log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    docs = documented()
    got = outputs(log, tmp_path, capsys, monkeypatch)
    assert set(docs) == set(got)  # every command with --json has its section
    assert got["fuzz"][1]["failure"] is not None  # both cases really ran
    assert got["reproduce"][1]["divergence"] is not None
    assert got["explore"][1]["counterexample"] is not None
    for command, objects in got.items():
        for obj in objects:
            assert problems(docs[command], obj) == [], command


def test_the_shape_check_catches_a_missing_or_renamed_key() -> None:
    doc = {"a": 1, "run_end": {"reason": "x", "t_end_us": 1}, "logs": [{"path": "p", "ok": 1}]}
    assert problems(doc, {"a": 2, "run_end": {"reason": "y", "t_end_us": 3}, "logs": []}) == []
    assert problems(doc, {"a": 2, "run_end": {"reason": "y"}, "logs": []}) == [
        ".run_end: undocumented [], not printed ['t_end_us']"
    ]
    assert problems(doc, {"a": 2, "run_end": {"reason": "y", "t_end_us": 3}, "logs": [{"x": 1}]})
    assert problems({"occupancy": {"brain": 1}}, {"occupancy": {"io": 0.5}}) == []  # data keys
