"""The trace contract, format version "1": every event the RCS kernel emits.

This module is the one contract between the kernel and everything downstream of
a log (the verifier, the replay, audits of logs this kernel did not write). Each
event is a frozen msgspec Struct tagged by its ``kind``; one definition gives the
typed Python objects, the JSON encoding, the JSON Schema (``docs/trace-format.md``)
and the validating decoder for untrusted logs.

Field types are deliberately loose where a *rule* is at stake (a pid is an
``int``, not ``0..255``): a malformed value must reach the verifier as a failed
invariant with its ``seq``, not vanish as a decoding error.
"""

from __future__ import annotations

from typing import Any, Final, TypeAlias

import msgspec

FORMAT_VERSION: Final = "1"

#: An address on the machine: ``[pu, pid]``. pid 0 is RCS itself.
Address: TypeAlias = tuple[str, int]

#: The paper's three process states (Figure 4).
RUNNING: Final = "running"
ACTIVE: Final = "active"
WAIT: Final = "wait"
STATES: Final = (RUNNING, ACTIVE, WAIT)

#: Causes of a state transition.
CAUSES: Final = ("boot", "dispatch", "preempt", "wait", "message")

#: SVC statuses. ``ok`` or an error code.
OK: Final = "ok"
EINVAL: Final = "EINVAL"  # a bad argument: length over 255, negative time, not bytes
ENOPROC: Final = "ENOPROC"  # no such process (or PU) to send to
ESELF: Final = "ESELF"  # send to self: "can't wake up by itself"
ENOBUF: Final = "ENOBUF"  # the PU's buffer pool is exhausted
ENOLINK: Final = "ENOLINK"  # the destination PU exists but no link reaches it
ENODEV: Final = "ENODEV"  # no such device on this PU
STATUSES: Final = (OK, EINVAL, ENOPROC, ESELF, ENOBUF, ENOLINK, ENODEV)


class _Event(msgspec.Struct, frozen=True, kw_only=True, tag_field="kind", gc=False):
    """Fields common to every kernel event.

    ``gc=False``: events hold only scalars, strings and lists/dicts of them, so they
    can never be part of a reference cycle; untracked, a list of millions of events
    costs the garbage collector nothing.
    """

    seq: int  # 0, 1, 2, ... global across PUs
    t: int  # virtual time [us], non-decreasing with seq
    pu: str  # the processing unit the event happened on


class Proc(_Event, tag="proc", frozen=True, kw_only=True):
    """A process exists (boot only)."""

    pid: int
    name: str
    priority: int
    program: str
    children: list[Address] = []  # the processes it is the parent of (Figure 5)
    servers: list[Address] = []  # other addresses it knows beforehand


class State(_Event, tag="state", frozen=True, kw_only=True):
    """A process changes state; ``from`` is null for the boot transition."""

    pid: int
    from_: str | None = msgspec.field(name="from")
    to: str
    cause: str
    msg: int | None = None  # the waking message when cause is "message"


class Svc(_Event, tag="svc", frozen=True, kw_only=True):
    """A supervisor call as it took effect, with its result status."""

    pid: int
    svc: str
    args: dict[str, Any] = {}
    status: str


class BufAlloc(_Event, tag="buf_alloc", frozen=True, kw_only=True):
    """A buffer taken from ``pu``'s pool for message ``msg``."""

    buf: int
    size: int
    msg: int


class BufFree(_Event, tag="buf_free", frozen=True, kw_only=True):
    """A buffer returned to ``pu``'s pool."""

    buf: int


class MsgSend(_Event, tag="msg_send", frozen=True, kw_only=True):
    """A message created on ``pu`` (= ``src_pu``); ``src_pid`` 0 is RCS."""

    msg: int
    src_pu: str
    src_pid: int
    dst_pu: str
    dst_pid: int
    len: int
    key: int | None
    data: str  # lowercase hex
    buf: int


class MsgDeliver(_Event, tag="msg_deliver", frozen=True, kw_only=True):
    """A message queued for receiver ``pid`` on ``pu`` in buffer ``buf``."""

    msg: int
    pid: int
    buf: int


class MsgReceive(_Event, tag="msg_receive", frozen=True, kw_only=True):
    """The receiver took the message through ``wait``."""

    msg: int
    pid: int


class LinkTx(_Event, tag="link_tx", frozen=True, kw_only=True):
    """An inter-PU message starts crossing a link."""

    msg: int
    link: str
    to_pu: str


class LinkRx(_Event, tag="link_rx", frozen=True, kw_only=True):
    """An inter-PU message has crossed a link."""

    msg: int
    link: str
    from_pu: str


class Fault(_Event, tag="fault", frozen=True, kw_only=True):
    """A process raised or yielded something that is not an SVC."""

    pid: int
    error: str


class RunEnd(_Event, tag="run_end", frozen=True, kw_only=True):
    """The last event of every complete log."""

    reason: str  # "duration", "exit", "idle", "interrupted", "max_events", "stopped"
    t_end: int


Event: TypeAlias = (
    Proc
    | State
    | Svc
    | BufAlloc
    | BufFree
    | MsgSend
    | MsgDeliver
    | MsgReceive
    | LinkTx
    | LinkRx
    | Fault
    | RunEnd
)

EVENT_TYPES: Final[tuple[type[_Event], ...]] = (
    Proc,
    State,
    Svc,
    BufAlloc,
    BufFree,
    MsgSend,
    MsgDeliver,
    MsgReceive,
    LinkTx,
    LinkRx,
    Fault,
    RunEnd,
)

#: ``kind`` -> event class.
KINDS: Final[dict[str, type[_Event]]] = {
    cls.__struct_config__.tag: cls  # type: ignore[misc]
    for cls in EVENT_TYPES
}

_encoder = msgspec.json.Encoder()
_decoder: msgspec.json.Decoder[Event] = msgspec.json.Decoder(Event)


def encode(event: Event) -> bytes:
    """Encode one event as the JSON of the trace format."""
    return _encoder.encode(event)


def decode(data: bytes) -> Event:
    """Decode and validate one event; raises ``msgspec.ValidationError``."""
    return _decoder.decode(data)


def to_builtins(event: Event) -> dict[str, Any]:
    """The event as a plain dict, exactly as it is written (``from``, not ``from_``)."""
    out: dict[str, Any] = msgspec.to_builtins(event)
    return out


def json_schema() -> dict[str, Any]:
    """The JSON Schema of one event of format version 1."""
    schema: dict[str, Any] = msgspec.json.schema(Event)
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "yamabico RCS trace event, format version " + FORMAT_VERSION
    return schema
