"""Names of the robot's messages, for the log lines: ``brain/WALW send → brain/FLW <0> start``.

"The first byte of each message is called the key of the message, which
classifies its purpose." Section V of the paper lists each process's input and
output messages; ``yamabico/programs`` documents the ones it adds (the sonar
and leg PUs' processes, replies, interrupts). The replay reads only the trace,
so it repeats those tables here and knows a process by the name its ``proc``
event gives it, and a message's meaning by who sent it to whom:

* from a child to its parent (``proc.children``): one of the child's *output*
  messages ("MF ... send a warning to the parent");
* from one of the receiver's servers (``proc.servers``): the server's *reply*;
* anything else (including RCS's job commands and interrupts): one of the
  receiver's *input* messages.

A message the tables do not know is shown as bytes only (``<7 0a0b>``).
"""

from __future__ import annotations

from typing import Final

#: Input messages, by receiver name and key ("(1) Input messages").
INPUT: Final[dict[tuple[str, int | None], str]] = {
    ("WALW", 0): "start",
    ("WALW", 1): "stop",
    ("WALW", 2): "designate cycle time",
    ("FLW", 0): "start",
    ("FLW", 1): "stop",
    ("FLW", 2): "change parameter",
    ("FLW", 3): "designate cycle time",
    ("MF", 0): "start",
    ("MF", 1): "stop",
    ("MF", 2): "designate minimum distance",
    ("MNTF", 0): "start",
    ("MNTF", 1): "stop",
    ("MNTF", 2): "designate minimum distance",
    ("CD", 0): "start to change the direction",
    ("CD", 1): "stop",
    ("SONAR", 0): "start",
    ("SONAR", 1): "stop",
    ("SONAR", 2): "watch",
    ("SONAR", 3): "read once",
    ("SONAR", 4): "designate cycle time",
    ("SONAR", 0xE0): "echoes (interrupt)",
    ("LEG", 0): "walk straight",
    ("LEG", 1): "stop",
    ("LEG", 2): "turn",
    ("LEG", 3): "go straight",
    ("LEG", 4): "report when the locus is straight again",
    ("LEG", 0xF0): "command finished (interrupt)",
    ("LEG", 0xF1): "contact: stopped (interrupt)",
}

#: Output messages to the parent, by sender name and key ("(2) Output messages").
OUTPUT: Final[dict[tuple[str, int | None], str]] = {
    ("FLW", 0): "the left wall changed",
    ("FLW", 1): "the left wall disappeared",
    ("FLW", 2): "abnormal",
    ("FLW", 3): "heading relative to the wall",
    ("MF", 0): "stationary obstacle found",
    ("MF", 1): "moving obstacle found",
    ("MNTF", 0): "stationary obstacle found",
    ("MNTF", 1): "moving obstacle found",
    ("CD", None): "finished",
    ("CD", 1): "abnormal",
}

#: Replies of the servers, by sender name and key.
REPLY: Final[dict[tuple[str, int | None], str]] = {
    ("SONAR", 0): "readings",
    ("SONAR", 2): "watch report",
    ("SONAR", 3): "readings",
    ("LEG", 0): "done",
    ("LEG", 1): "abnormal stop",
    ("LEG", 2): "the locus is straight again",
}

#: Who a message comes from, as seen by its receiver.
FROM_CHILD: Final = "child"
FROM_SERVER: Final = "server"
FROM_OTHER: Final = "other"

#: Bytes of a message body shown in a log line; the rest is elided.
MAX_BODY_BYTES: Final = 16


def describe(data_hex: str, key: int | None, label: str | None) -> str:
    """The paper's notation of a message: ``<0> start``, ``<2 0064> ...``, ``< > finished``."""
    body = data_hex[2:]
    if len(body) > 2 * MAX_BODY_BYTES:
        body = body[: 2 * MAX_BODY_BYTES] + "…"
    if key is None:
        text = "< >"
    elif body:
        text = f"<{key} {body}>"
    else:
        text = f"<{key}>"
    return f"{text} {label}" if label else text


def label(sender: str | None, receiver: str | None, key: int | None, relation: str) -> str | None:
    """What the message means (``relation``: :data:`FROM_CHILD`, ...), or None if unknown."""
    if relation == FROM_CHILD:
        return OUTPUT.get((sender or "", key))
    if relation == FROM_SERVER:
        return REPLY.get((sender or "", key))
    return INPUT.get((receiver or "", key))
