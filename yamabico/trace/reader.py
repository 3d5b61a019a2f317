"""Read a yamabico log: streaming, validated, constant memory, never a traceback.

MCAP is a simple format (``docs/trace-format.md``): a magic, then records of
``opcode (u8), length (u64), body``. A chunk record holds zstd-compressed
schema, channel and message records (:mod:`yamabico.trace.mcapfile` knows
them; :mod:`yamabico.trace.loghead` reads what a log says before its events,
:mod:`yamabico.trace.datasection` walks the records after it). This module parses
them itself rather than through ``mcap.reader``, for
two reasons. Speed: the ``mcap`` reader builds a dataclass per record and
orders messages through a heap; merely iterating with it is 6-10x slower than
iterating *and* decoding here (``bench/bench_read.py``), and the verifier's
budget is measured against it.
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

Memory is bounded by one chunk (at most
:data:`~yamabico.trace.mcapfile.MAX_CHUNK_BYTES` uncompressed).
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterable, Iterator
from itertools import chain
from types import TracebackType
from typing import Any, Final, cast

import msgspec

from yamabico.errors import NotALogError
from yamabico.trace import events
from yamabico.trace.datasection import DataSection
from yamabico.trace.events import Event, RunEnd, Svc
from yamabico.trace.loghead import (
    MAX_NESTING,
    corrupt,
    nesting,
    note_channel,
    open_file,
    read_head,
)
from yamabico.trace.mcapfile import (
    CHANNEL,
    MESSAGE,
    MESSAGE_FIELDS,
    MESSAGE_HEAD,
    RECORD,
    RECORD_CHANNEL,
    U16,
    U32,
)
from yamabico.trace.writer import EVENTS_TOPIC, START_TIME_KEY

#: The largest kernel event: the biggest real one is well under 2 KiB.
MAX_EVENT_BYTES: Final = 2**20
#: The shortest JSON of an svc event with empty strings, zeros and its ``args`` left out.
_LEANEST_SVC: Final = len('{"kind":"svc","seq":0,"t":0,"pu":"","pid":0,"svc":"","status":""}')
#: A message this short cannot hold an svc event whose args nest MAX_NESTING deep (each
#: level costs at least 2 bytes), so the reader looks no further into it.
_SHALLOW_BYTES: Final = MESSAGE_HEAD + _LEANEST_SVC + len(',"args":') + 2 * MAX_NESTING - 1

_decode_event = msgspec.json.Decoder(Event).decode
_decode_any = msgspec.json.Decoder().decode


class MalformedEventError(NotALogError):
    """An event message in the log is not a valid format-1 event."""


def _start_time(value: str | None, path: str) -> int:
    """The ``start_time_ns`` metadata value as an integer (0 when there is none)."""
    if value is None:
        return 0
    try:
        return int(value)
    except ValueError:
        raise NotALogError(
            f"{path}: its {START_TIME_KEY} metadata ({value!r}) is not an integer"
        ) from None


def open_log(path: str | os.PathLike[str]) -> LogReader:
    """Open a yamabico log; raises :class:`~yamabico.errors.NotALogError` if it is not one."""
    return LogReader(path)


class LogReader:
    """A yamabico log on disk: its metadata, scenario and a streaming pass over its events."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = os.fspath(path)
        with open_file(self.path) as f:
            head = read_head(f, self.path)
        #: The ``yamabico.run`` metadata: format_version, scenario, seed, yamabico_version, ...
        self.metadata: dict[str, str] = head.metadata
        #: The scenario TOML the run was made from, when the log carries it.
        self.scenario_text: str | None = head.scenario_text
        #: Where virtual time 0 falls on the MCAP clock [ns since the epoch] (0 if unsaid):
        #: the ``t_us`` of a channel message is its log time less this.
        self.start_time_ns = _start_time(self.metadata.get(START_TIME_KEY), self.path)
        self._data_start = head.data_start
        self._finished = head.finished  # the file ends with a footer and the magic
        self._events_channel_known = head.events_channel_known  # the summary lists /rcs/events
        #: What the reader worked around to read the log (a corrupt summary section).
        self.notes: list[str] = [head.note] if head.note is not None else []
        #: The file ends before its first chunk: no events, maybe no scenario either.
        self.cut_in_head = head.cut
        self._complete: bool | None = None
        self._problem: str | None = None
        self._pass_cut: str | None = None
        self._counts: dict[str, int] = {}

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
        origin = self.start_time_ns
        for offset, block in self._blocks():
            pos, end = 0, len(block)
            while pos < end:
                try:
                    opcode, length = RECORD.unpack_from(block, pos)
                except struct.error:
                    raise corrupt(self.path, offset, "a record header is cut") from None
                body = pos + 9
                pos = body + length
                if pos > end:
                    raise corrupt(self.path, offset, "a record runs past the end of its chunk")
                if opcode == CHANNEL:
                    note_channel(self.path, block, body, pos, offset, channels, set())
                    channel = U16.unpack_from(block, body)[0]
                    topic = channels[channel]
                    if (topic in wanted) if wanted is not None else topic != EVENTS_TOPIC:
                        selected.add(channel)
                elif opcode == MESSAGE and length >= MESSAGE_HEAD:
                    channel, sequence, log_time = MESSAGE_FIELDS.unpack_from(block, body)
                    if channel not in selected:
                        continue
                    try:
                        obj = _decode_any(block[body + MESSAGE_HEAD : pos])
                    except (msgspec.DecodeError, RecursionError) as exc:
                        raise NotALogError(
                            f"{self.path}: message {sequence} on {channels[channel]} "
                            f"(chunk at byte {offset}) is not valid JSON: {exc}"
                        ) from None
                    yield channels[channel], (log_time - origin) // 1000, obj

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

    def record_batches(
        self, topics: Iterable[str] | None = None
    ) -> Iterator[list[Event | tuple[str, int, Any]]]:
        """The records of :meth:`records`, a list at a time (one per chunk), for a
        consumer that takes lists (as :meth:`event_batches` is to :meth:`events`)."""
        return self._record_lists(None if topics is None else frozenset(topics))

    def _record_lists(
        self, wanted: frozenset[str] | None
    ) -> Iterator[list[Event | tuple[str, int, Any]]]:
        """The records of :meth:`records`, one list per chunk (or top-level record)."""
        decode = _decode_event
        decode_any = _decode_any
        origin = self.start_time_ns
        channels: dict[int, str] = {}
        event_ids: set[int] = set()
        selected: set[int] = set()
        other: dict[int, int] = {}
        count = 0  # events before this chunk
        last: Event | None = None
        unpack_head = RECORD_CHANNEL.unpack_from
        unpack_record = RECORD.unpack_from
        unpack_fields = MESSAGE_FIELDS.unpack_from
        largest = MAX_EVENT_BYTES + MESSAGE_HEAD
        shallow, deepest = _SHALLOW_BYTES, MAX_NESTING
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
                            raise corrupt(self.path, offset, "a record header is cut") from None
                        channel = -1
                    body = pos + 9
                    pos = body + length
                    if pos > end:
                        raise corrupt(self.path, offset, "a record runs past the end of its chunk")
                    if opcode == MESSAGE:
                        if length < MESSAGE_HEAD:
                            raise corrupt(self.path, offset, "a message record is too short")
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
                                e = decode(block[body + MESSAGE_HEAD : pos])
                            except msgspec.DecodeError as exc:
                                raise self._bad_event(
                                    block, body, offset, count + len(out) - messages, str(exc)
                                ) from None
                            except RecursionError:
                                e = None
                            if e is None or (
                                length > shallow and type(e) is Svc and nesting(e.args) >= deepest
                            ):
                                raise self._bad_event(
                                    block,
                                    body,
                                    offset,
                                    count + len(out) - messages,
                                    f"it is nested more than {MAX_NESTING} levels deep",
                                )
                            add(e)
                            continue
                        other[channel] = other.get(channel, 0) + 1
                        if channel in selected:
                            _, sequence, log_time = unpack_fields(block, body)
                            try:
                                obj = decode_any(block[body + MESSAGE_HEAD : pos])
                            except (msgspec.DecodeError, RecursionError) as exc:
                                raise NotALogError(
                                    f"{self.path}: message {sequence} on {channels[channel]} "
                                    f"(chunk at byte {offset}) is not valid JSON: {exc}"
                                ) from None
                            add((channels[channel], (log_time - origin) // 1000, obj))
                            messages += 1
                    elif opcode == CHANNEL:
                        note_channel(self.path, block, body, pos, offset, channels, event_ids)
                        channel = U16.unpack_from(block, body)[0]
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

    # -- streaming -------------------------------------------------------------

    def _blocks(self) -> Iterator[tuple[int, bytes]]:
        """Yield ``(offset, records)`` of the data section (``trace.datasection``); at
        the end of a full pass ``self._pass_cut`` says where the file was cut (None: not)."""
        section = DataSection(self.path, self._data_start, self._finished)
        yield from section
        self._pass_cut = section.cut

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

    def _bad_event(
        self, block: bytes, body: int, offset: int, index: int, why: str
    ) -> MalformedEventError:
        sequence = U32.unpack_from(block, body + 2)[0]
        why = " ".join(why.split())[:200]
        return MalformedEventError(
            f"{self.path}: event #{index} (message sequence {sequence}, in the chunk at byte "
            f"{offset}) is not a valid format-{events.FORMAT_VERSION} event: {why}"
        )
