"""Messages appended to the mcap Writer's chunk in progress, a whole batch at a time.

Discussion: ``mcap.writer.Writer.add_message`` costs about 2 us a message in
Python calls, and its message index is serialized at each chunk's end with two
calls a message (``write8`` of the time, ``write8`` of the offset). At ~10 events
a kernel message these were most of the cost of recording. :class:`ChunkAppender`
writes into the Writer's own chunk builder and statistics exactly what
``add_message`` would (the same bytes, the same statistics, the same chunk cuts:
the golden logs pin it), but for a *run* of messages on one channel at once:
their record heads are built at once as one numpy structured array (viewed as
31-byte items; ``struct.pack`` per message cost half again as much), the run goes to
the chunk's buffer in one write, its index entries are kept as one packed array
(:class:`PackedIndex` joins the pieces at the chunk's end), and the chunk is cut
where the one-message-at-a-time rule would cut it (found by ``searchsorted`` on the
running sizes).

The Writer's internals are reached through its private attributes (its chunk
builder and statistics), so ``pyproject.toml`` holds mcap below its next minor
version, and the golden logs' test fails on any byte of difference when it is
raised.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from itertools import chain
from typing import Any, Final

import numpy as np
import numpy.typing as npt
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import Writer

#: Bytes a message record adds to its chunk besides its payload: opcode (1),
#: length (8), channel id (2), sequence (4), log time (8), publish time (8).
MESSAGE_OVERHEAD: Final = 31
U32: Final = 0xFFFFFFFF
_OPCODE: Final = 0x05
#: A message record's head: opcode 0x05, length, channel id, sequence, log and publish time.
_HEAD: Final = struct.Struct("<BQHIQQ").pack
#: The same head as a packed numpy record, to build a run's heads in one go.
_HEAD_DTYPE: Final = np.dtype(
    [
        ("opcode", "u1"),
        ("length", "<u8"),
        ("channel", "<u2"),
        ("sequence", "<u4"),
        ("log_time", "<u8"),
        ("publish_time", "<u8"),
    ]
)


class PackedIndex(MessageIndex):
    """A chunk's message index for one channel, serialized in one call.

    ``records`` holds the entries added one message at a time since the last run;
    the entries before them are kept packed (u64 time, u64 offset each), in order.
    """

    def __init__(self, channel_id: int, records: list[tuple[int, int]]) -> None:
        super().__init__(channel_id, records)
        self.packed: list[bytes] = []

    def add_run(self, times: npt.NDArray[Any], offsets: npt.NDArray[Any]) -> None:
        """Add the entries of a run of messages: their times and their records' offsets."""
        if self.records:
            self._pack_records()
        pairs = np.empty((len(times), 2), "<u8")
        pairs[:, 0] = times
        pairs[:, 1] = offsets
        self.packed.append(pairs.tobytes())

    def _pack_records(self) -> None:
        records = self.records
        self.packed.append(struct.pack(f"<{2 * len(records)}Q", *chain.from_iterable(records)))
        records.clear()

    def write(self, stream: RecordBuilder) -> None:
        """The same bytes as ``MessageIndex.write``: u16 channel, u32 length, (u64, u64)*."""
        if self.records:
            self._pack_records()
        entries = b"".join(self.packed)
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write(struct.pack("<HI", self.channel_id, len(entries)) + entries)
        stream.finish_record()  # type: ignore[no-untyped-call]


class ChunkAppender:
    """Append message records to ``writer``'s chunk in progress; ``flush`` ends a chunk.

    ``pending`` counts the uncompressed bytes of the chunk in progress (the owner
    adds what it writes there itself, a schema or a channel record); a message that
    takes it over ``chunk_size`` is the last of its chunk, as in the Writer.
    """

    def __init__(self, writer: Writer, chunk_size: int, flush: Callable[[], None]) -> None:
        self._stats: Any = writer._Writer__statistics  # type: ignore[attr-defined]
        self._chunk: Any = writer._Writer__chunk_builder  # type: ignore[attr-defined]
        self._chunk_size = chunk_size
        self._flush = flush
        self.pending = 0

    def append(self, channel_id: int, t_ns: int, data: bytes, sequence: int) -> None:
        """Add one message, as ``Writer.add_message`` does (written out: the common case
        of the simulator's channels and the Foxglove log, one message at a time)."""
        stats = self._stats
        if stats.message_count == 0 or t_ns < stats.message_start_time:
            stats.message_start_time = t_ns
        if t_ns > stats.message_end_time:
            stats.message_end_time = t_ns
        stats.channel_message_counts[channel_id] += 1
        stats.message_count += 1
        chunk = self._chunk
        if chunk.num_messages == 0 or t_ns < chunk.message_start_time:
            chunk.message_start_time = t_ns
        if t_ns > chunk.message_end_time:
            chunk.message_end_time = t_ns
        out = chunk.record_writer._buffer
        index = chunk.message_indices.get(channel_id)
        if index is None:
            index = chunk.message_indices[channel_id] = PackedIndex(channel_id, [])
        index.records.append((t_ns, out.tell()))
        chunk.num_messages += 1
        out.write(_HEAD(_OPCODE, 22 + len(data), channel_id, sequence, t_ns, t_ns))
        out.write(data)
        self.pending += len(data) + MESSAGE_OVERHEAD
        if self.pending > self._chunk_size:
            self._flush()
            self.pending = 0

    def append_run(
        self, channel_id: int, stamps: npt.NDArray[Any], datas: list[bytes], seq: int
    ) -> None:
        """Add ``datas`` at times ``stamps`` (an integer array of valid MCAP times),
        sequence numbers from ``seq``.

        The same as :meth:`append` for each message in turn, chunk cuts included.
        """
        n = len(datas)
        sizes = np.fromiter(map(len, datas), np.int64, n)
        sizes += MESSAGE_OVERHEAD
        # ends[j]: bytes of messages 0..j; message j ends a chunk when it takes
        # pending over chunk_size.
        ends = np.cumsum(sizes)
        start = 0
        while start < n:
            base = int(ends[start - 1]) if start else 0
            limit = self._chunk_size - self.pending + base
            last = max(start, int(np.searchsorted(ends, limit, side="right")))
            cut = last < n
            stop = last + 1 if cut else n
            self._add(
                channel_id,
                stamps[start:stop],
                datas[start:stop],
                sizes[start:stop],
                ends[start:stop] - base,
                seq + start,
            )
            self.pending += int(ends[stop - 1]) - base
            if cut:
                self._flush()
                self.pending = 0
            start = stop

    def _add(
        self,
        channel_id: int,
        stamps: npt.NDArray[Any],
        datas: list[bytes],
        sizes: npt.NDArray[np.int64],
        ends: npt.NDArray[np.int64],
        sequence: int,
    ) -> None:
        """Write messages into the chunk.

        ``stamps``: their times; ``sizes[k]``: the bytes of message k's record;
        ``ends[k]``: those of messages 0..k; ``sequence``: the first one's sequence
        number (the next ones count up, modulo 2**32).
        """
        n = len(datas)
        first, last = int(stamps.min()), int(stamps.max())
        stats = self._stats
        if stats.message_count == 0 or first < stats.message_start_time:
            stats.message_start_time = first
        if last > stats.message_end_time:
            stats.message_end_time = last
        stats.channel_message_counts[channel_id] += n
        stats.message_count += n
        chunk = self._chunk
        if chunk.num_messages == 0 or first < chunk.message_start_time:
            chunk.message_start_time = first
        if last > chunk.message_end_time:
            chunk.message_end_time = last
        chunk.num_messages += n
        out = chunk.record_writer._buffer
        index = chunk.message_indices.get(channel_id)
        if index is None:
            index = chunk.message_indices[channel_id] = PackedIndex(channel_id, [])
        # Where each record starts in the chunk: its end less its size.
        starts = ends - sizes
        starts += out.tell()
        index.add_run(stamps, starts)
        # The record heads of the run at once, as ``_HEAD`` would pack each.
        heads = np.empty(n, _HEAD_DTYPE)
        heads["opcode"] = _OPCODE
        heads["length"] = sizes - (MESSAGE_OVERHEAD - 22)
        heads["channel"] = channel_id
        heads["sequence"] = (np.arange(n, dtype=np.uint64) + (sequence & U32)) & U32
        heads["log_time"] = stamps
        heads["publish_time"] = stamps
        parts: list[bytes] = [b""] * (2 * n)
        parts[::2] = heads.view(f"V{_HEAD_DTYPE.itemsize}").tolist()
        parts[1::2] = datas
        out.write(b"".join(parts))
