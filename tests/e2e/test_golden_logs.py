"""The trace contract, pinned: every built-in scenario and a set of generated machines
record to the same bytes as when the expected hashes were written.

A change of how the kernel or the writer works must keep these logs byte-identical.
A deliberate change of what a log holds (a new channel, a new metadata key) updates
``golden/hashes.json`` in a commit of its own that says why: run this module with
``YAMABICO_UPDATE_GOLDEN=1 pytest -n 0 tests/e2e/test_golden_logs.py`` to
rewrite it.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import pytest

from yamabico.fuzz.record import record_fuzz
from yamabico.sim import builtins
from yamabico.sim.recording import record

GOLDEN = Path(__file__).parent / "golden"
HASHES = GOLDEN / "hashes.json"
BUILTINS = tuple(builtins.names())
MACHINES = tuple(sorted(p.name for p in GOLDEN.glob("machine-*.toml")))


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _record(name: str, out: Path) -> str:
    if name in BUILTINS:
        record(builtins.load(name), 0, out)
    else:
        record_fuzz((GOLDEN / name).read_text(), 0, out)
    return _digest(out)


def _expected() -> dict[str, str]:
    data: dict[str, str] = json.loads(HASHES.read_text())
    return data


@pytest.mark.parametrize("name", BUILTINS + MACHINES)
def test_log_is_byte_identical_to_the_pinned_one(name: str, tmp_path: Path) -> None:
    got = _record(name, tmp_path / "run.mcap")
    if os.environ.get("YAMABICO_UPDATE_GOLDEN"):
        pinned = _expected() if HASHES.exists() else {}
        pinned[name] = got
        HASHES.write_text(json.dumps(dict(sorted(pinned.items())), indent=2) + "\n")
        return
    assert got == _expected()[name], f"{name}: the log's bytes changed"


def test_every_pinned_log_is_still_recorded() -> None:
    assert set(_expected()) == set(BUILTINS + MACHINES)
