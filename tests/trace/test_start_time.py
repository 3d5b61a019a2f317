"""The writer's start time: log times offset by it, the metadata says it, the reader takes it
off again; a bad value is refused."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

from tests.trace.strategies import ping_pong
from yamabico.errors import NotALogError
from yamabico.trace import events as ev
from yamabico.trace.reader import open_log
from yamabico.trace.writer import EVENTS_TOPIC, McapWriter

START = 410_227_200 * 10**9


def _write(path: Path, start: int | None) -> None:
    with McapWriter(path, scenario_name="s", seed=0, start_time_ns=start) as w:
        w.add_channel("/x", {"title": "x", "type": "object"})
        for e in ping_pong():
            w.emit(e)
            w.write_channel("/x", e.t, {"t": e.t})


@pytest.mark.parametrize("start", [None, START])
def test_log_times_are_start_plus_t_and_the_reader_takes_the_start_off(
    tmp_path: Path, start: int | None
) -> None:
    path = tmp_path / "s.mcap"
    _write(path, start)
    with path.open("rb") as f:
        reader = make_reader(f)
        times = [(m.log_time, m.publish_time) for _s, _c, m in reader.iter_messages()]
        (meta,) = list(reader.iter_metadata())
    events = ping_pong()
    offset = 0 if start is None else start
    assert times[::2] == [(offset + e.t * 1000,) * 2 for e in events]
    assert ("start_time_ns" in meta.metadata) == (start is not None)
    with open_log(path) as log:
        assert log.start_time_ns == offset
        assert [(t, obj["t"]) for _topic, t, obj in log.channel_messages()] == [
            (e.t, e.t) for e in events
        ]
        assert [(t, obj["t"]) for _topic, t, obj in log.channel_messages()] == [
            (r[1], r[2]["t"]) for r in log.records() if isinstance(r, tuple)
        ]


@pytest.mark.parametrize("bad", [-1, 2**64])
def test_a_start_time_that_is_no_mcap_time_is_refused(tmp_path: Path, bad: int) -> None:
    with pytest.raises(ValueError, match="not an MCAP time"):
        McapWriter(tmp_path / "x.mcap", scenario_name="s", seed=0, start_time_ns=bad)


def test_the_start_time_is_no_extra_key(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="start_time_ns"):
        McapWriter(
            tmp_path / "x.mcap", scenario_name="s", seed=0, extra_metadata={"start_time_ns": "1"}
        )


def test_a_log_whose_start_time_is_not_a_number_is_not_a_log(tmp_path: Path) -> None:
    path = tmp_path / "bad.mcap"
    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        w.add_metadata(
            "yamabico.run",
            {
                "format_version": ev.FORMAT_VERSION,
                "scenario": "s",
                "seed": "0",
                "start_time_ns": "soon",
            },
        )
        schema = w.register_schema("yamabico.trace.Event", "jsonschema", b"{}")
        channel = w.register_channel(EVENTS_TOPIC, "json", schema)
        for e in ping_pong():
            w.add_message(channel, e.t * 1000, ev.encode(e), e.t * 1000)
        w.finish()  # type: ignore[no-untyped-call]
    with pytest.raises(NotALogError, match="start_time_ns metadata \\('soon'\\) is not an integer"):
        open_log(path)
