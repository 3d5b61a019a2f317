"""Supervisor calls (SVCs): the only things a process ever yields to RCS.

On the MC6809 an SVC was a software interrupt (SWI) followed by one parameter
byte, with its inputs in registers A, B, X and Y. Here a process is a generator
and an SVC is a small frozen object it yields; RCS performs it and sends the
result back into the generator. The set is closed: yielding anything else is a
``fault`` of the process (the rest of the machine keeps running).

SVCs, ``Message`` and ``IoResult`` are frozen msgspec Structs without garbage
collector tracking: a process builds one per call, and a Struct costs a fifth of
a frozen dataclass to build (docs/kernel.md, "The hot path").

Results:

========== =============================================================
``Wait``    the next :class:`Message` (its ``sender`` is register A)
``Send``    a status string: ``"ok"`` or an error code (``ESELF`` ...)
``Compute`` ``"ok"``
``Alarm``   a status string
``Io``      an :class:`IoResult` from the PU's device
========== =============================================================
"""

from __future__ import annotations

from typing import TypeAlias

import msgspec

from yamabico.trace.events import Address

#: A destination: a local pid, or ``(pu, pid)`` on any PU.
Dest: TypeAlias = int | Address


class Wait(msgspec.Struct, frozen=True, gc=False):
    """Free the processor until a message comes; free the last one received.

    "A process can go into the wait state by using 'wait' SVC to free the
    processor, but can't 'wake up' by itself from wait state."
    """


class Send(msgspec.Struct, frozen=True, gc=False):
    """Send ``data`` (0..255 bytes, the first byte is the key) to ``dst``.

    "A process can send a message in a buffer to another process by using a
    'send' SVC. The length of a message should be from 0 to 255."
    """

    dst: Dest
    data: bytes = b""


class Compute(msgspec.Struct, frozen=True, gc=False):
    """Use the processor for ``us`` microseconds (preemptible)."""

    us: int


class Alarm(msgspec.Struct, frozen=True, gc=False):
    """Ask RCS to send the caller ``data`` after ``us`` microseconds.

    This is how a process gets a cycle time without waking itself: the message
    comes from RCS (pid 0), not from the process.
    """

    us: int
    data: bytes = b""


class Io(msgspec.Struct, frozen=True, gc=False):
    """Exchange ``data`` with the device ``device`` attached to the caller's PU.

    Devices are the robot's hardware (transducers, motor controllers); a device
    answers at once, and may later post RCS messages (interrupts) on its own.
    """

    device: str
    data: bytes = b""


SVC: TypeAlias = Wait | Send | Compute | Alarm | Io
SVC_TYPES: tuple[type, ...] = (Wait, Send, Compute, Alarm, Io)


class Message(msgspec.Struct, frozen=True, gc=False):
    """A received message, as ``Wait`` returns it.

    ``sender`` is the sender's address: the paper's register A, "which can be
    kept for later use". It is ``(pu, 0)`` for a message from RCS (an alarm, a
    job command, a device).
    """

    sender: Address
    data: bytes
    msg: int  # the message id in the trace

    @property
    def key(self) -> int | None:
        """The first byte, which "classifies its purpose"; None when empty."""
        return self.data[0] if self.data else None

    @property
    def body(self) -> bytes:
        """The bytes after the key."""
        return self.data[1:]

    @property
    def from_rcs(self) -> bool:
        """True when RCS itself sent this message (pid 0)."""
        return self.sender[1] == 0


class IoResult(msgspec.Struct, frozen=True, gc=False):
    """What a device answered: a status and the bytes it returned."""

    status: str
    data: bytes = b""
