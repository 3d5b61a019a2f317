"""The head of a yamabico log, and the checks every read of a log file shares.

The head is what :class:`~yamabico.trace.reader.LogReader` learns on opening a
file, before any event: the MCAP magic and header, the ``yamabico.run``
metadata and the scenario attachment (which the writer puts before the first
chunk, so that a log cut short still says which run it is), and, when the file
is whole, the channels its summary lists. The errors name the file and, for a
record, its byte offset: one line each (:class:`~yamabico.errors.NotALogError`).
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass
from typing import BinaryIO, Final

from yamabico.errors import NotALogError
from yamabico.trace import events
from yamabico.trace.mcapfile import (
    ATTACHMENT,
    CHANNEL,
    DATA_END,
    FOOTER,
    FOOTER_BYTES,
    HEADER,
    MAGIC,
    MAX_RECORD_BYTES,
    METADATA,
    RECORD,
    U64,
    Body,
    Corrupt,
    channel_record,
)
from yamabico.trace.writer import EVENTS_TOPIC, METADATA_NAME, SCENARIO_ATTACHMENT

#: The deepest nesting of an event's JSON (``svc.args`` is the only free-form field; a
#: real one is 3 deep). Deeper is malformed: every tool then stops with one line
#: instead of running out of stack somewhere downstream.
MAX_NESTING: Final = 64


@dataclass
class LogHead:
    """What a log says of itself before its events."""

    metadata: dict[str, str]  # the yamabico.run metadata: format_version, scenario, seed, ...
    scenario_text: str | None  # the scenario TOML the run was made from, if the log has it
    data_start: int  # the offset of the first record after the magic
    finished: bool  # the file ends with a footer and the magic
    events_channel_known: bool  # the summary lists /rcs/events
    note: str | None = None  # something the reader worked around (a corrupt summary)
    cut: bool = False  # the file ends before its first chunk (in its metadata or scenario)


def read_head(f: BinaryIO, path: str) -> LogHead:
    """Check the magic and header, find the metadata and scenario; skip chunks unread."""
    size = os.fstat(f.fileno()).st_size
    magic = f.read(len(MAGIC))
    if magic != MAGIC:
        if magic and MAGIC.startswith(magic):
            raise NotALogError(f"{path} is cut short before its MCAP header")
        raise NotALogError(f"{path} is not an MCAP file (it does not start with the MCAP magic)")
    head = f.read(9)
    if len(head) == 9 and RECORD.unpack(head)[0] != HEADER:
        raise NotALogError(f"{path} is not a readable MCAP file (no header record)")
    tail = b""
    finished = False
    if size >= 2 * len(MAGIC) + FOOTER_BYTES + 9:
        f.seek(size - len(MAGIC) - FOOTER_BYTES)
        tail = f.read(len(MAGIC) + FOOTER_BYTES)
        finished = tail[FOOTER_BYTES:] == MAGIC and tail[:9] == RECORD.pack(FOOTER, 20)
    data_start = len(MAGIC)
    summary_topics: list[str] | None = None
    note = None
    if finished:
        try:
            summary_topics = _summary_topics(f, path, tail, size)
        except NotALogError as exc:
            # The summary only repeats what the data section holds: read that linearly,
            # as mcap's own readers do when a summary is unusable, and say so.
            note = f"{exc}; the summary section is ignored and the data section read linearly"
    run: dict[str, str] | None = None
    scenario_text: str | None = None
    cut = False
    offset = data_start
    while True:
        f.seek(offset)
        head = f.read(9)
        if len(head) < 9:
            cut = True
            break
        opcode, length = RECORD.unpack(head)
        if opcode in (DATA_END, FOOTER):
            break
        if opcode in (METADATA, ATTACHMENT):
            body = read_body(f, path, offset, opcode, length)
            if body is None:
                cut = True
                break
            try:
                cursor = Body(body)
                if opcode == METADATA:
                    name = cursor.text()
                    if name == METADATA_NAME and run is None:
                        run = cursor.string_map()
                else:
                    cursor.take(16)  # log time, create time
                    if cursor.text() == SCENARIO_ATTACHMENT and scenario_text is None:
                        cursor.text()  # media type
                        data = cursor.take(cursor.u64())
                        scenario_text = data.decode("utf-8", errors="replace")
            except Corrupt as exc:
                raise corrupt(path, offset, str(exc)) from None
            if run is not None and scenario_text is not None:
                break
        offset += 9 + length
        if offset > size:
            cut = True
            break
    if run is None:
        if cut or not finished:
            raise NotALogError(
                f"{path} is cut short before its '{METADATA_NAME}' metadata: "
                "nothing in it can be read as a yamabico log"
            )
        raise NotALogError(
            f"{path} is an MCAP file but not a yamabico log (it has no '{METADATA_NAME}' metadata)"
        )
    version = run.get("format_version")
    if version != events.FORMAT_VERSION:
        raise NotALogError(
            f"{path} has trace format_version {version!r}; this yamabico reads "
            f"format {events.FORMAT_VERSION!r} (use a matching yamabico version)"
        )
    if summary_topics is not None and EVENTS_TOPIC not in summary_topics:
        raise NotALogError(f"{path} is not a yamabico log: it has no '{EVENTS_TOPIC}' channel")
    # (an mcap Writer leaves a channel without messages out of the data section, so a
    # summary that lists /rcs/events is what says a log without events is still ours)
    return LogHead(
        run,
        scenario_text,
        data_start,
        finished,
        summary_topics is not None,
        note,
        cut and run is not None,
    )


def _summary_topics(f: BinaryIO, path: str, tail: bytes, size: int) -> list[str] | None:
    """The topics of the channels the summary section repeats; None without a summary."""
    summary_start = U64.unpack_from(tail, 9)[0]
    footer_at = size - len(MAGIC) - FOOTER_BYTES
    if summary_start == 0 or not len(MAGIC) < summary_start <= footer_at:
        return None
    if footer_at - summary_start > MAX_RECORD_BYTES:
        raise corrupt(path, summary_start, "the summary section is over the size limit")
    f.seek(summary_start)
    summary = f.read(footer_at - summary_start)
    channels: dict[int, str] = {}
    pos = 0
    while pos + 9 <= len(summary):
        opcode, length = RECORD.unpack_from(summary, pos)
        body, pos = pos + 9, pos + 9 + length
        if pos > len(summary):
            raise corrupt(path, summary_start, "a summary record runs past the footer")
        if opcode == CHANNEL:
            note_channel(path, summary, body, pos, summary_start, channels, set())
    return list(channels.values())


# -- shared with the reader's pass ----------------------------------------------------


def corrupt(path: str, offset: int, why: str) -> NotALogError:
    """The error for a record that contradicts itself."""
    return NotALogError(f"{path}: the record at byte {offset} is corrupt: {why}")


def check_length(path: str, offset: int, opcode: int, length: int) -> None:
    """Refuse to read a record over the size limit (a corrupt length field)."""
    if length > MAX_RECORD_BYTES:
        raise NotALogError(
            f"{path}: the record at byte {offset} (opcode {opcode:#04x}) is "
            f"{length} bytes, over the {MAX_RECORD_BYTES >> 20} MiB limit"
        )


def read_body(f: BinaryIO, path: str, offset: int, opcode: int, length: int) -> bytes | None:
    """Read one record's body (at the file's position); None if the file ends first."""
    check_length(path, offset, opcode, length)
    body = f.read(length)
    return body if len(body) == length else None


def note_channel(
    path: str,
    block: bytes,
    body: int,
    end: int,
    offset: int,
    channels: dict[int, str],
    event_ids: set[int],
) -> None:
    """Note the channel record ``block[body:end]``; an ``/rcs/events`` channel must carry JSON."""
    try:
        channel, topic, encoding = channel_record(block, body, end)
    except Corrupt as exc:
        raise corrupt(path, offset, str(exc)) from None
    channels[channel] = topic
    if topic == EVENTS_TOPIC:
        if encoding != "json":
            raise NotALogError(
                f"{path}: channel '{EVENTS_TOPIC}' is not JSON-encoded ({encoding!r})"
            )
        event_ids.add(channel)


def open_file(path: str) -> BinaryIO:
    """Open a log file to read; a one-line error for what cannot be one (a FIFO never blocks)."""
    try:
        mode = os.stat(path).st_mode  # (a stat never blocks; opening a FIFO does)
        if stat.S_ISDIR(mode):
            raise NotALogError(f"{path} is a directory, not a log file")
        if not stat.S_ISREG(mode):
            raise NotALogError(
                f"{path} is {_kind_of_file(mode)}, not a regular file: a log is read "
                "by seeking (its head, the summary at its end, then its events), so it "
                "cannot be read as a stream; save it to a file first"
            )
        return open(path, "rb")
    except FileNotFoundError:
        raise NotALogError(f"{path}: no such file") from None
    except OSError as exc:
        raise NotALogError(f"{path}: cannot read it ({exc.strerror})") from None


def nesting(obj: object) -> int:
    """How deep lists and dicts nest in ``obj`` (a scalar: 0), without recursing."""
    deepest = 0
    stack = [(obj, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            item = list(item.values())
        elif not isinstance(item, list):
            continue
        deepest = max(deepest, depth)
        stack.extend((x, depth + 1) for x in item if isinstance(x, dict | list))
    return deepest


def _kind_of_file(mode: int) -> str:
    """What a file that is not a regular file is, for the error message."""
    for test, kind in (
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return kind
    return "a special file"
