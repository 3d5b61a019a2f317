"""Read a yamabico log: streaming, validated, constant memory, never a traceback.

MCAP is a simple format (``docs/trace-format.md``): a magic, then records of
``opcode (u8), length (u64), body``. A chunk record holds zstd-compressed
schema, channel and message records. This module parses the records itself
rather than through ``mcap.reader``, for two reasons. Speed: the ``mcap``
reader builds a dataclass per record and orders messages through a heap; merely
iterating with it is 6-10x slower than iterating *and* decoding here
(``bench/bench_read.py``), and the verifier's budget is measured against it.
Truncation: it raises on a file cut short, which must read as *incomplete*.
The tests check this parser against ``mcap``'s readers on the same files.

What is accepted and what is refused:

* not a file, not MCAP, MCAP without the ``yamabico.run`` metadata or the
  ``/rcs/events`` channel, an unsupported ``format_version``, a corrupt chunk,
  a record over the size limits: :class:`~yamabico.errors.NotALogError` (one line);
* an event message that is not valid JSON or misses a field:
  :class:`MalformedEventError`, naming the message's position and sequence;
* a file cut at any byte after its metadata (a hard kill): every event up to
  the last complete chunk, then ``complete`` is False and ``problem`` says why.

Memory is bounded by one chunk (at most :data:`MAX_CHUNK_BYTES` uncompressed).
"""

from __future__ import annotations

import importlib
import os
import struct
import zlib
from collections.abc import Iterable, Iterator
from itertools import chain
from types import TracebackType
from typing import Any, BinaryIO, Final, cast

import msgspec
import zstandard

from yamabico.errors import NotALogError
from yamabico.trace import events
from yamabico.trace.events import Event, RunEnd
from yamabico.trace.writer import EVENTS_TOPIC, METADATA_NAME, SCENARIO_ATTACHMENT

MAGIC: Final = b"\x89MCAP0\r\n"
#: The largest record read into memory (a chunk's compressed bytes, an attachment).
MAX_RECORD_BYTES: Final = 64 * 2**20
#: The largest chunk decompressed.
MAX_CHUNK_BYTES: Final = 64 * 2**20
#: The largest kernel event: the biggest real one is well under 2 KiB.
MAX_EVENT_BYTES: Final = 2**20

# MCAP opcodes (https://mcap.dev/spec).
_HEADER: Final = 0x01
_FOOTER: Final = 0x02
_SCHEMA: Final = 0x03
_CHANNEL: Final = 0x04
_MESSAGE: Final = 0x05
_CHUNK: Final = 0x06
_ATTACHMENT: Final = 0x09
_METADATA: Final = 0x0C
_DATA_END: Final = 0x0F
_FOOTER_BYTES: Final = 1 + 8 + 20
_MESSAGE_HEAD: Final = 22  # channel id, sequence, log time, publish time

_RECORD = struct.Struct("<BQ")
_MESSAGE_FIELDS = struct.Struct("<HIQ")
_RECORD_CHANNEL = struct.Struct("<BQH")  # a record's header and, for a message, its channel
_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_CHUNK_HEAD = struct.Struct("<QQQII")

_decode_event = msgspec.json.Decoder(Event).decode
_decode_any = msgspec.json.Decoder().decode


class MalformedEventError(NotALogError):
    """An event message in the log is not a valid format-1 event."""


class _Corrupt(Exception):
    """A record's body contradicts itself; the caller names the file and offset."""


class _Body:
    """A cursor over one record's body, for the few records parsed field by field."""

    __slots__ = ("buf", "pos")

    def __init__(self, buf: bytes, pos: int = 0) -> None:
        self.buf = buf
        self.pos = pos

    def take(self, n: int) -> bytes:
        end = self.pos + n
        if n < 0 or end > len(self.buf):
            raise _Corrupt("a field runs past the end of its record")
        out = self.buf[self.pos : end]
        self.pos = end
        return out

    def u32(self) -> int:
        value: int = _U32.unpack(self.take(4))[0]
        return value

    def u64(self) -> int:
        value: int = _U64.unpack(self.take(8))[0]
        return value

    def text(self) -> str:
        try:
            return self.take(self.u32()).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise _Corrupt("a string is not UTF-8") from exc

    def string_map(self) -> dict[str, str]:
        end = self.u32() + self.pos
        out: dict[str, str] = {}
        while self.pos < end:
            key = self.text()
            out[key] = self.text()
        if self.pos != end:
            raise _Corrupt("a map runs past its declared length")
        return out


def open_log(path: str | os.PathLike[str]) -> LogReader:
    """Open a yamabico log; raises :class:`~yamabico.errors.NotALogError` if it is not one."""
    return LogReader(path)


class LogReader:
    """A yamabico log on disk: its metadata, scenario and a streaming pass over its events."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = os.fspath(path)
        #: The ``yamabico.run`` metadata: format_version, scenario, seed, yamabico_version, ...
        self.metadata: dict[str, str] = {}
        #: The scenario TOML the run was made from, when the log carries it.
        self.scenario_text: str | None = None
        self._data_start = 0
        self._finished = False  # the file ends with a footer and the magic
        self._complete: bool | None = None
        self._problem: str | None = None
        self._pass_cut: str | None = None
        self._events_channel_known = False  # the summary lists /rcs/events
        self._counts: dict[str, int] = {}
        with self._open() as f:
            self._scan_head(f)

    # -- public API --------------------------------------------------------

    def events(self) -> Iterator[Event]:
        """Yield every kernel event, validated, in the order written (= ``seq`` order)."""
        return chain.from_iterable(self.event_batches())

    def event_batches(self) -> Iterator[list[Event]]:
        """The events of :meth:`events`, a list at a time (one per chunk), for a consumer
        that takes lists: it then pays no generator switch per event. The events before
        an error come first, as a list; then the error."""
        # records() with no channel selected yields only events: one parser for both.
        return cast(Iterator[list[Event]], self._record_lists(frozenset()))

    def channel_messages(
        self, topics: Iterable[str] | None = None
    ) -> Iterator[tuple[str, int, Any]]:
        """Yield ``(topic, t_us, decoded JSON)`` for messages on ``topics`` (default: all
        channels but ``/rcs/events``), in the order written."""
        wanted = None if topics is None else frozenset(topics)
        channels: dict[int, str] = {}
        selected: set[int] = set()
        for offset, block in self._blocks():
            pos, end = 0, len(block)
            while pos < end:
                try:
                    opcode, length = _RECORD.unpack_from(block, pos)
                except struct.error:
                    raise self._corrupt(offset, "a record header is cut") from None
                body = pos + 9
                pos = body + length
                if pos > end:
                    raise self._corrupt(offset, "a record runs past the end of its chunk")
                if opcode == _CHANNEL:
                    self._channel(block, body, pos, offset, channels, set())
                    channel = _U16.unpack_from(block, body)[0]
                    topic = channels[channel]
                    if (topic in wanted) if wanted is not None else topic != EVENTS_TOPIC:
                        selected.add(channel)
                elif opcode == _MESSAGE and length >= _MESSAGE_HEAD:
                    channel, sequence, log_time = _MESSAGE_FIELDS.unpack_from(block, body)
                    if channel not in selected:
                        continue
                    try:
                        obj = _decode_any(block[body + _MESSAGE_HEAD : pos])
                    except msgspec.DecodeError as exc:
                        raise NotALogError(
                            f"{self.path}: message {sequence} on {channels[channel]} "
                            f"(chunk at byte {offset}) is not valid JSON: {exc}"
                        ) from None
                    yield channels[channel], log_time // 1000, obj

    def records(
        self, topics: Iterable[str] | None = None
    ) -> Iterator[Event | tuple[str, int, Any]]:
        """Yield the kernel events and the messages on ``topics`` together, in file order.

        One read of the file for a consumer that wants both: each event as
        :meth:`events` yields it, each message of ``topics`` (default: every channel
        but ``/rcs/events``, which is never among them) as :meth:`channel_messages`
        yields it, a tuple ``(topic, t_us, decoded JSON)``. Errors, ``complete``,
        ``problem`` and ``message_counts`` are those of :meth:`events`: the records
        before an error come first; a message on ``topics`` that is not valid JSON
        raises :class:`~yamabico.errors.NotALogError` where it is.
        """
        wanted = None if topics is None else frozenset(topics)
        # One list per chunk, flattened in C: a consumer's loop then costs no
        # generator switch per record.
        return chain.from_iterable(self._record_lists(wanted))

    def _record_lists(
        self, wanted: frozenset[str] | None
    ) -> Iterator[list[Event | tuple[str, int, Any]]]:
        """The records of :meth:`records`, one list per chunk (or top-level record)."""
        decode = _decode_event
        decode_any = _decode_any
        channels: dict[int, str] = {}
        event_ids: set[int] = set()
        selected: set[int] = set()
        other: dict[int, int] = {}
        count = 0  # events before this chunk
        last: Event | None = None
        unpack_head = _RECORD_CHANNEL.unpack_from
        unpack_record = _RECORD.unpack_from
        unpack_fields = _MESSAGE_FIELDS.unpack_from
        largest = MAX_EVENT_BYTES + _MESSAGE_HEAD
        for offset, block in self._blocks():
            out: list[Event | tuple[str, int, Any]] = []
            add = out.append
            messages = 0  # channel messages in out
            pos, end = 0, len(block)
            try:
                while pos < end:
                    try:
                        opcode, length, channel = unpack_head(block, pos)
                    except struct.error:  # under 11 bytes left: no room for a channel id
                        try:
                            opcode, length = unpack_record(block, pos)
                        except struct.error:
                            raise self._corrupt(offset, "a record header is cut") from None
                        channel = -1
                    body = pos + 9
                    pos = body + length
                    if pos > end:
                        raise self._corrupt(offset, "a record runs past the end of its chunk")
                    if opcode == _MESSAGE:
                        if length < _MESSAGE_HEAD:
                            raise self._corrupt(offset, "a message record is too short")
                        if channel in event_ids:
                            if length > largest:
                                raise self._bad_event(
                                    block,
                                    body,
                                    offset,
                                    count + len(out) - messages,
                                    "it is too large",
                                )
                            try:
                                add(decode(block[body + _MESSAGE_HEAD : pos]))
                            except msgspec.DecodeError as exc:
                                raise self._bad_event(
                                    block, body, offset, count + len(out) - messages, str(exc)
                                ) from None
                            continue
                        other[channel] = other.get(channel, 0) + 1
                        if channel in selected:
                            _, sequence, log_time = unpack_fields(block, body)
                            try:
                                obj = decode_any(block[body + _MESSAGE_HEAD : pos])
                            except msgspec.DecodeError as exc:
                                raise NotALogError(
                                    f"{self.path}: message {sequence} on {channels[channel]} "
                                    f"(chunk at byte {offset}) is not valid JSON: {exc}"
                                ) from None
                            add((channels[channel], log_time // 1000, obj))
                            messages += 1
                    elif opcode == _CHANNEL:
                        self._channel(block, body, pos, offset, channels, event_ids)
                        channel = _U16.unpack_from(block, body)[0]
                        topic = channels[channel]
                        if channel in event_ids:
                            selected.discard(channel)
                        elif topic in wanted if wanted is not None else topic != EVENTS_TOPIC:
                            selected.add(channel)
            except NotALogError:
                if out:
                    yield out  # the records before the error, then the error
                raise
            if len(out) > messages:
                count += len(out) - messages
                last = next(r for r in reversed(out) if not isinstance(r, tuple))
            if out:
                yield out
        self._counts = {EVENTS_TOPIC: count} if event_ids else {}
        for channel, n in other.items():
            topic = channels.get(channel, f"<unknown channel {channel}>")
            self._counts[topic] = self._counts.get(topic, 0) + n
        self._conclude(bool(event_ids), last)

    @property
    def complete(self) -> bool:
        """Whether the log is whole and ends with ``run_end`` (reads it once if need be)."""
        if self._complete is None:
            for _ in self.events():
                pass
        return bool(self._complete)

    @property
    def problem(self) -> str | None:
        """Why the log is not complete, or None."""
        return None if self.complete else self._problem

    @property
    def message_counts(self) -> dict[str, int]:
        """MCAP messages per topic, as of the last full pass of :meth:`events`."""
        if self._complete is None:
            _ = self.complete
        return dict(self._counts)

    def close(self) -> None:
        """Nothing to release: each pass opens and closes its own file handle."""

    def __enter__(self) -> LogReader:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # -- opening -------------------------------------------------------------

    def _open(self) -> BinaryIO:
        path = self.path
        if os.path.isdir(path):
            raise NotALogError(f"{path} is a directory, not a log file")
        try:
            return open(path, "rb")
        except FileNotFoundError:
            raise NotALogError(f"{path}: no such file") from None
        except OSError as exc:
            raise NotALogError(f"{path}: cannot read it ({exc.strerror})") from None

    def _scan_head(self, f: BinaryIO) -> None:
        """Check the magic and header, find the metadata and scenario; skip chunks unread."""
        size = os.fstat(f.fileno()).st_size
        magic = f.read(len(MAGIC))
        if magic != MAGIC:
            if magic and MAGIC.startswith(magic):
                raise NotALogError(f"{self.path} is cut short before its MCAP header")
            raise NotALogError(
                f"{self.path} is not an MCAP file (it does not start with the MCAP magic)"
            )
        head = f.read(9)
        if len(head) == 9 and _RECORD.unpack(head)[0] != _HEADER:
            raise NotALogError(f"{self.path} is not a readable MCAP file (no header record)")
        tail = b""
        if size >= 2 * len(MAGIC) + _FOOTER_BYTES + 9:
            f.seek(size - len(MAGIC) - _FOOTER_BYTES)
            tail = f.read(len(MAGIC) + _FOOTER_BYTES)
            self._finished = tail[_FOOTER_BYTES:] == MAGIC and tail[:9] == _RECORD.pack(_FOOTER, 20)
        self._data_start = len(MAGIC)
        summary_topics: list[str] | None = None
        if self._finished:
            summary_topics = self._summary_topics(f, tail, size)
        run: dict[str, str] | None = None
        cut = False
        offset = self._data_start
        while True:
            f.seek(offset)
            head = f.read(9)
            if len(head) < 9:
                cut = True
                break
            opcode, length = _RECORD.unpack(head)
            if opcode in (_DATA_END, _FOOTER):
                break
            if opcode in (_METADATA, _ATTACHMENT):
                body = self._read_body(f, offset, opcode, length)
                if body is None:
                    cut = True
                    break
                try:
                    cursor = _Body(body)
                    if opcode == _METADATA:
                        name = cursor.text()
                        if name == METADATA_NAME and run is None:
                            run = cursor.string_map()
                    else:
                        cursor.take(16)  # log time, create time
                        if cursor.text() == SCENARIO_ATTACHMENT and self.scenario_text is None:
                            cursor.text()  # media type
                            data = cursor.take(cursor.u64())
                            self.scenario_text = data.decode("utf-8", errors="replace")
                except _Corrupt as exc:
                    raise self._corrupt(offset, str(exc)) from None
                if run is not None and self.scenario_text is not None:
                    break
            offset += 9 + length
            if offset > size:
                cut = True
                break
        if run is None:
            if cut or not self._finished:
                raise NotALogError(
                    f"{self.path} is cut short before its '{METADATA_NAME}' metadata: "
                    "nothing in it can be read as a yamabico log"
                )
            raise NotALogError(
                f"{self.path} is an MCAP file but not a yamabico log "
                f"(it has no '{METADATA_NAME}' metadata)"
            )
        version = run.get("format_version")
        if version != events.FORMAT_VERSION:
            raise NotALogError(
                f"{self.path} has trace format_version {version!r}; this yamabico reads "
                f"format {events.FORMAT_VERSION!r} (use a matching yamabico version)"
            )
        self.metadata = run
        if summary_topics is not None:
            if EVENTS_TOPIC not in summary_topics:
                raise NotALogError(
                    f"{self.path} is not a yamabico log: it has no '{EVENTS_TOPIC}' channel"
                )
            # (an mcap Writer leaves a channel without messages out of the data section)
            self._events_channel_known = True

    def _summary_topics(self, f: BinaryIO, tail: bytes, size: int) -> list[str] | None:
        """The topics of the channels the summary section repeats; None without a summary."""
        summary_start = _U64.unpack_from(tail, 9)[0]
        footer_at = size - len(MAGIC) - _FOOTER_BYTES
        if summary_start == 0 or not len(MAGIC) < summary_start <= footer_at:
            return None
        if footer_at - summary_start > MAX_RECORD_BYTES:
            raise self._corrupt(summary_start, "the summary section is over the size limit")
        f.seek(summary_start)
        summary = f.read(footer_at - summary_start)
        channels: dict[int, str] = {}
        pos = 0
        while pos + 9 <= len(summary):
            opcode, length = _RECORD.unpack_from(summary, pos)
            body, pos = pos + 9, pos + 9 + length
            if pos > len(summary):
                raise self._corrupt(summary_start, "a summary record runs past the footer")
            if opcode == _CHANNEL:
                self._channel(summary, body, pos, summary_start, channels, set())
        return list(channels.values())

    # -- streaming -------------------------------------------------------------

    def _blocks(self) -> Iterator[tuple[int, bytes]]:
        """Yield ``(offset, records)``: each chunk decompressed, each top-level record raw.

        Stops at the end of the data section, or where the file is cut short;
        at the end of a full pass ``self._pass_cut`` says which (None: not cut).
        """
        cut: str | None = None
        with self._open() as f:
            size = os.fstat(f.fileno()).st_size
            offset = self._data_start
            f.seek(offset)
            while True:
                head = f.read(9)
                if len(head) < 9:
                    where = "after its last record" if offset >= size else "in a record header"
                    cut = (
                        f"the file is cut short at byte {size}, {where}: it has no data-end "
                        "record, summary or footer (a hard kill?)"
                    )
                    break
                opcode, length = _RECORD.unpack(head)
                if opcode in (_DATA_END, _FOOTER):
                    if not self._finished:
                        cut = (
                            f"the file is cut short at byte {size}, in its summary or footer "
                            "(every event was read)"
                        )
                    break
                following = offset + 9 + length
                wanted = opcode in (_CHUNK, _MESSAGE, _CHANNEL, _SCHEMA)
                if wanted:
                    self._check_length(offset, opcode, length)
                if following > size:
                    cut = (
                        f"the file is cut short at byte {size}, inside the record at byte "
                        f"{offset}; the events up to the last complete chunk were read"
                    )
                    break
                if wanted:
                    body = self._read_body(f, offset, opcode, length)
                    if body is None:  # the file shrank under us
                        cut = f"the file is cut short inside the record at byte {offset}"
                        break
                    yield offset, self._unchunk(body, offset) if opcode == _CHUNK else head + body
                else:
                    f.seek(following)
                offset = following
        self._pass_cut = cut

    def _check_length(self, offset: int, opcode: int, length: int) -> None:
        """Refuse to read a record over the size limit (a corrupt length field)."""
        if length > MAX_RECORD_BYTES:
            raise NotALogError(
                f"{self.path}: the record at byte {offset} (opcode {opcode:#04x}) is "
                f"{length} bytes, over the {MAX_RECORD_BYTES >> 20} MiB limit"
            )

    def _read_body(self, f: BinaryIO, offset: int, opcode: int, length: int) -> bytes | None:
        """Read one record's body; None if the file ends first."""
        self._check_length(offset, opcode, length)
        body = f.read(length)
        return body if len(body) == length else None

    def _unchunk(self, body: bytes, offset: int) -> bytes:
        """The records inside a chunk, decompressed and checked against its CRC."""
        try:
            _, _, size, crc, name_len = _CHUNK_HEAD.unpack_from(body, 0)
            cursor = _Body(body, _CHUNK_HEAD.size)
            compression = cursor.take(name_len).decode("utf-8", errors="replace")
            data = cursor.take(cursor.u64())
        except (struct.error, _Corrupt):
            raise self._corrupt(offset, "its header is malformed") from None
        if size > MAX_CHUNK_BYTES:
            raise self._corrupt(offset, f"it unpacks to {size} bytes, over the limit")
        if size == 0:
            records = b""  # (max_output_size=0 would mean "no limit")
        elif compression == "zstd":
            try:
                declared = zstandard.frame_content_size(data)
                if declared not in (size, zstandard.CONTENTSIZE_UNKNOWN):
                    raise self._corrupt(offset, "its zstd frame disagrees with its size")
                records = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
            except zstandard.ZstdError as exc:
                raise self._corrupt(offset, f"zstd cannot decompress it ({exc})") from None
        elif compression == "":
            records = data
        elif compression == "lz4":
            records = self._unlz4(data, size, offset)
        else:
            raise self._corrupt(offset, f"its compression {compression!r} is unknown")
        if len(records) != size:
            raise self._corrupt(offset, "it unpacks to a size other than declared")
        if crc and zlib.crc32(records) != crc:
            raise self._corrupt(offset, "its CRC does not match")
        return records

    def _unlz4(self, data: bytes, size: int, offset: int) -> bytes:
        try:
            lz4_frame: Any = importlib.import_module("lz4.frame")
        except ImportError:
            raise NotALogError(
                f"{self.path} has lz4 chunks: install the 'lz4' package to read it"
            ) from None
        try:
            decompressor = lz4_frame.LZ4FrameDecompressor()
            out: bytes = decompressor.decompress(data, max_length=size)
        except RuntimeError as exc:
            raise self._corrupt(offset, f"lz4 cannot decompress it ({exc})") from None
        if not decompressor.eof:
            raise self._corrupt(offset, "it unpacks to more than its declared size")
        return out

    def _channel(
        self,
        block: bytes,
        body: int,
        end: int,
        offset: int,
        channels: dict[int, str],
        event_ids: set[int],
    ) -> None:
        """Note a channel record; an ``/rcs/events`` channel must carry JSON."""
        try:
            cursor = _Body(block[:end], body)
            channel = _U16.unpack(cursor.take(2))[0]
            cursor.take(2)  # schema id
            topic = cursor.text()
            encoding = cursor.text()
        except _Corrupt as exc:
            raise self._corrupt(offset, f"a channel record is malformed: {exc}") from None
        channels[channel] = topic
        if topic == EVENTS_TOPIC:
            if encoding != "json":
                raise NotALogError(
                    f"{self.path}: channel '{EVENTS_TOPIC}' is not JSON-encoded ({encoding!r})"
                )
            event_ids.add(channel)

    def _conclude(self, has_events_channel: bool, last: Event | None) -> None:
        """After a full pass: is the log complete, and if not, why."""
        problem = self._pass_cut
        if not (has_events_channel or self._events_channel_known or problem):
            raise NotALogError(
                f"{self.path} is not a yamabico log: it has no '{EVENTS_TOPIC}' channel"
            )
        if problem is None:
            if last is None:
                problem = "the log holds no events"
            elif not isinstance(last, RunEnd):
                kind = events.to_builtins(last)["kind"]
                problem = (
                    f"the last event (seq {last.seq}, {kind}) is not run_end: "
                    "the run did not finish"
                )
        self._problem = problem
        self._complete = problem is None

    # -- errors ----------------------------------------------------------------

    def _corrupt(self, offset: int, why: str) -> NotALogError:
        return NotALogError(f"{self.path}: the record at byte {offset} is corrupt: {why}")

    def _bad_event(
        self, block: bytes, body: int, offset: int, index: int, why: str
    ) -> MalformedEventError:
        sequence = _U32.unpack_from(block, body + 2)[0]
        why = " ".join(why.split())[:200]
        return MalformedEventError(
            f"{self.path}: event #{index} (message sequence {sequence}, in the chunk at byte "
            f"{offset}) is not a valid format-{events.FORMAT_VERSION} event: {why}"
        )
