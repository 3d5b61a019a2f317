"""``LogReader.record_batches``: the records of ``records()``, a list per chunk."""

from __future__ import annotations

from pathlib import Path

from yamabico.sim.builtins import resolve
from yamabico.sim.recording import record
from yamabico.trace.reader import open_log


def test_record_batches_are_records_in_lists(tmp_path: Path) -> None:
    log = tmp_path / "c.mcap"
    record(resolve("crossing"), 0, log, duration_us=3_000_000)
    topics = ["/sim/pose", "/sim/motion"]
    with open_log(log) as r:
        flat = list(r.records(topics))
    with open_log(log) as r:
        batches = list(r.record_batches(topics))
        assert r.complete
    assert len(batches) > 1 and all(isinstance(b, list) for b in batches)
    assert [x for b in batches for x in b] == flat
    assert any(type(x) is tuple for x in flat) and any(type(x) is not tuple for x in flat)
