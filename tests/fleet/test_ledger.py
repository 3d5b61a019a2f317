"""The seed ledger keeps one row per unit, the same rows for the same seeds, and says
which units passed before (what ``--resume`` skips)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from yamabico.errors import YamabicoError
from yamabico.fleet.ledger import FAIL, PASS, Ledger, Row, source_commit


def row(unit: str, position: int, verdict: str = PASS, **kw: object) -> Row:
    base = Row("fuzz", "abc", "c0ffee", position, unit, 50, verdict, "", 1.0, None)
    return replace(base, **kw)  # type: ignore[arg-type]


def test_rows_come_back_in_their_units_order_and_a_unit_run_again_replaces_its_row(
    tmp_path: Path,
) -> None:
    path = tmp_path / "ledger.sqlite"
    with Ledger(path) as ledger:
        ledger.record(row("seed 9", 1, FAIL, failed="buffers-freed", counterexample="c.mcap"))
        ledger.record(row("seed 0", 0))
        ledger.record(row("seed 0", 0, duration_s=2.5))  # the same unit again
    with Ledger(path, create=False) as ledger:
        rows = list(ledger.rows())
        assert [r.unit for r in rows] == ["seed 0", "seed 9"]
        assert rows[0].duration_s == 2.5
        assert [r.unit for r in ledger.rows(failures=True)] == ["seed 9"]


def test_passed_units_are_those_of_the_same_command_configuration_and_code(
    tmp_path: Path,
) -> None:
    with Ledger(tmp_path / "l.sqlite") as ledger:
        ledger.record(row("seed 0", 0))
        ledger.record(row("seed 1", 1, FAIL))
        ledger.record(row("seed 2", 2, config_hash="other"))
        ledger.record(row("seed 3", 3, commit_id="older"))
        ledger.record(row("seed 4", 4, command="explore"))
        assert ledger.passed("fuzz", "abc", "c0ffee") == {"seed 0"}


def test_a_file_that_is_not_a_ledger_is_refused_and_left_alone(tmp_path: Path) -> None:
    bad = tmp_path / "notes.sqlite"
    bad.write_text("my notes")
    with pytest.raises(YamabicoError, match="not a yamabico ledger"):
        Ledger(bad)
    assert bad.read_text() == "my notes"
    with pytest.raises(YamabicoError, match="no ledger at"):
        Ledger(tmp_path / "missing.sqlite", create=False)


def test_the_commit_is_a_full_hash_or_unknown() -> None:
    commit = source_commit()
    assert commit == "" or (len(commit) == 40 and int(commit, 16) >= 0)


def test_a_ledger_in_a_missing_folder_or_named_as_a_folder_is_refused(tmp_path: Path) -> None:
    with pytest.raises(YamabicoError, match="does not exist"):
        Ledger(tmp_path / "nowhere" / "ledger.sqlite")
    with pytest.raises(YamabicoError, match="is a folder"):
        Ledger(tmp_path)
