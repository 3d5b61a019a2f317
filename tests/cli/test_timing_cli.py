"""``yamabico timing``: the table, JSON, exit codes 0 / 1 / 2, the scenario's [timing]."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from yamabico.cli import main


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    out, err = capsys.readouterr()
    code = exc.value.code
    assert isinstance(code, int)
    return code, out, err


@pytest.fixture(scope="module")
def relay_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("timing") / "relay.mcap"
    with pytest.raises(SystemExit) as exc:
        main(["record", "relay", "--duration", "3", "-o", str(path), "--quiet"])
    assert exc.value.code == 0
    return path


def scenario(tmp_path: Path, timing: str) -> Path:
    path = tmp_path / "timed.toml"
    path.write_text('name = "relay"\n[run]\nduration_s = 3\n[kernel]\ndemo = "relay"\n' + timing)
    return path


def test_a_log_without_declared_timing_is_judged_on_observed_models(
    relay_log: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run(["timing", str(relay_log)], capsys)
    assert code == 0
    assert "brain/PARENT" in out and "observed, not a guarantee" in out
    assert "no bound exceeded, no deadline missed" in out


def test_json_has_every_process_with_its_bound(
    relay_log: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run(["timing", str(relay_log), "--json"], capsys)
    assert code == 0
    obj = json.loads(out)
    assert obj["ok"] is True and obj["violations"] == []
    names = {p["name"]: p for p in obj["processes"]}
    assert set(names) == {"PARENT", "LOCAL", "REMOTE"}
    for p in names.values():
        assert p["bound_us"] >= p["resp_max_us"] and p["verdict"] == "ok"


def test_a_missed_declared_deadline_exits_1(
    relay_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    timed = scenario(tmp_path, "[timing.PARENT]\ndeadline_us = 100\n")
    code, out, _ = run(["timing", str(relay_log), "--scenario", str(timed)], capsys)
    assert code == 1
    assert "MISSED" in out and "PARENT" in out
    # the repaired declaration passes
    timed = scenario(tmp_path, "[timing.PARENT]\ndeadline_us = 100000\n")
    assert run(["timing", str(relay_log), "--scenario", str(timed)], capsys)[0] == 0


def test_a_declared_wcet_below_the_run_is_a_violation_exit_1(
    relay_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    timed = scenario(tmp_path, "[timing.LOCAL]\nwcet_us = 100\nmin_interarrival_us = 50000\n")
    code, out, _ = run(["timing", str(relay_log), "--scenario", str(timed), "--json"], capsys)
    assert code == 1
    local = next(p for p in json.loads(out)["processes"] if p["name"] == "LOCAL")
    assert local["verdict"] == "VIOLATION" and isinstance(local["verdict_seq"], int)


def test_bad_timing_in_the_scenario_is_exit_2_with_file_and_line(
    relay_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    timed = scenario(tmp_path, "[timing.PARENT]\nperiod_us = 0\n")
    code, _, err = run(["timing", str(relay_log), "--scenario", str(timed)], capsys)
    assert code == 2
    assert err.startswith(f"error: {timed}:7: timing.PARENT.period_us: must be > 0")
    timed = scenario(tmp_path, "[timing.NOBODY]\nwcet_us = 1\n")
    code, _, err = run(["timing", str(relay_log), "--scenario", str(timed)], capsys)
    assert code == 2 and "no process 'NOBODY'" in err and "Traceback" not in err


def test_not_a_log_is_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bogus = tmp_path / "x.mcap"
    bogus.write_bytes(b"not mcap")
    code, _, err = run(["timing", str(bogus)], capsys)
    assert code == 2 and err.startswith("error: ") and len(err.strip().splitlines()) == 1


def test_verify_timing_adds_the_verdicts_to_the_audit(
    relay_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run(["verify", str(relay_log), "--timing"], capsys)
    assert code == 0 and "all invariants hold" in out and "no bound exceeded" in out
    code, out, _ = run(["verify", str(relay_log), "--timing", "--json"], capsys)
    obj = json.loads(out)
    assert code == 0 and obj["ok"] and obj["logs"][0]["timing"]["ok"]
    assert {p["name"] for p in obj["logs"][0]["timing"]["processes"]} == {
        "PARENT",
        "LOCAL",
        "REMOTE",
    }
    # without --timing the audit has no timing part
    code, out, _ = run(["verify", str(relay_log), "--json"], capsys)
    assert "timing" not in json.loads(out)["logs"][0]


def test_verify_timing_fails_on_a_missed_deadline_in_the_logs_scenario(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    timed = scenario(tmp_path, "[timing.PARENT]\ndeadline_us = 100\n")
    log = tmp_path / "timed.mcap"
    assert run(["record", str(timed), "-o", str(log), "--quiet"], capsys)[0] == 0
    code, out, _ = run(["verify", str(log), "--timing"], capsys)
    assert code == 1 and "all invariants hold" in out and "MISSED" in out
    assert run(["timing", str(log)], capsys)[0] == 1  # the log's own scenario


def test_a_chain_given_on_the_command_line_is_timed(
    relay_log: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run(["timing", str(relay_log), "--chain", "PARENT,REMOTE", "--json"], capsys)
    (chain,) = json.loads(out)["chains"]
    assert code == 0 and chain["path"] == ["PARENT", "REMOTE"] and chain["instances"] > 0
    assert chain["lat_max_us"] <= chain["bound_us"]
    code, _, err = run(["timing", str(relay_log), "--chain", "PARENT"], capsys)
    assert code == 2 and "two or more" in err
    code, _, err = run(["timing", str(relay_log), "--chain", "PARENT,NOBODY"], capsys)
    assert code == 2 and "no process 'NOBODY'" in err
