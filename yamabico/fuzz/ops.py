"""Programs as data: a small instruction list and the one program that interprets it.

A fuzzed process runs :func:`fuzz_program`, a re-entrant generator (as an OS-9
memory module backs several processes, "the same text may be used by more than
one process"); its instruction list comes in ``ctx.params["ops"]``. Because the
program is data, a generated machine can be written out as a scenario and run
again (``yamabico reproduce``).

A process runs its list once, then waits forever, taking every message that
comes ("almost all of them in turn into the wait state"). So every fuzzed run
ends: alarms and job commands are finite, and a process that only waits never
uses the processor without a message.
"""

from __future__ import annotations

import functools
from collections.abc import Generator, Sequence
from dataclasses import dataclass
from typing import Any, Final, Literal, TypeAlias, cast

from yamabico.kernel import SVC, Alarm, Compute, Context, Io, IoResult, Message, Send, Wait
from yamabico.kernel.device import DeviceCall
from yamabico.trace.events import OK, Address

#: A send's destination: an address, the process itself, or register A (the last sender).
Target: TypeAlias = Address | Literal["self", "sender"]

ECHO_DEVICE: Final = "echo"  # the one device fuzzed PUs may carry: it answers its input


@dataclass(frozen=True, slots=True)
class OpWait:
    """``Wait()``: free the last buffer, take the next message or go to wait."""


@dataclass(frozen=True, slots=True)
class OpSend:
    """``Send(dst, data)`` with ``length`` bytes whose first byte is ``key``."""

    dst: Target
    length: int  # > 255 is a bad call (EINVAL)
    key: int


@dataclass(frozen=True, slots=True)
class OpCompute:
    """``Compute(us)``; a negative ``us`` is a bad call."""

    us: int


@dataclass(frozen=True, slots=True)
class OpAlarm:
    """``Alarm(us, data)``: RCS sends ``length`` bytes keyed ``key`` after ``us``."""

    us: int
    length: int
    key: int


@dataclass(frozen=True, slots=True)
class OpSleep:
    """``Alarm(us, b"")`` then ``Wait()``: sleep for a cycle time, as a robot process does.

    Two SVCs in one op, so that a generated program makes progress: whatever
    message comes first (the alarm or another) ends the wait.
    """

    us: int


@dataclass(frozen=True, slots=True)
class OpIo:
    """``Io(device, data)`` with ``length`` bytes (a missing device is ENODEV)."""

    device: str
    length: int


@dataclass(frozen=True, slots=True)
class OpFault:
    """Yield something that is not an SVC: the process faults and is never run again."""


Op: TypeAlias = OpWait | OpSleep | OpSend | OpCompute | OpAlarm | OpIo | OpFault

_WAIT: Final = Wait()
_NOT_AN_SVC: Final = cast(SVC, "not an svc")  # a fault on purpose: the kernel must survive it


@functools.lru_cache(maxsize=4096)
def payload(length: int, key: int) -> bytes:
    """The bytes of a generated message: ``key`` first, then a fixed pattern (cached:
    every run of every campaign asks for the same few)."""
    if length <= 0:
        return b""
    return bytes([key & 0xFF]) + bytes((key + 7 * i) & 0xFF for i in range(1, length))


def echo_device(call: DeviceCall) -> IoResult:
    """A device that answers every exchange with its own input."""
    return IoResult(OK, call.data)


def _compile(op: Op, ctx: Context) -> tuple[SVC, ...] | None:
    """The SVCs an op always yields, or None when they depend on the run (a reply)."""
    if isinstance(op, OpWait):
        return (_WAIT,)
    if isinstance(op, OpSleep):
        return (Alarm(op.us, b""), _WAIT)
    if isinstance(op, OpSend):
        if op.dst == "sender":
            return None
        dst = ctx.address if op.dst == "self" else op.dst
        return (Send(dst, payload(op.length, op.key)),)
    if isinstance(op, OpCompute):
        return (Compute(op.us),)
    if isinstance(op, OpAlarm):
        return (Alarm(op.us, payload(op.length, op.key)),)
    if isinstance(op, OpIo):
        return (Io(op.device, payload(op.length, 0x5A)),)
    return (_NOT_AN_SVC,)


def fuzz_program(ctx: Context) -> Generator[SVC, Any, None]:
    """Run the instruction list ``ctx.params["ops"]`` once, then wait forever."""
    ops: Sequence[Op] = ctx.params.get("ops", ())
    compiled = [(_compile(op, ctx), op) for op in ops]
    sender: Address = (ctx.pu, 0)  # register A before any message came: RCS
    for svcs, op in compiled:
        if svcs is None:
            assert isinstance(op, OpSend)  # only a reply is compiled late
            svcs = (Send(sender, payload(op.length, op.key)),)
        for svc in svcs:
            result = yield svc
            if isinstance(result, Message):
                sender = result.sender  # "the parent's pid is given on register A"
    while True:
        yield _WAIT
