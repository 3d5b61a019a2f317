"""The message buffer pool of one processing unit.

"Each message buffer is allocated by RCS if requested, and it is freed after the
message is processed by the receiver." The pool is a fixed number of bytes; a
buffer takes its message's length plus a small descriptor (the link to the next
buffer in the receiver's queue, the length and the sender).
"""

from __future__ import annotations

BUF_HEADER_BYTES = 4  # next-pointer (2), length (1), sender pid (1)


class BufferPool:
    """A finite pool of message buffers; buffer ids come from the machine."""

    __slots__ = ("capacity", "held", "used")

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity  # [bytes]
        self.used = 0  # [bytes], descriptors included
        self.held: dict[int, int] = {}  # buf id -> bytes it takes

    @staticmethod
    def footprint(size: int) -> int:
        """Bytes of the pool a message of ``size`` bytes takes."""
        return size + BUF_HEADER_BYTES

    def fits(self, size: int) -> bool:
        """True when a buffer for ``size`` bytes can be allocated now."""
        return self.used + size + BUF_HEADER_BYTES <= self.capacity

    def take(self, buf: int, size: int) -> None:
        """Hold buffer ``buf`` for ``size`` bytes; the caller checked ``fits``."""
        cost = size + BUF_HEADER_BYTES
        self.used += cost
        self.held[buf] = cost

    def give(self, buf: int) -> None:
        """Return buffer ``buf`` to the pool."""
        self.used -= self.held.pop(buf)
