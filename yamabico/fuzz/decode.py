"""One op of a generated program from a code byte and its argument bytes.

Shared by the machine generator (:mod:`~yamabico.fuzz.blueprint`, for its bad
calls) and the stateful test of the reference model, which drives programs op
by op.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from yamabico.fuzz.ops import (
    ECHO_DEVICE,
    Op,
    OpAlarm,
    OpCompute,
    OpFault,
    OpIo,
    OpSend,
    OpSleep,
    OpWait,
    Target,
)
from yamabico.trace.events import Address

POOLS: Final = (2048, 256, 64, 24)  # [bytes]: from roomy to a few small buffers (ENOBUF)
NOWHERE: Final = ("nowhere", 1)  # an address on no PU: ENOPROC


@dataclass(frozen=True, slots=True)
class Reach:
    """The addresses a process's ops may name."""

    me: Address
    known: tuple[Address, ...]  # children and servers
    unknown_pid: Address  # a pid nobody has on the process's PU: ENOPROC
    unlinked: Address | None  # a process on a PU no link reaches: ENOLINK


class ArgBytes:
    """The argument bytes of a program, consumed in order (0 once they run out)."""

    __slots__ = ("data", "i")

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.i = 0

    def next(self) -> int:
        i = self.i
        self.i = i + 1
        return self.data[i] if i < len(self.data) else 0


def decode_op(code: int, args: ArgBytes, reach: Reach, bad_calls: bool) -> Op:
    """One instruction from its code byte; low codes are the simple, well-behaved ones.

    Discussion: Hypothesis draws a program as two byte strings (codes and
    arguments) rather than as one draw per field: a byte string is one choice,
    ten times cheaper to generate, and its shrinker deletes bytes (ops) and
    lowers them (towards ``wait``, short messages, small times).
    """
    if not bad_calls:
        code = code * 200 // 256  # the codes of bad calls (200..255) never come
    if code < 12:
        return OpWait()  # rare: a plain wait may wait for ever, and the program stops there
    if code < 72:
        return OpSleep(80 * args.next())  # 0..20 ms: a cycle time
    length = args.next() % 7
    key = args.next() % 4  # the paper's keys: 0 start, 1 stop, 2 change parameter
    if code < 128 and reach.known:
        return OpSend(reach.known[args.next() % len(reach.known)], length, key)
    if code < 148:
        return OpSend("sender", length, key)  # answer register A
    if code < 172:
        return OpCompute(12 * args.next())  # 0..3 ms
    if code < 192:
        return OpAlarm(80 * args.next(), length % 4, key)
    if code < 200:
        return OpIo(ECHO_DEVICE, length)
    # Bad calls: each must come back as an error status or a fault, never a crash.
    if code < 210:
        return OpSend("self", length, key)  # ESELF
    if code < 220:
        return OpSend(reach.unknown_pid, length, key)  # ENOPROC
    if code < 228:
        return OpSend(reach.unlinked or NOWHERE, length, key)  # ENOLINK, or ENOPROC
    if code < 238:
        dst: Target = reach.known[0] if reach.known else "sender"
        return OpSend(dst, 256 + args.next() % 45, key)  # EINVAL: "from 0 to 255"
    if code < 246:
        return (OpCompute(-1), OpAlarm(-1, 0, 0), OpAlarm(0, 256, 0))[args.next() % 3]
    if code < 252 or args.next() >= 64:
        return OpIo("nodev", length)  # ENODEV
    return OpFault()  # one op in ~256: a fault ends the program
