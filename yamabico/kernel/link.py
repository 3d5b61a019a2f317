"""Links between processing units: full-duplex serial lines.

"Concurrent process facilities are especially useful in multiprocessor systems,
because communication between pu's has to be supported." Each direction is a FIFO:
one message is on the wire at a time and takes ``per_msg_us + per_byte_us * len``.
Nothing is lost: when the destination pool is full, the message waits at the head
of the line (holding its source buffer) until a buffer is freed there.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from yamabico.trace.events import Address


@dataclass(slots=True)
class InFlight:
    """A message held by a link, in its source buffer."""

    msg: int
    src: Address
    dst: Address
    data: bytes
    src_buf: int


@dataclass(slots=True)
class Direction:
    """One direction of a link: a FIFO of messages and the wire."""

    name: str  # the link's name
    src_pu: str
    dst_pu: str
    per_msg_us: int
    per_byte_us: int
    queue: deque[InFlight] = field(default_factory=deque)
    on_wire: InFlight | None = None  # crossing, or arrived and waiting for a buffer
    arrived: bool = False  # on_wire has crossed and waits for a destination buffer
    per_msg_max_us: int = 0  # > per_msg_us: a declared range, chosen per message
    stall_us: int = 0  # > 0: a declared stall fault (kernel/choice.py)
    stall_p: float = 0.0  # the stall's probability in random runs

    def latency_us(self, size: int) -> int:
        """Time one message of ``size`` bytes takes on the wire [us]."""
        return self.per_msg_us + self.per_byte_us * size


def link_name(pu_a: str, pu_b: str) -> str:
    """The name of the link joining two PUs (in the order they were given)."""
    return f"{pu_a}-{pu_b}"
