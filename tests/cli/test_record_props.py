"""``yamabico record --props``: properties checked online; the same verdicts as
``verify`` on the recorded log; ``--stop-on-violation``; a log cut short."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.cli.test_verify_cli import run
from yamabico.cli.propcheck import Online
from yamabico.props import check, load
from yamabico.sim.builtins import resolve
from yamabico.sim.recording import record
from yamabico.trace.reader import open_log

WALW_PROPS = Path(__file__).parents[2] / "scenarios" / "props" / "walw.props"
STRICT = (
    "# id: cd-answers-fast\n"
    'globally: msg_send as R {dst_name = "CD" and key = 0}\n'
    "  causes msg_send {src = @R.dst and dst = @R.src} within 100 ms\n"
    "# id: never-turns\n"
    'globally: no msg_send {dst_name = "CD"}\n'
)


def _witnesses(report: object) -> list[tuple[str, int, int, int | None]]:
    return [
        (w.name, w.seq, w.at_t, w.deadline)
        for r in report.results  # type: ignore[attr-defined]
        for w in r.violations
    ]


def test_online_and_offline_verdicts_are_identical(tmp_path: Path) -> None:
    f = tmp_path / "strict.props"
    f.write_text(STRICT)
    props = load(WALW_PROPS) + load(f)
    online = Online(props, stop_on_violation=False)
    log = tmp_path / "l.mcap"
    record(resolve("l-corner"), 0, log, watch=online)
    live, offline = online.report(), check(log, props)
    assert not live.ok  # the strict properties fail: the comparison is not of empty lists
    assert [(r.id, r.verdict, r.count, r.pending) for r in live.results] == [
        (r.id, r.verdict, r.count, r.pending) for r in offline.results
    ]
    assert _witnesses(live) == _witnesses(offline)


def test_stop_on_violation_ends_the_run_with_reason_property(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "strict.props"
    f.write_text(STRICT)
    out = tmp_path / "run.mcap"
    # (no --quiet: -q prints nothing, and these lines are what is checked)
    args = ["record", "l-corner", "-o", str(out), "--props", str(f)]
    code, text, _ = run([*args, "--stop-on-violation"], capsys)
    assert code == 1 and "run_end    property at" in text and "FAIL     never-turns" in text
    with open_log(out) as log:
        events = list(log.events())
    assert events[-1].reason == "property"  # type: ignore[union-attr]
    code, text, _ = run(["record", "l-corner", "-o", str(tmp_path / "w.mcap"),
                         "--props", str(WALW_PROPS)], capsys)  # fmt: skip
    assert code == 0 and "properties 11 of 11 hold" in text


def test_a_log_cut_short_is_judged_up_to_its_cut(tmp_path: Path) -> None:
    log = tmp_path / "l.mcap"
    record(resolve("l-corner"), 0, log)
    data = log.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    prop = 'globally: msg_send {dst_name = "LEG"} causes run_end'
    whole, half = check(log, prop), check(cut, prop)
    assert whole.complete and whole.ok and whole.results[0].pending == 0
    assert not half.complete and half.problem and half.events < whole.events
    # the obligations still open at the cut are pending, not violations
    assert half.ok and half.results[0].pending > 0
