"""``yamabico explore`` takes a generated machine (a fuzz-form ``.toml``) as its target.

The machine: A on PU a and B on PU b each send once to R on PU c, over lines of
equal latency, so both messages land at the same instant; a property planted with
the assumption that R hears A first. The default schedule passes it; one ``order``
choice breaks it, and the counterexample is a fuzz-form ``.toml`` with the schedule
and a log recorded under it.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.cli.test_explore_cli import run_main
from yamabico.explore import Limits, dfs
from yamabico.explore.fuzzform import fuzz_target, write_fuzz_counterexample
from yamabico.fuzz.ops import OpSend, OpWait
from yamabico.fuzz.reproduce import fuzz_schedule
from yamabico.fuzz.scenario import (
    FuzzScenario,
    LinkSpec,
    ProcessSpec,
    PuSpec,
    build_machine,
    parse_scenario,
    to_toml,
)
from yamabico.kernel.choice import ScheduleChooser
from yamabico.props import parse
from yamabico.trace.reader import open_log
from yamabico.trace.writer import McapWriter

A_FIRST = """# id: a-first
until msg_receive {dst_name = "R" and src_name = "A"}:
  no msg_receive {dst_name = "R" and src_name = "B"}
"""


def two_senders() -> str:
    """The fuzz-form text of the machine."""
    machine = FuzzScenario(
        pus=(PuSpec("a"), PuSpec("b"), PuSpec("c")),
        links=(LinkSpec("a", "c", 500, 0), LinkSpec("b", "c", 500, 0)),
        processes=(
            ProcessSpec("c", 1, "R", 5, ops=(OpWait(), OpWait())),
            ProcessSpec("a", 1, "A", 5, servers=(("c", 1),), ops=(OpSend(("c", 1), 1, 1),)),
            ProcessSpec("b", 1, "B", 5, servers=(("c", 1),), ops=(OpSend(("c", 1), 1, 2),)),
        ),
        name="two-senders",
        until_us=100_000,
    )
    return to_toml(machine)


def test_a_generated_machine_is_explored_and_its_race_found() -> None:
    target = fuzz_target(two_senders(), 0, props=parse(A_FIRST))
    default = dfs(target, Limits(max_deviations=0))
    assert default.runs == 1 and not default.failures  # the default: A's first
    found = dfs(target, Limits(max_deviations=1))
    assert found.failures
    first = found.failures[0]
    assert first.failed == ("property:a-first",)
    ((i, _option),) = first.deviations  # one tie between the PUs taken otherwise
    assert first.labels[i].startswith("order ")


def _files(tmp_path: Path) -> tuple[Path, Path]:
    """The two-senders machine and its property ``a-first``, as files."""
    scenario = tmp_path / "two-senders.toml"
    scenario.write_text(two_senders(), encoding="utf-8")
    props = tmp_path / "a-first.props"
    props.write_text(A_FIRST, encoding="utf-8")
    return scenario, props


def test_explore_writes_a_fuzz_form_counterexample(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario, props = _files(tmp_path)
    out_dir = tmp_path / "ce"
    args = ["explore", str(scenario), "--props", str(props), "--out", str(out_dir), "--json"]
    code, out, _ = run_main([*args, "--max-deviations", "0"], capsys)
    assert code == 0, out  # the default schedule passes
    code, out, _ = run_main([*args, "--max-deviations", "1"], capsys)
    assert code == 1, out
    ce = json.loads(out)["counterexample"]
    assert ce["failed"] == ["property:a-first"] and len(ce["deviations"]) == 1
    toml = Path(ce["scenario"]).read_text(encoding="utf-8")
    assert 'form = "fuzz-1"' in toml and "[explore]\nschedule = " in toml
    # the log holds the failing schedule: verify with the property finds it there
    code, out, _ = run_main(["verify", ce["log"], "--props", str(props)], capsys)
    assert code == 1 and "a-first" in out
    with open_log(ce["log"]) as log:
        assert log.metadata["schedule"] == json.dumps(ce["deviations"])
    # exploring the counterexample itself is refused: it replays a schedule
    code, _, err = run_main(["explore", ce["scenario"]], capsys)
    assert code == 2 and "[explore]" in err


def _log_under(text: str, deviations: tuple[tuple[int, int], ...], path: Path) -> None:
    """Record ``text``'s machine under ``deviations`` into a log that carries ``text``."""
    scenario = parse_scenario(text)
    with McapWriter(path, scenario_name=scenario.name, scenario_text=text, seed=0) as writer:
        machine = build_machine(scenario, seed=0, sink=writer)
        machine.chooser = ScheduleChooser(deviations)
        machine.run(scenario.until_us, max_events=scenario.max_events)


def test_reproduce_re_runs_a_fuzz_form_counterexample_under_its_schedule(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario, props = _files(tmp_path)
    out_dir = tmp_path / "ce"
    args = ["explore", str(scenario), "--props", str(props), "--out", str(out_dir)]
    code, out, _ = run_main([*args, "--max-deviations", "1"], capsys)
    assert code == 1, out
    ce_log = next(out_dir.glob("*.mcap"))
    assert f"re-run:         yamabico reproduce {ce_log}" in out.splitlines()
    code, out, _ = run_main(["reproduce", str(ce_log), "--json"], capsys)
    assert code == 0, out
    verdict = json.loads(out)
    assert verdict["identical"] and verdict["compared"] > 0
    # the events of the log are those of the failing schedule, not of the default one
    with open_log(ce_log) as log:
        text = log.scenario_text
        deviations = tuple(tuple(d) for d in json.loads(log.metadata["schedule"]))
        recorded = list(log.events())
    assert text is not None and fuzz_schedule(text) == deviations
    default = tmp_path / "default.mcap"
    _log_under(text, (), default)  # planted: the counterexample's text, the default's events
    with open_log(default) as log:
        assert list(log.events()) != recorded
    code, out, _ = run_main(["reproduce", str(default), "--json"], capsys)
    assert code == 1, out
    assert json.loads(out)["divergence"] is not None
    again = tmp_path / "again.mcap"
    _log_under(text, deviations, again)  # repaired: the same text under its own schedule
    code, out, _ = run_main(["reproduce", str(again)], capsys)
    assert code == 0 and ": identical, " in out, out
    # written again from the machine and the schedule: the same log, byte for byte
    files = write_fuzz_counterexample(
        two_senders(), 0, deviations, tmp_path / "ce2", failed=("property:a-first",)
    )
    assert files.log.name == ce_log.name
    assert files.log.read_bytes() == ce_log.read_bytes()


def test_a_malformed_schedule_of_a_fuzz_form_log_is_one_error_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = two_senders() + "\n[explore]\nschedule = [[3, 1], [2, 1]]\n"
    with McapWriter(tmp_path / "bad2.mcap", scenario_name="x", scenario_text=text, seed=0) as w:
        m = build_machine(parse_scenario(two_senders()), seed=0, sink=w)
        m.run(1000)
    code, _, err = run_main(["reproduce", str(tmp_path / "bad2.mcap")], capsys)
    assert code == 2 and err.startswith("error: ") and "positions must increase" in err
    assert len(err.strip().splitlines()) == 1


def test_recording_a_fuzz_form_counterexample_shows_its_failing_schedule(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    deviations = ((0, 1),)  # the one deviation that puts B's message first
    files = write_fuzz_counterexample(
        two_senders(), 0, deviations, tmp_path / "ce", failed=("property:a-first",)
    )
    _, props = _files(tmp_path)
    code, out, _ = run_main(["verify", str(files.log), "--props", str(props)], capsys)
    assert code == 1 and "a-first" in out  # the counterexample fails ...
    again = tmp_path / "again.mcap"
    code, out, _ = run_main(["record", str(files.scenario), "-o", str(again)], capsys)
    assert code == 0, out
    with open_log(files.log) as ce, open_log(again) as rec:
        assert list(rec.events()) == list(ce.events())  # ... and so does its recording
        assert rec.metadata["schedule"] == json.dumps([list(d) for d in deviations])
    code, out, _ = run_main(["verify", str(again), "--props", str(props)], capsys)
    assert code == 1 and "a-first" in out
    code, out, _ = run_main(["reproduce", str(again), "--json"], capsys)
    assert code == 0 and json.loads(out)["identical"], out
    # Planted: the same machine without its schedule is the default run, which passes.
    default = tmp_path / "default.mcap"
    _log_under(files.scenario.read_text(encoding="utf-8"), (), default)
    with open_log(default) as log, open_log(again) as rec:
        assert list(log.events()) != list(rec.events())
    code, out, _ = run_main(["verify", str(default), "--props", str(props)], capsys)
    assert code == 0, out
