"""``yamabico explore``: the summary, a planted race found and saved, the counterexample
replayed exactly by ``reproduce`` and accepted by ``verify``."""

from __future__ import annotations

import json
from collections.abc import Generator
from pathlib import Path
from typing import Any

import pytest

from yamabico.cli import main
from yamabico.kernel import SVC, Context, Message
from yamabico.programs import relay_parent
from yamabico.sim import build as wiring
from yamabico.sim.builtins import load


def run_main(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    out, err = capsys.readouterr()
    code = exit_info.value.code
    return (code if isinstance(code, int) else 0), out, err


def planted_parent(ctx: Context) -> Generator[SVC, Any, None]:
    """The relay's parent, which assumes the remote child's first tick comes before the
    local child's second one (true with the nominal line, not with a slow one)."""
    gen = relay_parent(ctx)
    remote, local = ctx.children
    local_ticks = 0
    value: Any = None
    while True:
        value = yield gen.send(value)
        if isinstance(value, Message) and value.key == 0:
            if value.sender == local:
                local_ticks += 1
            elif value.sender == remote:
                assert local_ticks <= 1, f"remote's first tick after {local_ticks} local ones"
                local = ("", 0)  # checked once


@pytest.fixture
def planted(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    _pu, pid, _program, children, servers = wiring.RELAY["PARENT"]
    monkeypatch.setitem(wiring.RELAY, "PARENT", ("brain", pid, planted_parent, children, servers))
    path = tmp_path / "slow-line.toml"
    text = load("relay").text.replace("duration_s = 10", "duration_s = 1")
    path.write_text(text + "\n[links.brain-io]\nper_msg_us = [500, 80000]\n", encoding="utf-8")
    return path


def test_explore_relay_reports_its_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_main(["explore", "relay", "--json", "--out", str(tmp_path)], capsys)
    assert code == 0
    s = json.loads(out)
    assert s["runs"] >= 1 and s["complete"] and s["failures"] == 0
    assert s["final_states"] >= 1 and s["schedules"] == s["runs"] - s["pruned"]
    assert "order brain|io" in s["choice_points"]


def test_the_default_schedule_passes_the_planted_race(
    planted: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["explore", str(planted), "--max-deviations", "1", "--out", str(tmp_path)]
    code, out, _ = run_main(args, capsys)
    assert code == 0, out
    assert "no run failed" in out


def test_a_planted_race_is_found_shrunk_and_replayed(
    planted: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out_dir = tmp_path / "ce"
    args = ["explore", str(planted), "--max-deviations", "2", "--out", str(out_dir), "--json"]
    code, out, _ = run_main(args, capsys)
    assert code == 1, out
    ce = json.loads(out)["counterexample"]
    assert ce["failed"] == ["fault"]
    assert len(ce["deviations"]) == 2
    assert all(
        p.startswith("latency brain>io") or p.startswith("latency io>brain") for p in ce["points"]
    )
    log, toml = Path(ce["log"]), Path(ce["scenario"])
    assert "[explore]\nschedule = " in toml.read_text(encoding="utf-8")
    code, out, _ = run_main(["reproduce", str(log)], capsys)
    assert code == 0, out
    assert ": identical, " in out
    code, out, _ = run_main(["verify", str(log)], capsys)
    assert code in (0, 1), out  # it reads it: the finding is a fault, not an invariant
    # the same exploration again would overwrite the counterexample: refused
    code, _, err = run_main(args, capsys)
    assert code == 2 and "--force" in err


def test_explore_refuses_a_scenario_that_replays_a_schedule(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "s.toml"
    path.write_text(load("relay").text + "\n[explore]\nschedule = [[0, 1]]\n", encoding="utf-8")
    code, _, err = run_main(["explore", str(path)], capsys)
    assert code == 2
    assert err.startswith("error: ") and "[explore]" in err


def test_a_property_is_checked_on_every_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    props = tmp_path / "quiet.props"
    props.write_text(
        '# id: local-never-ticks\nglobally:\n  no msg_send {src_name = "LOCAL" and key = 0}\n',
        encoding="utf-8",
    )
    args = ["explore", "relay", "--props", str(props), "--out", str(tmp_path), "--json"]
    code, out, _ = run_main(args, capsys)
    assert code == 1, out
    ce = json.loads(out)["counterexample"]
    assert ce["failed"] == ["property:local-never-ticks"]
    assert ce["deviations"] == []  # the default schedule already breaks it


def test_max_deviations_none_is_no_bound_and_a_bad_bound_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["explore", "relay", "--max-deviations", "none", "--max-runs", "4", "--json"]
    args += ["--out", str(tmp_path)]
    code, out, _ = run_main(args, capsys)
    assert code == 0, out
    s = json.loads(out)
    assert s["max_deviations"] is None and 1 <= s["runs"] <= 4
    code, _, err = run_main(["explore", "relay", "--max-deviations", "two"], capsys)
    assert code == 2 and "--max-deviations" in err


def test_each_exploration_has_its_row_in_the_seed_ledger(
    planted: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from yamabico.fleet.ledger import Ledger

    out_dir = tmp_path / "ce"
    passing = ["explore", str(planted), "--max-deviations", "1", "--out", str(out_dir)]
    for _ in range(2):  # the same exploration twice: the same row, not two
        assert run_main([*passing, "-q"], capsys)[0] == 0
    code, out, _ = run_main(["explore", str(planted), "--max-deviations", "2",
                             "--out", str(out_dir), "--json"], capsys)  # fmt: skip
    assert code == 1
    summary = json.loads(out)
    with Ledger(summary["ledger"], create=False) as ledger:
        rows = list(ledger.rows())
        failed = list(ledger.rows(failures=True))
    assert len(rows) == 2 and {r.command for r in rows} == {"explore"}
    assert len({r.config_hash for r in rows}) == 2  # another bound, another configuration
    assert [(r.verdict, r.failed, r.counterexample) for r in failed] == [
        ("fail", "fault", summary["counterexample"]["log"])
    ]
    assert all(r.unit == "dfs seed 0" for r in rows)


def test_resume_runs_nothing_where_the_ledger_says_the_exploration_passed(
    planted: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from yamabico.fleet.ledger import Ledger

    out_dir = tmp_path / "ce"
    base = ["explore", str(planted), "--out", str(out_dir), "--json", "--resume"]
    code, out, _ = run_main([*base, "--max-deviations", "1"], capsys)
    first = json.loads(out)  # nothing in the ledger yet: it runs
    assert code == 0 and first["runs"] > 1 and "resumed" not in first
    code, out, _ = run_main([*base, "--max-deviations", "1"], capsys)
    again = json.loads(out)
    assert code == 0 and again["resumed"] is True  # it passed before: nothing run
    assert (again["runs"], again["unit"], again["verdict"]) == (first["runs"], "dfs seed 0", "pass")
    text = [a for a in base if a != "--json"]
    code, out, _ = run_main([*text, "--max-deviations", "1"], capsys)
    assert code == 0 and out.startswith("already explored: dfs seed 0 passed ")
    # Another seed is another exploration, and another bound another configuration.
    code, out, _ = run_main([*base, "--max-deviations", "1", "--seed", "1"], capsys)
    assert code == 0 and "resumed" not in json.loads(out)
    # A failure is never skipped: it runs again, fails again and writes its counterexample.
    for extra in ([], ["--force"]):  # the second time over its own counterexample
        code, out, _ = run_main([*base, "--max-deviations", "2", *extra], capsys)
        assert code == 1 and "resumed" not in json.loads(out)
        assert Path(json.loads(out)["counterexample"]["log"]).is_file()
    with Ledger(first["ledger"], create=False) as ledger:
        units = sorted((r.unit, r.verdict) for r in ledger.rows())
    assert units == [("dfs seed 0", "fail"), ("dfs seed 0", "pass"), ("dfs seed 1", "pass")]


def test_resume_refuses_a_ledger_that_is_not_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bogus = tmp_path / "notes.sqlite"
    bogus.write_text("not a database\n", encoding="utf-8")
    args = ["explore", "relay", "--resume", "--ledger", str(bogus), "--out", str(tmp_path)]
    code, out, err = run_main(args, capsys)
    assert (code, out) == (2, "") and err.startswith("error: ") and err.count("\n") == 1
    assert bogus.read_text(encoding="utf-8") == "not a database\n"  # never written over
