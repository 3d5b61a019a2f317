"""The parameters of the paper's messages, by who sends what to whom (``docs/programs.md``).

"The first byte of each message is called the key of the message, which
classifies its purpose." The parameters after the key are big-endian; their
names and widths are those of the tables in docs/programs.md, so that a
property reads ``<2 t>`` to WALW as ``key = 2`` and ``args.t``.

Why a table here and not an import: ``yamabico/programs/protocol.py`` encodes
these messages and ``yamabico/replay/protocol.py`` names them, but properties
judge the trace only (the layering forbids importing programs/), and neither
module holds the layouts as data. The table is the documented protocol, checked
against recorded runs by ``tests/props/test_messages.py``.

Which table applies is decided as the replay decides a message's meaning: a
message from a child to its parent is one of the child's *output* messages, one
from a server of the receiver is the server's *reply*, anything else one of the
receiver's *input* messages.
"""

from __future__ import annotations

import struct
from typing import Any, Final

#: Field kinds: struct format and width [bytes].
_KINDS: Final[dict[str, tuple[str, int]]] = {"u8": (">B", 1), "u16": (">H", 2), "s16": (">h", 2)}

Layout = tuple[tuple[str, str], ...]

_SONAR_REPORT: Final[Layout] = (("seq", "u8"), ("mask", "u8"), ("flags", "u8"))

#: Input messages, by receiver name and key.
INPUT: Final[dict[tuple[str, int], Layout]] = {
    ("WALW", 2): (("t", "u16"),),
    ("FLW", 2): (("wl", "u16"),),
    ("FLW", 3): (("t", "u16"),),
    ("MF", 2): (("ssf", "u16"),),
    ("CD", 0): (("d", "s16"),),
    ("SONAR", 0): (("mask", "u8"),),
    ("SONAR", 2): (("trig", "u8"), ("near", "u16"), ("mask", "u8")),
    ("SONAR", 3): (("mask", "u8"),),
    ("SONAR", 4): (("t", "u16"),),
    ("LEG", 0): (("v", "u16"),),
    ("LEG", 2): (("d", "s16"), ("r", "u16"), ("v", "u16"), ("f", "u8")),
    ("LEG", 3): (("l", "u16"), ("v", "u16"), ("f", "u8")),
    ("LOCAL", 2): (("t", "u16"),),
    ("REMOTE", 2): (("t", "u16"),),
}

#: Output messages to the parent, by sender name and key.
OUTPUT: Final[dict[tuple[str, int], Layout]] = {
    ("FLW", 0): (("wwl0", "u16"), ("wwl1", "u16"), ("ss", "u8")),
    ("FLW", 1): (("back", "u16"),),
    ("FLW", 3): (("psi", "s16"),),
    ("MF", 0): (("ssf", "u16"),),
    ("MF", 1): (("ssf", "u16"),),
    ("LOCAL", 0): (("n", "u8"),),
    ("REMOTE", 0): (("n", "u8"),),
}

#: Replies of the servers, by sender name and key. SONAR's ranges follow (see below).
REPLY: Final[dict[tuple[str, int], Layout]] = {
    ("SONAR", 0): _SONAR_REPORT,
    ("SONAR", 2): _SONAR_REPORT,
    ("SONAR", 3): _SONAR_REPORT,
    ("LEG", 0): (("k", "u8"),),
    ("LEG", 1): (("k", "u8"),),
}

#: Transducer bits of a sonar report's mask, in order, and the field of each range [mm].
TRANSDUCERS: Final = ("left", "front", "right", "rear")
NO_ECHO: Final = 0xFFFF

#: Every name a message's ``args`` can hold (for "did you mean").
ARG_NAMES: Final[frozenset[str]] = frozenset(
    {n for table in (INPUT, OUTPUT, REPLY) for layout in table.values() for n, _ in layout}
    | set(TRANSDUCERS)
    | {"moving"}
)

CHILD: Final = "child"
SERVER: Final = "server"
OTHER: Final = "other"


def layout(sender: str, receiver: str, key: int, relation: str) -> Layout | None:
    """The parameters of message ``key`` from ``sender`` to ``receiver``, if documented."""
    if relation == CHILD:
        return OUTPUT.get((sender, key))
    if relation == SERVER:
        return REPLY.get((sender, key))
    return INPUT.get((receiver, key))


def decode(data: bytes, fields: Layout, sonar_report: bool) -> dict[str, Any]:
    """The parameters of ``data`` (key first); a field cut short is left out."""
    out: dict[str, Any] = {}
    at = 1
    for name, kind in fields:
        fmt, width = _KINDS[kind]
        if at + width > len(data):
            return out
        out[name] = struct.unpack_from(fmt, data, at)[0]
        at += width
    if sonar_report and "mask" in out and "flags" in out:
        out["moving"] = bool(out["flags"] & 1)
        for bit, name in enumerate(TRANSDUCERS):
            if out["mask"] & (1 << bit):
                if at + 2 > len(data):
                    break
                out[name] = struct.unpack_from(">H", data, at)[0]
                at += 2
    return out
