"""The streaming reader: round trips, logs cut short, and files that are not yamabico logs."""

from __future__ import annotations

import struct
import tracemalloc
from pathlib import Path
from typing import Any

import msgspec
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, IndexType, Writer

from tests.trace.strategies import any_event, ping_pong, renumber, write_log
from yamabico.errors import NotALogError
from yamabico.trace import events as ev
from yamabico.trace.events import Event
from yamabico.trace.mcapfile import MAGIC
from yamabico.trace.reader import MalformedEventError, open_log

RUN_META = {"format_version": "1", "scenario": "foreign", "seed": "3", "yamabico_version": "x"}
_settings = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def read_all(path: Path) -> tuple[list[Event], bool, str | None]:
    with open_log(path) as log:
        events = list(log.events())
        return events, log.complete, log.problem


def foreign_log(
    path: Path,
    payloads: list[bytes],
    *,
    metadata: dict[str, str] | None = RUN_META,
    topic: str = "/rcs/events",
    metadata_last: bool = False,
    **writer_options: Any,
) -> Path:
    """A log written by the plain mcap Writer, with a layout McapWriter does not use."""
    with open(path, "wb") as f:
        writer = Writer(f, **writer_options)
        writer.start()
        if metadata is not None and not metadata_last:
            writer.add_metadata("yamabico.run", metadata)
        schema = writer.register_schema("event", "jsonschema", b"{}")
        channel = writer.register_channel(topic, "json", schema)
        for i, data in enumerate(payloads):
            writer.add_message(channel, i * 1000, data, i * 1000, i)
        if metadata is not None and metadata_last:
            writer.add_metadata("yamabico.run", metadata)
        writer.finish()  # type: ignore[no-untyped-call]
    return path


def mcap_event_count_before_cut(data: bytes) -> int:
    """How many events the plain mcap stream reader gets from ``data`` before it fails."""
    import io

    count = 0
    try:
        for record in StreamReader(io.BytesIO(data)).records:
            if isinstance(record, Message) and record.channel_id == 1:
                count += 1
    except Exception:  # the reader's way of saying "cut short": any error at the cut
        pass
    return count


def metadata_end(data: bytes) -> int:
    """The offset just past the yamabico.run metadata record (magic, header, metadata)."""
    offset = len(MAGIC)
    for _ in range(2):
        _, length = struct.unpack_from("<BQ", data, offset)
        offset += 9 + length
    return offset


# -- round trips --------------------------------------------------------------


def test_round_trip_reads_back_every_event(tmp_path: Path) -> None:
    run = ping_pong(50)
    path = write_log(tmp_path / "run.mcap", run, seed=9, chunk_size=2048)
    with open_log(path) as log:
        assert log.path == str(path)
        assert log.metadata["format_version"] == "1"
        assert (log.metadata["scenario"], log.metadata["seed"]) == ("pingpong", "9")
        assert log.scenario_text == 'name = "pingpong"\n'
        assert list(log.events()) == run
        assert log.complete and log.problem is None
        assert log.message_counts == {"/rcs/events": len(run)}
        assert list(log.events()) == run  # a second pass reads it again


@_settings
@given(events=st.lists(any_event, max_size=40), chunk_size=st.sampled_from([256, 4096]))
def test_round_trip_of_random_events_of_every_kind(
    tmp_path: Path, events: list[Event], chunk_size: int
) -> None:
    path = write_log(tmp_path / "random.mcap", events, chunk_size=chunk_size)
    read, complete, _ = read_all(path)
    assert read == events
    assert complete == (bool(events) and isinstance(events[-1], ev.RunEnd))


def test_complete_is_known_without_iterating_first(tmp_path: Path) -> None:
    path = write_log(tmp_path / "run.mcap", ping_pong(2, run_end=False))
    with open_log(path) as log:
        assert not log.complete
        assert log.problem is not None and "not run_end" in log.problem


def test_an_empty_log_is_incomplete(tmp_path: Path) -> None:
    path = write_log(tmp_path / "empty.mcap", [])
    assert read_all(path) == ([], False, "the log holds no events")


@pytest.mark.parametrize(
    "options",
    [
        {"use_chunking": False},
        {"compression": CompressionType.NONE, "chunk_size": 300},
        {"compression": CompressionType.LZ4, "chunk_size": 300},
        {"compression": CompressionType.ZSTD, "chunk_size": 300, "metadata_last": True},
        {  # no summary section at all
            "chunk_size": 300,
            "index_types": IndexType.NONE,
            "repeat_channels": False,
            "repeat_schemas": False,
            "use_statistics": False,
            "use_summary_offsets": False,
        },
    ],
    ids=["unchunked", "uncompressed", "lz4", "metadata-at-end", "no-summary"],
)
def test_logs_of_other_mcap_writers_read_as_the_mcap_reader_reads_them(
    tmp_path: Path, options: dict[str, Any]
) -> None:
    run = ping_pong(10)
    path = foreign_log(tmp_path / "foreign.mcap", [ev.encode(e) for e in run], **options)
    with open(path, "rb") as f:
        oracle = [ev.decode(r.data) for r in StreamReader(f).records if isinstance(r, Message)]
    assert oracle == run
    assert read_all(path) == (run, True, None)


# -- logs cut short -------------------------------------------------------------


@pytest.fixture(scope="module")
def small_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[bytes, list[Event]]:
    run = ping_pong(15)
    path = write_log(tmp_path_factory.mktemp("cut") / "run.mcap", run, chunk_size=1024)
    return path.read_bytes(), run


def check_cut(tmp_path: Path, data: bytes, run: list[Event], cut: int) -> None:
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[:cut])
    if cut < metadata_end(data):
        with pytest.raises(NotALogError):
            open_log(path)
        return
    read, complete, problem = read_all(path)
    assert read == run[: len(read)]
    assert len(read) == mcap_event_count_before_cut(data[:cut])
    assert not complete
    assert problem is not None and "cut short" in problem


@_settings
@given(data=st.data())
def test_a_log_cut_at_any_byte_reads_up_to_its_last_complete_chunk(
    tmp_path: Path, small_log: tuple[bytes, list[Event]], data: st.DataObject
) -> None:
    raw, run = small_log
    cut = data.draw(st.integers(min_value=0, max_value=len(raw) - 1), label="cut")
    check_cut(tmp_path, raw, run, cut)


def test_a_log_cut_around_every_record_boundary(
    tmp_path: Path, small_log: tuple[bytes, list[Event]]
) -> None:
    raw, run = small_log
    offset, boundaries = len(MAGIC), []
    while offset + 9 <= len(raw):
        boundaries.append(offset)
        offset += 9 + struct.unpack_from("<BQ", raw, offset)[1]
    assert len(boundaries) > 20
    for boundary in boundaries:
        for cut in (boundary - 1, boundary, boundary + 9):
            check_cut(tmp_path, raw, run, min(cut, len(raw) - 1))


def test_the_whole_file_is_complete_and_one_byte_less_is_not(
    tmp_path: Path, small_log: tuple[bytes, list[Event]]
) -> None:
    raw, run = small_log
    path = tmp_path / "whole.mcap"
    path.write_bytes(raw)
    assert read_all(path) == (run, True, None)
    path.write_bytes(raw[:-1])
    read, complete, problem = read_all(path)
    assert read == run and not complete
    assert problem is not None and "summary or footer" in problem


def test_a_cut_log_keeps_its_metadata_and_scenario(
    tmp_path: Path, small_log: tuple[bytes, list[Event]]
) -> None:
    raw, _ = small_log
    path = tmp_path / "cut.mcap"
    path.write_bytes(raw[: len(raw) // 2])
    with open_log(path) as log:
        assert log.metadata["scenario"] == "pingpong"
        assert log.scenario_text == 'name = "pingpong"\n'


# -- not a yamabico log -------------------------------------------------------


def test_missing_file_directory_and_empty_file(tmp_path: Path) -> None:
    with pytest.raises(NotALogError, match="no such file"):
        open_log(tmp_path / "nope.mcap")
    with pytest.raises(NotALogError, match="is a directory"):
        open_log(tmp_path)
    (tmp_path / "empty.mcap").write_bytes(b"")
    with pytest.raises(NotALogError, match="not an MCAP file"):
        open_log(tmp_path / "empty.mcap")


def test_a_text_file_is_not_mcap(tmp_path: Path) -> None:
    path = tmp_path / "scenario.toml"
    path.write_text('name = "maze"\n')
    with pytest.raises(NotALogError, match="does not start with the MCAP magic"):
        open_log(path)


def test_mcap_without_the_yamabico_metadata(tmp_path: Path) -> None:
    path = foreign_log(tmp_path / "x.mcap", [b"{}"], metadata=None)
    with pytest.raises(NotALogError, match=r"not a yamabico log \(it has no 'yamabico.run'"):
        open_log(path)


@pytest.mark.parametrize("summary", [True, False])
def test_mcap_without_the_events_channel(tmp_path: Path, summary: bool) -> None:
    options: dict[str, Any] = (
        {}
        if summary
        else {
            "index_types": IndexType.NONE,
            "repeat_channels": False,
            "repeat_schemas": False,
            "use_statistics": False,
            "use_summary_offsets": False,
        }
    )
    path = foreign_log(tmp_path / "x.mcap", [b"{}"], topic="/camera", **options)
    with pytest.raises(NotALogError, match="no '/rcs/events' channel"), open_log(path) as log:
        list(log.events())


def test_an_unsupported_format_version(tmp_path: Path) -> None:
    path = foreign_log(tmp_path / "x.mcap", [b"{}"], metadata={**RUN_META, "format_version": "2"})
    with pytest.raises(NotALogError, match="format_version '2'"):
        open_log(path)


#: An event missing a required field (``buf``).
MISSING_FIELD: bytes = b'{"kind":"buf_free","seq":3,"t":2,"pu":"a"}'


def bad_fourth_event_log(path: Path, bad: bytes = MISSING_FIELD) -> Path:
    """A log of three good events, ``bad``, then three good ones, in chunks of ~100 bytes."""
    good = [ev.encode(e) for e in ping_pong(1)[:3]]
    return foreign_log(path, [*good, bad, *good], chunk_size=100)


@pytest.mark.parametrize(
    ("bad", "why"),
    [
        (b'{"kind":"buf_free","seq":3,"t":2,"pu":"a",', "truncated"),
        (MISSING_FIELD, "missing required field `buf`"),
        (b'{"kind":"buf_free","seq":3,"t":"2","pu":"a","buf":1}', "Expected `int`"),
        (b"\xff\xfe", "malformed"),
    ],
)
def test_a_malformed_event_is_named_by_its_position(tmp_path: Path, bad: bytes, why: str) -> None:
    path = bad_fourth_event_log(tmp_path / "bad.mcap", bad)
    read: list[Event] = []
    with open_log(path) as log, pytest.raises(MalformedEventError) as info:
        read.extend(log.events())
    assert read == ping_pong(1)[:3]
    message = str(info.value)
    assert "event #3 (message sequence 3" in message and why in message
    assert "\n" not in message


def test_a_huge_event_is_refused(tmp_path: Path) -> None:
    huge = ev.MsgSend(
        seq=0,
        t=0,
        pu="a",
        msg=0,
        src_pu="a",
        src_pid=1,
        dst_pu="a",
        dst_pid=2,
        len=3,
        key=0,
        data="00" * 600_000,
        buf=0,
    )
    path = write_log(tmp_path / "huge.mcap", renumber([*ping_pong(1)[:2], huge]))
    with open_log(path) as log, pytest.raises(MalformedEventError, match=r"event #2 .* too large"):
        list(log.events())


def _patch_first_chunk(data: bytes, field_offset: int, value: int) -> bytes:
    """Overwrite a u64 field of the first chunk record of ``data``."""
    offset = len(MAGIC)
    while data[offset] != 0x06:
        offset += 9 + struct.unpack_from("<BQ", data, offset)[1]
    out = bytearray(data)
    struct.pack_into("<Q", out, offset + field_offset, value)
    return bytes(out)


def test_a_record_over_the_size_limit_is_refused(
    tmp_path: Path, small_log: tuple[bytes, list[Event]]
) -> None:
    path = tmp_path / "big.mcap"
    path.write_bytes(_patch_first_chunk(small_log[0], 1, 2**40))  # the record's length
    with open_log(path) as log, pytest.raises(NotALogError, match="over the 64 MiB limit"):
        list(log.events())


def test_a_chunk_unpacking_over_the_size_limit_is_refused(
    tmp_path: Path, small_log: tuple[bytes, list[Event]]
) -> None:
    path = tmp_path / "bomb.mcap"
    path.write_bytes(_patch_first_chunk(small_log[0], 9 + 16, 2**40))  # uncompressed size
    with open_log(path) as log, pytest.raises(NotALogError, match="over the limit"):
        list(log.events())


def _read_everything(path: Path) -> None:
    """Open, stream every event and channel message, and ask whether it is complete."""
    with open_log(path) as log:
        for _ in log.events():
            pass
        for _ in log.channel_messages():
            pass
        _ = (log.complete, log.problem, log.metadata, log.scenario_text)


@_settings
@given(junk=st.binary(max_size=300), magic=st.booleans())
def test_random_bytes_are_never_anything_but_not_a_log(
    tmp_path: Path, junk: bytes, magic: bool
) -> None:
    path = tmp_path / "junk.mcap"
    path.write_bytes((MAGIC if magic else b"") + junk)
    with pytest.raises(NotALogError):
        _read_everything(path)


@_settings
@given(data=st.data())
def test_a_corrupted_log_reads_or_fails_with_one_clear_error(
    tmp_path: Path, small_log: tuple[bytes, list[Event]], data: st.DataObject
) -> None:
    raw = bytearray(small_log[0])
    for _ in range(data.draw(st.integers(1, 3), label="flips")):
        at = data.draw(st.integers(0, len(raw) - 1), label="offset")
        raw[at] ^= data.draw(st.integers(1, 255), label="xor")
    path = tmp_path / "corrupt.mcap"
    path.write_bytes(bytes(raw))
    try:
        _read_everything(path)
    except NotALogError as exc:
        assert "\n" not in str(exc)


def test_memory_stays_flat_while_streaming(tmp_path: Path) -> None:
    path = write_log(tmp_path / "long.mcap", ping_pong(3000))  # 42k events
    assert path.stat().st_size > 2**20
    tracemalloc.start()
    try:
        with open_log(path) as log:
            n = sum(1 for _ in log.events())
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert n == len(ping_pong(3000))
    assert peak < 2**20  # less than the file: about one chunk and its events


def test_channel_messages_reject_malformed_json(tmp_path: Path) -> None:
    path = tmp_path / "sim.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        writer.add_metadata("yamabico.run", RUN_META)
        events_channel = writer.register_channel("/rcs/events", "json", 0)
        pose = writer.register_channel("/sim/pose", "json", 0)
        writer.add_message(events_channel, 0, ev.encode(ping_pong(0)[-1]), 0, 0)
        writer.add_message(pose, 0, b'{"x":', 0, 5)
        writer.finish()  # type: ignore[no-untyped-call]
    with open_log(path) as log:
        assert log.complete
        with pytest.raises(NotALogError, match=r"message 5 on /sim/pose .* not valid JSON"):
            list(log.channel_messages(["/sim/pose"]))
        assert log.message_counts == {"/rcs/events": 1, "/sim/pose": 1}


def test_events_of_unknown_kind_are_malformed(tmp_path: Path) -> None:
    raw = msgspec.json.encode({"kind": "teleport", "seq": 0, "t": 0, "pu": "a"})
    path = foreign_log(tmp_path / "x.mcap", [raw])
    with open_log(path) as log, pytest.raises(MalformedEventError, match="teleport"):
        list(log.events())


def test_event_batches_are_the_events_a_chunk_at_a_time(tmp_path: Path) -> None:
    run = ping_pong(40)
    path = write_log(tmp_path / "run.mcap", run, chunk_size=400)
    with open_log(path) as log:
        batches = list(log.event_batches())
    assert len(batches) > 3 and all(batches)
    assert [e for batch in batches for e in batch] == run


def test_event_batches_give_the_events_before_an_error_then_the_error(tmp_path: Path) -> None:
    path = bad_fourth_event_log(tmp_path / "bad.mcap")
    read: list[list[Event]] = []
    with open_log(path) as log, pytest.raises(MalformedEventError, match="event #3"):
        read.extend(log.event_batches())
    assert [e for batch in read for e in batch] == ping_pong(1)[:3]
