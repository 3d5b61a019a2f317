"""``LogReader.records``: events and channel messages in one pass, as the two passes read them."""

from __future__ import annotations

import struct
import tracemalloc
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.writer import CompressionType, IndexType, Writer

from tests.trace.strategies import any_event, ping_pong, write_log
from tests.trace.test_reader import RUN_META, foreign_log, metadata_end
from yamabico.errors import NotALogError
from yamabico.trace import events as ev
from yamabico.trace.events import Event
from yamabico.trace.mcapfile import MAGIC
from yamabico.trace.reader import MalformedEventError, open_log
from yamabico.trace.writer import McapWriter

TOPICS = ("/sim/pose", "/sim/note")
Record = Event | tuple[str, int, Any]
_settings = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def sim_log(path: Path, events: list[Event], *, chunk_size: int = 1024) -> list[Record]:
    """Write ``events`` with a pose before every third one and a note after every fifth."""
    written: list[Record] = []
    writer = McapWriter(path, scenario_name="pingpong", seed=0, chunk_size=chunk_size)
    writer.add_channel("/sim/pose", {"type": "object"})
    writer.add_channel("/sim/note", {"type": "object"})
    for i, e in enumerate(events):
        if i % 3 == 0:
            pose = {"x": float(i), "y": 0.5}
            writer.write_channel("/sim/pose", e.t, pose)
            written.append(("/sim/pose", as_logged(e.t), pose))
        writer.emit(e)
        written.append(e)
        if i % 5 == 0:
            note = {"text": f"after {e.seq}", "n": [i]}
            writer.write_channel("/sim/note", e.t + 1, note)
            written.append(("/sim/note", as_logged(e.t + 1), note))
    writer.close()
    return written


def as_logged(t_us: int) -> int:
    """A message's time as read back: MCAP's log time is an unsigned count of nanoseconds."""
    return min(max(t_us * 1000, 0), 2**64 - 1) // 1000


def two_passes(path: Path, topics: tuple[str, ...] | None) -> tuple[list[Event], list[Any], Any]:
    """What ``events`` and ``channel_messages`` read, and how ``events`` ends."""
    with open_log(path) as log:
        events = list(log.events())
        messages = list(log.channel_messages(None if topics is None else list(topics)))
        return events, messages, (log.complete, log.problem, log.message_counts)


def one_pass(path: Path, topics: tuple[str, ...] | None) -> tuple[list[Record], Any]:
    """What ``records`` reads, and how it ends."""
    with open_log(path) as log:
        got = list(log.records(topics))
        return got, (log.complete, log.problem, log.message_counts)


def split(records: list[Record]) -> tuple[list[Event], list[Any]]:
    """The events and the channel messages of a stream of records."""
    return (
        [r for r in records if not isinstance(r, tuple)],
        [r for r in records if isinstance(r, tuple)],
    )


def records_of(raw: bytes) -> list[tuple[int, int, int]]:
    """``(offset, opcode, body length)`` of every top-level MCAP record of a file."""
    out, offset = [], len(MAGIC)
    while offset + 9 <= len(raw):
        opcode, length = struct.unpack_from("<BQ", raw, offset)
        out.append((offset, opcode, length))
        offset += 9 + length
    return out


# -- whole logs -----------------------------------------------------------------


def test_records_come_in_the_order_they_were_written(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    written = sim_log(path, ping_pong(20))
    got, (complete, problem, counts) = one_pass(path, TOPICS)
    assert got == written
    assert complete and problem is None
    run = [r for r in written if not isinstance(r, tuple)]
    assert counts == {
        "/rcs/events": len(run),
        "/sim/pose": len(run[::3]),
        "/sim/note": len(run[::5]),
    }


def test_records_hold_what_events_and_channel_messages_read(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    sim_log(path, ping_pong(20), chunk_size=300)
    for topics in (TOPICS, ("/sim/note",), None, ()):
        got, end = one_pass(path, topics)
        events, messages, want_end = two_passes(path, topics)
        assert split(got) == (events, messages)
        assert end == want_end


def test_without_topics_records_are_the_events(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    sim_log(path, ping_pong(5))
    with open_log(path) as log:
        assert list(log.records(())) == list(log.events())
        assert list(log.records(["/sim/note"])) == [
            r for r in log.records() if not isinstance(r, tuple) or r[0] == "/sim/note"
        ]


def test_the_events_channel_is_never_a_topic(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    sim_log(path, ping_pong(3))
    with open_log(path) as log:
        assert list(log.records(["/rcs/events"])) == list(log.events())


@_settings
@given(events=st.lists(any_event, max_size=40), chunk_size=st.sampled_from([256, 4096]))
def test_random_events_of_every_kind_read_back(
    tmp_path: Path, events: list[Event], chunk_size: int
) -> None:
    path = tmp_path / "random.mcap"
    written = sim_log(path, events, chunk_size=chunk_size)
    got, (complete, _, _) = one_pass(path, TOPICS)
    assert got == written
    assert complete == (bool(events) and isinstance(events[-1], ev.RunEnd))


@pytest.mark.parametrize(
    "options",
    [
        {"use_chunking": False},
        {"compression": CompressionType.NONE, "chunk_size": 300},
        {"compression": CompressionType.LZ4, "chunk_size": 300},
        {  # no summary section at all
            "chunk_size": 300,
            "index_types": IndexType.NONE,
            "repeat_channels": False,
            "repeat_schemas": False,
            "use_statistics": False,
            "use_summary_offsets": False,
        },
    ],
    ids=["unchunked", "uncompressed", "lz4", "no-summary"],
)
def test_logs_of_other_mcap_writers(tmp_path: Path, options: dict[str, Any]) -> None:
    run = ping_pong(10)
    path = foreign_log(tmp_path / "foreign.mcap", [ev.encode(e) for e in run], **options)
    got, end = one_pass(path, None)
    assert got == run
    assert end == (True, None, {"/rcs/events": len(run)})


def test_an_empty_log(tmp_path: Path) -> None:
    path = write_log(tmp_path / "empty.mcap", [])
    assert one_pass(path, TOPICS) == ([], (False, "the log holds no events", {}))


# -- logs cut short ------------------------------------------------------------------


@pytest.fixture(scope="module")
def cut_source(tmp_path_factory: pytest.TempPathFactory) -> tuple[bytes, list[Record]]:
    path = tmp_path_factory.mktemp("cut") / "run.mcap"
    written = sim_log(path, ping_pong(15), chunk_size=700)
    return path.read_bytes(), written


def check_cut(tmp_path: Path, data: bytes, written: list[Record], cut: int) -> None:
    """A log cut at ``cut`` reads as a prefix of what was written, as the two passes read it."""
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[:cut])
    if cut < metadata_end(data):
        with pytest.raises(NotALogError):
            open_log(path)
        return
    got, end = one_pass(path, TOPICS)
    assert got == written[: len(got)]
    events, messages, want_end = two_passes(path, TOPICS)
    assert split(got) == (events, messages)
    assert end == want_end
    complete, problem, _ = end
    assert not complete and problem is not None and "cut short" in problem


@_settings
@given(data=st.data())
def test_a_log_cut_at_any_byte(
    tmp_path: Path, cut_source: tuple[bytes, list[Record]], data: st.DataObject
) -> None:
    raw, written = cut_source
    cut = data.draw(st.integers(min_value=0, max_value=len(raw) - 1), label="cut")
    check_cut(tmp_path, raw, written, cut)


def test_a_log_cut_around_every_record_boundary(
    tmp_path: Path, cut_source: tuple[bytes, list[Record]]
) -> None:
    raw, written = cut_source
    boundaries = [at for at, _, _ in records_of(raw)]
    assert len(boundaries) > 10
    for boundary in boundaries:
        for cut in (boundary - 1, boundary, boundary + 9):
            check_cut(tmp_path, raw, written, min(cut, len(raw) - 1))


def test_a_cut_log_still_reads_most_of_its_records(
    tmp_path: Path, cut_source: tuple[bytes, list[Record]]
) -> None:
    raw, written = cut_source
    chunks = [at for at, opcode, _ in records_of(raw) if opcode == 0x06]
    path = tmp_path / "half.mcap"
    path.write_bytes(raw[: chunks[len(chunks) // 2] + 30])  # inside the middle chunk
    got, _ = one_pass(path, TOPICS)
    assert len(written) // 3 < len(got) < len(written) * 2 // 3
    assert any(isinstance(r, tuple) for r in got[-10:])  # the messages too, up to the cut


# -- bad records -----------------------------------------------------------------------


def test_a_malformed_event_comes_after_the_records_before_it(tmp_path: Path) -> None:
    run = ping_pong(2)
    payloads = [ev.encode(e) for e in run]
    payloads[7] = b'{"kind":"state","seq":7}'
    path = foreign_log(tmp_path / "bad.mcap", payloads, chunk_size=100_000)
    got: list[Record] = []
    with open_log(path) as log, pytest.raises(MalformedEventError, match=r"event #7 .* field"):
        got.extend(log.records())
    assert got == run[:7]


def test_a_malformed_message_on_a_topic_is_refused_where_it_is(tmp_path: Path) -> None:
    path = tmp_path / "sim.mcap"
    first, last = ping_pong(0)[0], ping_pong(0)[-1]
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        writer.add_metadata("yamabico.run", RUN_META)
        events_channel = writer.register_channel("/rcs/events", "json", 0)
        pose = writer.register_channel("/sim/pose", "json", 0)
        note = writer.register_channel("/sim/note", "json", 0)
        writer.add_message(events_channel, 0, ev.encode(first), 0, 0)
        writer.add_message(note, 0, b'{"x":', 0, 4)  # not among the topics asked for
        writer.add_message(pose, 0, b'{"x":1}', 0, 4)
        writer.add_message(pose, 0, b'{"x":', 0, 5)
        writer.add_message(events_channel, 0, ev.encode(last), 0, 1)
        writer.finish()  # type: ignore[no-untyped-call]
    got: list[Record] = []
    with open_log(path) as log:
        assert list(log.records(["/sim/other"])) == [first, last]  # messages skipped unread
        with pytest.raises(NotALogError, match=r"message 5 on /sim/pose .* not valid JSON"):
            got.extend(log.records(["/sim/pose"]))
        assert got == [first, ("/sim/pose", 0, {"x": 1})]


def test_a_chunk_failing_its_crc_ends_the_records_with_one_error(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    written = sim_log(path, ping_pong(15), chunk_size=700)
    raw = bytearray(path.read_bytes())
    at, _, length = [r for r in records_of(bytes(raw)) if r[1] == 0x06][2]
    raw[at + 9 + length - 1] ^= 0xFF  # the last compressed byte of the third chunk
    path.write_bytes(bytes(raw))
    got: list[Record] = []
    with open_log(path) as log, pytest.raises(NotALogError, match="corrupt") as failure:
        got.extend(log.records(TOPICS))
    assert "\n" not in str(failure.value)
    assert 0 < len(got) < len(written) and got == written[: len(got)]


@_settings
@given(data=st.data())
def test_a_corrupted_log_fails_as_the_two_passes_fail(
    tmp_path: Path, cut_source: tuple[bytes, list[Record]], data: st.DataObject
) -> None:
    raw = bytearray(cut_source[0])
    for _ in range(data.draw(st.integers(1, 3), label="flips")):
        at = data.draw(st.integers(0, len(raw) - 1), label="offset")
        raw[at] ^= data.draw(st.integers(1, 255), label="xor")
    path = tmp_path / "corrupt.mcap"
    path.write_bytes(bytes(raw))
    try:
        want: Any = two_passes(path, TOPICS)
    except NotALogError:
        want = None  # one pass or the other refuses the file
    try:
        got, end = one_pass(path, TOPICS)
    except NotALogError as exc:
        assert "\n" not in str(exc)
        assert want is None
    else:
        assert want is not None
        assert (*split(got), end) == want


def test_memory_stays_flat_while_streaming(tmp_path: Path) -> None:
    path = tmp_path / "long.mcap"
    sim_log(path, ping_pong(3000), chunk_size=64 * 1024)  # 42k events, 14k messages
    assert path.stat().st_size > 2**20
    tracemalloc.start()
    try:
        with open_log(path) as log:
            n = sum(1 for _ in log.records(TOPICS))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert n > 50_000
    assert peak < 2**20  # less than the file: about one chunk and its records


def test_a_record_is_an_event_or_a_message(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    sim_log(path, ping_pong(2))
    with open_log(path) as log:
        kinds = {type(r) for r in log.records(TOPICS)}
    assert tuple in kinds
    assert kinds - {tuple} == {type(e) for e in ping_pong(2)}
