"""The MCAP records a log is made of: opcodes, limits, a field cursor and a chunk's records.

MCAP (https://mcap.dev/spec) is a magic, then records of ``opcode (u8),
length (u64), body``; a chunk record holds compressed schema, channel and
message records. This module knows the format and nothing of yamabico's
events: :mod:`yamabico.trace.reader` walks a file with it. Whatever here finds
a record contradicting itself raises :class:`Corrupt` with the reason only; the
reader says which file and which byte.
"""

from __future__ import annotations

import importlib
import struct
import zlib
from typing import Any, Final

import zstandard

MAGIC: Final = b"\x89MCAP0\r\n"
#: The largest record read into memory (a chunk's compressed bytes, an attachment).
MAX_RECORD_BYTES: Final = 64 * 2**20
#: The largest chunk decompressed.
MAX_CHUNK_BYTES: Final = 64 * 2**20

HEADER: Final = 0x01
FOOTER: Final = 0x02
SCHEMA: Final = 0x03
CHANNEL: Final = 0x04
MESSAGE: Final = 0x05
CHUNK: Final = 0x06
ATTACHMENT: Final = 0x09
METADATA: Final = 0x0C
DATA_END: Final = 0x0F
#: A footer record: opcode, length, summary start, summary offset start, CRC.
FOOTER_BYTES: Final = 1 + 8 + 20
#: A message record's body before its data: channel id, sequence, log time, publish time.
MESSAGE_HEAD: Final = 22

RECORD = struct.Struct("<BQ")
MESSAGE_FIELDS = struct.Struct("<HIQ")
RECORD_CHANNEL = struct.Struct("<BQH")  # a record's header and, for a message, its channel
U16 = struct.Struct("<H")
U32 = struct.Struct("<I")
U64 = struct.Struct("<Q")
_CHUNK_HEAD = struct.Struct("<QQQII")  # start, end, uncompressed size, CRC, compression length


class Corrupt(Exception):
    """A record's body contradicts itself; the caller names the file and offset."""


class MissingCodec(Exception):
    """A chunk is compressed with a codec whose package is not installed."""


class Body:
    """A cursor over one record's body, for the few records parsed field by field."""

    __slots__ = ("buf", "pos")

    def __init__(self, buf: bytes, pos: int = 0) -> None:
        self.buf = buf
        self.pos = pos

    def take(self, n: int) -> bytes:
        end = self.pos + n
        if n < 0 or end > len(self.buf):
            raise Corrupt("a field runs past the end of its record")
        out = self.buf[self.pos : end]
        self.pos = end
        return out

    def u32(self) -> int:
        value: int = U32.unpack(self.take(4))[0]
        return value

    def u64(self) -> int:
        value: int = U64.unpack(self.take(8))[0]
        return value

    def text(self) -> str:
        try:
            return self.take(self.u32()).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise Corrupt("a string is not UTF-8") from exc

    def string_map(self) -> dict[str, str]:
        end = self.u32() + self.pos
        out: dict[str, str] = {}
        while self.pos < end:
            key = self.text()
            out[key] = self.text()
        if self.pos != end:
            raise Corrupt("a map runs past its declared length")
        return out


def channel_record(block: bytes, body: int, end: int) -> tuple[int, str, str]:
    """``(channel id, topic, message encoding)`` of the channel record in ``block[body:end]``."""
    try:
        cursor = Body(block[:end], body)
        channel: int = U16.unpack(cursor.take(2))[0]
        cursor.take(2)  # schema id
        topic = cursor.text()
        encoding = cursor.text()
    except Corrupt as exc:
        raise Corrupt(f"a channel record is malformed: {exc}") from None
    return channel, topic, encoding


def chunk_records(body: bytes) -> bytes:
    """The records inside a chunk record's body, decompressed and checked against its CRC."""
    try:
        _, _, size, crc, name_len = _CHUNK_HEAD.unpack_from(body, 0)
        cursor = Body(body, _CHUNK_HEAD.size)
        compression = cursor.take(name_len).decode("utf-8", errors="replace")
        data = cursor.take(cursor.u64())
    except (struct.error, Corrupt):
        raise Corrupt("its header is malformed") from None
    if size > MAX_CHUNK_BYTES:
        raise Corrupt(f"it unpacks to {size} bytes, over the limit")
    if size == 0:
        records = b""  # (max_output_size=0 would mean "no limit")
    elif compression == "zstd":
        try:
            declared = zstandard.frame_content_size(data)
            if declared not in (size, zstandard.CONTENTSIZE_UNKNOWN):
                raise Corrupt("its zstd frame disagrees with its size")
            records = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        except zstandard.ZstdError as exc:
            raise Corrupt(f"zstd cannot decompress it ({exc})") from None
    elif compression == "":
        records = data
    elif compression == "lz4":
        records = _unlz4(data, size)
    else:
        raise Corrupt(f"its compression {compression!r} is unknown")
    if len(records) != size:
        raise Corrupt("it unpacks to a size other than declared")
    if crc and zlib.crc32(records) != crc:
        raise Corrupt("its CRC does not match")
    return records


def _unlz4(data: bytes, size: int) -> bytes:
    try:
        lz4_frame: Any = importlib.import_module("lz4.frame")
    except ImportError:
        raise MissingCodec("lz4") from None
    try:
        decompressor = lz4_frame.LZ4FrameDecompressor()
        out: bytes = decompressor.decompress(data, max_length=size)
    except RuntimeError as exc:
        raise Corrupt(f"lz4 cannot decompress it ({exc})") from None
    if not decompressor.eof:
        raise Corrupt("it unpacks to more than its declared size")
    return out
