"""Columnar output: rows are sent in batches, the output is attached once, on first use."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from tests.replay.helpers import kernel_events, read_rrd, replay_to
from yamabico.replay import timeline
from yamabico.replay.columns import Recorder, Track


class FakeRecorder(Recorder):
    """Records what would be sent."""

    __slots__ = ("sent",)

    def __init__(self) -> None:
        super().__init__(None, lambda: None)  # type: ignore[arg-type]
        self.sent: list[tuple[str, list[int], list[int], list[Any]]] = []

    def send(self, entity: str, t_us: Any, seq: Any, cols: Any) -> None:
        self.sent.append((entity, list(t_us), list(seq), list(cols)))


def test_a_track_sends_its_rows_as_columns() -> None:
    rec = FakeRecorder()
    seen: list[list[list[Any]]] = []

    def build(values: list[list[Any]]) -> list[Any]:
        seen.append(values)
        return []

    track = Track(rec, "/x", build)
    for i in range(5):
        track.add((i * 10, i, f"line {i}", "INFO"))
    track.flush()
    assert rec.sent == [("/x", [0, 10, 20, 30, 40], [0, 1, 2, 3, 4], [])]
    assert seen == [[["line 0", "line 1", "line 2", "line 3", "line 4"], ["INFO"] * 5]]
    assert track.rows == [] and track.rows_sent == 5
    track.flush()  # nothing left: nothing sent
    assert len(rec.sent) == 1


def test_flush_all_sends_every_track_that_has_rows() -> None:
    rec = FakeRecorder()
    full, partial = Track(rec, "/full", lambda v: []), Track(rec, "/partial", lambda v: [])
    Track(rec, "/empty", lambda v: [])
    for i in range(4):
        full.add((i, i, 0.0))
    partial.add((0, 0, 0.0))
    rec.flush_all()
    assert [(s[0], s[2]) for s in rec.sent] == [("/full", [0, 1, 2, 3]), ("/partial", [0])]


def test_static_data_waits_for_the_output() -> None:
    attached: list[str] = []

    class Rec:
        def __init__(self) -> None:
            self.logged: list[str] = []

        def log(self, entity: str, *archetypes: Any, static: bool) -> None:
            self.logged.append(entity)

    rec = Rec()
    recorder = Recorder(rec, lambda: attached.append("now"))  # type: ignore[arg-type]
    recorder.log_static("/a")
    assert rec.logged == [] and attached == []
    recorder.ensure_attached()
    recorder.ensure_attached()
    assert attached == ["now"] and rec.logged == ["/a"]
    recorder.log_static("/b")
    assert rec.logged == ["/a", "/b"]


def test_many_batches_read_back_whole_and_in_order(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(timeline, "_CHECK_EVERY", 15)  # send every 16 events
    events = kernel_events(until_us=100_000)
    small, whole = tmp_path / "small.rrd", tmp_path / "whole.rrd"
    replay_to(small, events, check=False)
    monkeypatch.setattr(timeline, "_CHECK_EVERY", (1 << 40) - 1)  # send at the end only
    replay_to(whole, events, check=False)
    a, b = read_rrd(small), read_rrd(whole)
    assert len(a.entity("/rcs/log")) > 200
    for entity in ("/rcs/log", "/rcs/brain/WALW/state", "/rcs/brain/buffers"):
        assert _without_ids(a.entity(entity)) == _without_ids(b.entity(entity))


def _without_ids(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if k != "rerun.controls.RowId"} for r in rows]
