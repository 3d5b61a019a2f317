"""The seed ledger: one row per unit of a campaign (a fuzz slice, an exploration).

Every campaign appends its units' verdicts to a SQLite file (``logs/ledger.sqlite``
by default): which yamabico (version, and git commit when run from a checkout),
which command and configuration (a hash of everything that shapes the runs but
the seed), which seed or schedule, the verdict, the invariants or properties that
failed, how long it took and where its counterexample is. This is how a fleet of
campaigns keeps track of what was tried, as TigerBeetle's fuzz orchestrator does
with its commit/fuzzer/seed/verdict records.

Rows are keyed by ``(command, config_hash, commit, unit)``: a campaign run again over
the same seeds replaces its rows by equal ones (every column but ``duration_s``,
which is measured), and ``--resume`` skips the units that already passed with
the same configuration on the same code (:meth:`Ledger.passed`). Only the
process that reads the engine's results writes: workers never touch the file,
so a cluster needs no shared database.
"""

from __future__ import annotations

import functools
import sqlite3
import subprocess
from collections.abc import Iterator
from dataclasses import astuple, dataclass, fields
from pathlib import Path
from types import TracebackType

from yamabico import __version__
from yamabico.errors import YamabicoError
from yamabico.outputs import check_folder

#: Where a campaign's ledger is, relative to its output folder.
LEDGER_NAME = "ledger.sqlite"
PASS = "pass"
FAIL = "fail"

_SCHEMA = """
CREATE TABLE IF NOT EXISTS units (
    command TEXT NOT NULL,
    config_hash TEXT NOT NULL,
    commit_id TEXT NOT NULL,
    position INTEGER NOT NULL,
    unit TEXT NOT NULL,
    runs INTEGER NOT NULL,
    verdict TEXT NOT NULL,
    failed TEXT NOT NULL,
    duration_s REAL NOT NULL,
    counterexample TEXT,
    version TEXT NOT NULL,
    PRIMARY KEY (command, config_hash, commit_id, unit)
)
"""


@dataclass(frozen=True, slots=True)
class Row:
    """One unit's verdict."""

    command: str  # "fuzz", "explore"
    config_hash: str  # what shapes the runs, but the seed (hex)
    commit_id: str  # the git commit of yamabico, or "" when not known
    position: int  # the unit's place in its campaign (for the order of rows)
    unit: str  # the seed or schedule, as the command can run it again
    runs: int  # machines run (examples of a fuzz slice)
    verdict: str  # PASS or FAIL
    failed: str  # the failed invariant/property ids, comma-separated ("" when none)
    duration_s: float  # wall-clock of the unit on its worker
    counterexample: str | None  # the counterexample's log, when one was written
    version: str = __version__

    def to_dict(self) -> dict[str, object]:
        """The row as ``yamabico ledger --json`` prints it."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


_COLUMNS = ", ".join(f.name for f in fields(Row))


@functools.cache
def source_commit() -> str:
    """The git commit yamabico runs from, or ``""`` when it is not a git checkout."""
    here = Path(__file__).resolve().parent
    try:
        done = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return ""
    out = done.stdout.strip()
    return out if done.returncode == 0 and len(out) == 40 else ""


class Ledger:
    """A ledger file, opened for reading and appending."""

    def __init__(self, path: str | Path, *, create: bool = True) -> None:
        self.path = Path(path)
        if not create and not self.path.is_file():
            raise YamabicoError(f"no ledger at {self.path} (a campaign writes one: yamabico fuzz)")
        if create:
            check_folder(self.path, what="ledger")  # a folder, a missing or read-only folder
        try:
            self._db = sqlite3.connect(self.path)
            self._db.execute(_SCHEMA)
            self._db.commit()
        except sqlite3.Error as exc:
            raise YamabicoError(f"{self.path} is not a yamabico ledger ({exc})") from None

    def record(self, row: Row) -> None:
        """Add a unit's row, replacing the one of the same unit (the same campaign)."""
        marks = ", ".join("?" for _ in fields(Row))
        try:
            self._db.execute(
                f"INSERT OR REPLACE INTO units ({_COLUMNS}) VALUES ({marks})", astuple(row)
            )
            self._db.commit()
        except sqlite3.Error as exc:
            raise YamabicoError(f"cannot write the ledger {self.path}: {exc}") from None

    def passed(self, command: str, config_hash: str, commit_id: str) -> set[str]:
        """The units of this campaign that passed before, on the same code."""
        cur = self._db.execute(
            "SELECT unit FROM units WHERE command = ? AND config_hash = ? AND commit_id = ? "
            "AND verdict = ?",
            (command, config_hash, commit_id, PASS),
        )
        return {unit for (unit,) in cur}

    def rows(self, *, failures: bool = False) -> Iterator[Row]:
        """Every row (or the failed ones), campaign by campaign, in their units' order."""
        where = "WHERE verdict = ?" if failures else ""
        cur = self._db.execute(
            f"SELECT {_COLUMNS} FROM units {where} "
            "ORDER BY command, config_hash, commit_id, position, unit",
            (FAIL,) if failures else (),
        )
        for values in cur:
            yield Row(*values)

    def close(self) -> None:
        """Close the file."""
        self._db.close()

    def __enter__(self) -> Ledger:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
