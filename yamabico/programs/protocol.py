"""Message formats of the robot's processes: key first, the parameters after it.

"The first byte of each message is called the key of the message, which
classifies its purpose." Numbers after the key are big-endian; a distance is
in millimetres (``u16``, ``0xFFFF`` = no echo) unless a table says cm; an angle
is in tenths of a degree (``s16``, positive = counter-clockwise = left).

Sonar PU process ``SONAR`` (input, from any process; replies go to the sender):

============================= ============================================
``<0 mask>``                  start: readings of the transducers in ``mask`` every cycle
``<1>``                       stop: cancel everything this sender asked for
``<2 trig near:u16cm mask>``  watch: report once when one of ``trig`` reads below
                              ``near``, with the ranges of ``trig | mask``
``<3 mask>``                  read once
``<4 t:u16ms>``               designate cycle time
============================= ============================================

Its output is ``<k seq mask flags r...>`` with ``k`` the request's key (0, 2, 3),
``seq`` the cycle number (mod 256), one ``u16`` range per bit set in ``mask``
(bit 0 left, 1 front, 2 right, 3 rear) and ``flags`` bit 0 set when the front
echo comes from a *moving* obstacle (the discrimination of successive readings).

Leg PU process ``LEG`` (input; commands queue up and run one after another):

======================== =================================================
``<0 v:u16>``            walk straight at ``v`` cm/s until another command comes
``<1>``                  stop: terminate the current command, forget the queue
``<2 d:s16 r:u16 v f>``  turn by ``d`` along a curve of radius ``r`` cm (0: on the spot)
``<3 l:u16 v:u16 f>``    go straight ``l`` cm
``<4>``                  report when the locus is straight again
======================== =================================================

``f`` bit 0 asks for ``<0 k>`` "done" when the command ``k`` has finished. The leg
answers ``<1 k>`` (abnormal stop: the robot touched something while executing
``k``) to the sender of the current command and to whoever asked ``<4>``, and
``<2>`` (the locus is straight again) to whoever asked ``<4>``.

Device registers (``Io`` on the sonar and leg PUs) and their interrupts, which
RCS delivers as messages from pid 0:

======================== =================================================
sonar ``<0 mask>``       fire; interrupt ``<0xE0 mask r...>`` when the echoes are in
leg ``<0 v:u16mm/s l:u32mm>`` straight (``l`` = 0: endless)
leg ``<1>``              halt
leg ``<2 d:s16 r:u16mm v:u16mm/s>`` turn
leg interrupts           ``<0xF0>`` command finished, ``<0xF1>`` contact: stopped
======================== =================================================
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

NO_ECHO: Final = 0xFFFF

# Transducer bits.
LEFT: Final = 1 << 0
FRONT: Final = 1 << 1
RIGHT: Final = 1 << 2
REAR: Final = 1 << 3
ALL: Final = LEFT | FRONT | RIGHT | REAR
BITS: Final = (LEFT, FRONT, RIGHT, REAR)

# SONAR keys.
S_START, S_STOP, S_WATCH, S_ONCE, S_CYCLE = 0, 1, 2, 3, 4
MOVING: Final = 0x01  # flags bit

# LEG keys (input), and the keys of its reports.
L_WALK, L_STOP, L_TURN, L_GO, L_NOTIFY = 0, 1, 2, 3, 4
L_DONE, L_ABNORMAL, L_STRAIGHT = 0, 1, 2
REPORT_DONE: Final = 0x01

# Device registers and interrupts.
DEV_FIRE: Final = 0x00
DEV_STRAIGHT, DEV_HALT, DEV_TURN = 0, 1, 2
IRQ_ECHO: Final = 0xE0
IRQ_DONE: Final = 0xF0
IRQ_CONTACT: Final = 0xF1


def u16(v: int) -> bytes:
    """An unsigned 16-bit number, clamped."""
    return struct.pack(">H", max(0, min(0xFFFF, int(v))))


def s16(v: int) -> bytes:
    """A signed 16-bit number, clamped."""
    return struct.pack(">h", max(-0x8000, min(0x7FFF, int(v))))


def get_u16(data: bytes, at: int) -> int:
    """The unsigned 16-bit number at ``at``."""
    value: int = struct.unpack_from(">H", data, at)[0]
    return value


def get_s16(data: bytes, at: int) -> int:
    """The signed 16-bit number at ``at``."""
    value: int = struct.unpack_from(">h", data, at)[0]
    return value


def mm(range_m: float | None) -> int:
    """A range in metres as the ``u16`` millimetres of a message."""
    return NO_ECHO if range_m is None else max(0, min(NO_ECHO - 1, round(range_m * 1000.0)))


def bits_of(mask: int) -> list[int]:
    """The transducer bits set in ``mask``, in bit order."""
    return [b for b in BITS if mask & b]


def encode_ranges(mask: int, ranges_mm: Sequence[int]) -> bytes:
    """The ``u16`` ranges of a report, one per bit of ``mask``."""
    return b"".join(u16(r) for r in ranges_mm[: len(bits_of(mask))])


@dataclass(frozen=True, slots=True)
class SonarReport:
    """A decoded ``<k seq mask flags r...>`` report of the sonar PU."""

    key: int
    seq: int
    mask: int
    flags: int
    ranges: dict[int, float | None]  # bit -> metres, None when no echo

    @property
    def moving(self) -> bool:
        """True when the front echo comes from a moving obstacle."""
        return bool(self.flags & MOVING)

    def get(self, bit: int) -> float | None:
        """The range of transducer ``bit`` [m] (None: no echo or not asked for)."""
        return self.ranges.get(bit)


def encode_report(key: int, seq: int, mask: int, flags: int, ranges_mm: dict[int, int]) -> bytes:
    """A sonar report with the ranges of the bits in ``mask``."""
    body = b"".join(u16(ranges_mm.get(b, NO_ECHO)) for b in bits_of(mask))
    return bytes([key, seq & 0xFF, mask, flags]) + body


def decode_report(data: bytes) -> SonarReport | None:
    """Decode a sonar report; None when it is malformed."""
    if len(data) < 4:
        return None
    key, seq, mask, flags = data[0], data[1], data[2], data[3]
    bits = bits_of(mask)
    if len(data) < 4 + 2 * len(bits):
        return None
    ranges: dict[int, float | None] = {}
    for i, b in enumerate(bits):
        raw = get_u16(data, 4 + 2 * i)
        ranges[b] = None if raw == NO_ECHO else raw / 1000.0
    return SonarReport(key, seq, mask, flags, ranges)


def decode_echo(data: bytes) -> dict[int, int]:
    """The ranges [mm] of a sonar device's ``<0xE0 mask r...>`` interrupt, by bit."""
    if len(data) < 2:
        return {}
    mask = data[1]
    out: dict[int, int] = {}
    for i, b in enumerate(bits_of(mask)):
        if 2 + 2 * i + 2 <= len(data):
            out[b] = get_u16(data, 2 + 2 * i)
    return out


def deci_degrees(angle_deg: float) -> int:
    """An angle in degrees as tenths of a degree (rounded)."""
    return round(angle_deg * 10.0)
