"""One pass over a log's data section: each chunk decompressed, each top-level record raw.

The reader (:mod:`yamabico.trace.reader`) parses what this yields; this module only
walks the file's records (``opcode (u8), length (u64), body``), skips those no reader
needs (attachments, metadata, indexes), checks each length against the limits before
reading it, and notes where the file ends: at its data-end record or footer, or cut
short (a hard kill), which must read as *incomplete*, not as an error.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Final

from yamabico.errors import NotALogError
from yamabico.trace.loghead import check_length, corrupt, open_file, read_body
from yamabico.trace.mcapfile import (
    CHANNEL,
    CHUNK,
    DATA_END,
    FOOTER,
    MESSAGE,
    RECORD,
    SCHEMA,
    Corrupt,
    MissingCodec,
    chunk_records,
)

#: The records a reader needs; the others are skipped without being read.
_WANTED: Final = frozenset((CHUNK, MESSAGE, CHANNEL, SCHEMA))


class DataSection:
    """Iterate ``(offset, records)`` over the data section of the log at ``path``.

    ``data_start`` is the byte after the log's head (``loghead.read_head``);
    ``finished`` says whether the file ends with a footer and the magic. Once the
    iteration has ended without an error, :attr:`cut` says why the file stopped early,
    or is None if it is whole. Each iteration opens and closes its own file handle.
    """

    def __init__(self, path: str, data_start: int, finished: bool) -> None:
        self.path = path
        self.data_start = data_start
        self.finished = finished
        #: Why the last full pass stopped before the data section's end, or None.
        self.cut: str | None = None

    def __iter__(self) -> Iterator[tuple[int, bytes]]:
        cut: str | None = None
        with open_file(self.path) as f:
            size = os.fstat(f.fileno()).st_size
            offset = self.data_start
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
                opcode, length = RECORD.unpack(head)
                if opcode in (DATA_END, FOOTER):
                    if not self.finished:
                        cut = (
                            f"the file is cut short at byte {size}, in its summary or footer "
                            "(every event was read)"
                        )
                    break
                following = offset + 9 + length
                wanted = opcode in _WANTED
                if wanted:
                    check_length(self.path, offset, opcode, length)
                if following > size:
                    cut = (
                        f"the file is cut short at byte {size}, inside the record at byte "
                        f"{offset}; the events up to the last complete chunk were read"
                    )
                    break
                if wanted:
                    body = read_body(f, self.path, offset, opcode, length)
                    if body is None:  # the file shrank under us
                        cut = f"the file is cut short inside the record at byte {offset}"
                        break
                    yield offset, self._unchunk(body, offset) if opcode == CHUNK else head + body
                else:
                    f.seek(following)
                offset = following
        self.cut = cut

    def _unchunk(self, body: bytes, offset: int) -> bytes:
        """The records inside a chunk, decompressed and checked against its CRC."""
        try:
            return chunk_records(body)
        except Corrupt as exc:
            raise corrupt(self.path, offset, str(exc)) from None
        except MissingCodec as exc:
            raise NotALogError(
                f"{self.path} has {exc} chunks: install the '{exc}' package to read it"
            ) from None
