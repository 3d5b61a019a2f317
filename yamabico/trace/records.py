"""Compact records: how the kernel hands its events to sinks, in batches.

Discussion: building one msgspec Struct per event costs more than the kernel's own
work for that event, and most events are never looked at one by one (they are
encoded, counted or dropped). So the kernel appends each event as a few *flat
fields* to a list it owns: a record code, then the event's fields in a fixed order.
No object is built per event (a temporary tuple is freed at once, and a list of
ints and strings is not tracked by the garbage collector), and several events can
be appended in one call. A full list is handed to the sink as one batch together
with the ``seq`` of its first record: records carry no ``seq``, it is their rank.

A record is *not* a new trace contract: :func:`events` turns records into the
event Structs of ``yamabico.trace.events``, which remain the contract (the same
JSON, byte for byte). Some codes stand for one event kind with fields fixed in
advance (``R_WAIT`` is an ``svc`` event with ``svc="wait"``, ``args={}``); the
message's ``len``, ``key`` and hex ``data`` are derived from its bytes here, not
by the kernel.

Layouts (each record starts with its code; ``t`` is virtual time [us])::

    R_PROC        t pu pid name priority program children servers
    R_STATE       t pu pid from to cause msg
    R_SVC         t pu pid svc args status
    R_WAIT        t pu pid                          svc "wait", args {}, status ok
    R_COMPUTE     t pu pid us status                svc "compute", args {"us": us}
    R_SEND        t pu pid dst len key status       svc "send", args {dst, len, key}
    R_SEND_TO     t pu pid dst_pu dst_pid len key status   the same, dst [dst_pu, dst_pid]
    R_ALARM       t pu pid us len status            svc "alarm", args {us, len}
    R_BUF_ALLOC   t pu buf size msg
    R_BUF_FREE    t pu buf
    R_MSG_SEND    t pu msg src_pid dst_pu dst_pid data buf   (data: the bytes)
    R_MSG_DELIVER t pu msg pid buf
    R_MSG_RECEIVE t pu msg pid
    R_LINK_TX     t pu msg link to_pu
    R_LINK_RX     t pu msg link from_pu
    R_FAULT       t pu pid error
    R_RUN_END     t pu reason t_end
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any, Final

from yamabico.trace.events import (
    OK,
    BufAlloc,
    BufFree,
    Event,
    Fault,
    LinkRx,
    LinkTx,
    MsgDeliver,
    MsgReceive,
    MsgSend,
    Proc,
    RunEnd,
    State,
    Svc,
)

R_PROC: Final = 0
R_STATE: Final = 1
R_SVC: Final = 2
R_WAIT: Final = 3
R_COMPUTE: Final = 4
R_SEND: Final = 5
R_BUF_ALLOC: Final = 6
R_BUF_FREE: Final = 7
R_MSG_SEND: Final = 8
R_MSG_DELIVER: Final = 9
R_MSG_RECEIVE: Final = 10
R_LINK_TX: Final = 11
R_LINK_RX: Final = 12
R_FAULT: Final = 13
R_RUN_END: Final = 14
R_SEND_TO: Final = 15
R_ALARM: Final = 16

#: Fields of each record, its code included.
WIDTH: Final[tuple[int, ...]] = (9, 8, 7, 4, 6, 8, 6, 4, 9, 6, 5, 6, 6, 5, 5, 9, 7)

_Build = Callable[[list[Any], int, int], Event]


def _proc(r: list[Any], i: int, seq: int) -> Event:
    return Proc(
        seq=seq,
        t=r[i + 1],
        pu=r[i + 2],
        pid=r[i + 3],
        name=r[i + 4],
        priority=r[i + 5],
        program=r[i + 6],
        children=list(r[i + 7]),
        servers=list(r[i + 8]),
    )


def _state(r: list[Any], i: int, seq: int) -> Event:
    return State(
        seq=seq,
        t=r[i + 1],
        pu=r[i + 2],
        pid=r[i + 3],
        from_=r[i + 4],
        to=r[i + 5],
        cause=r[i + 6],
        msg=r[i + 7],
    )


def _svc(r: list[Any], i: int, seq: int) -> Event:
    return Svc(
        seq=seq, t=r[i + 1], pu=r[i + 2], pid=r[i + 3], svc=r[i + 4], args=r[i + 5], status=r[i + 6]
    )


def _wait(r: list[Any], i: int, seq: int) -> Event:
    return Svc(seq=seq, t=r[i + 1], pu=r[i + 2], pid=r[i + 3], svc="wait", args={}, status=OK)


def _compute(r: list[Any], i: int, seq: int) -> Event:
    return Svc(
        seq=seq,
        t=r[i + 1],
        pu=r[i + 2],
        pid=r[i + 3],
        svc="compute",
        args={"us": r[i + 4]},
        status=r[i + 5],
    )


def _send(r: list[Any], i: int, seq: int) -> Event:
    return Svc(
        seq=seq,
        t=r[i + 1],
        pu=r[i + 2],
        pid=r[i + 3],
        svc="send",
        args={"dst": r[i + 4], "len": r[i + 5], "key": r[i + 6]},
        status=r[i + 7],
    )


def _send_to(r: list[Any], i: int, seq: int) -> Event:
    return Svc(
        seq=seq,
        t=r[i + 1],
        pu=r[i + 2],
        pid=r[i + 3],
        svc="send",
        args={"dst": [r[i + 4], r[i + 5]], "len": r[i + 6], "key": r[i + 7]},
        status=r[i + 8],
    )


def _alarm(r: list[Any], i: int, seq: int) -> Event:
    return Svc(
        seq=seq,
        t=r[i + 1],
        pu=r[i + 2],
        pid=r[i + 3],
        svc="alarm",
        args={"us": r[i + 4], "len": r[i + 5]},
        status=r[i + 6],
    )


def _buf_alloc(r: list[Any], i: int, seq: int) -> Event:
    return BufAlloc(seq=seq, t=r[i + 1], pu=r[i + 2], buf=r[i + 3], size=r[i + 4], msg=r[i + 5])


def _buf_free(r: list[Any], i: int, seq: int) -> Event:
    return BufFree(seq=seq, t=r[i + 1], pu=r[i + 2], buf=r[i + 3])


def _msg_send(r: list[Any], i: int, seq: int) -> Event:
    pu = r[i + 2]
    data: bytes = r[i + 7]
    return MsgSend(
        seq=seq,
        t=r[i + 1],
        pu=pu,
        msg=r[i + 3],
        src_pu=pu,
        src_pid=r[i + 4],
        dst_pu=r[i + 5],
        dst_pid=r[i + 6],
        len=len(data),
        key=data[0] if data else None,
        data=data.hex(),
        buf=r[i + 8],
    )


def _msg_deliver(r: list[Any], i: int, seq: int) -> Event:
    return MsgDeliver(seq=seq, t=r[i + 1], pu=r[i + 2], msg=r[i + 3], pid=r[i + 4], buf=r[i + 5])


def _msg_receive(r: list[Any], i: int, seq: int) -> Event:
    return MsgReceive(seq=seq, t=r[i + 1], pu=r[i + 2], msg=r[i + 3], pid=r[i + 4])


def _link_tx(r: list[Any], i: int, seq: int) -> Event:
    return LinkTx(seq=seq, t=r[i + 1], pu=r[i + 2], msg=r[i + 3], link=r[i + 4], to_pu=r[i + 5])


def _link_rx(r: list[Any], i: int, seq: int) -> Event:
    return LinkRx(seq=seq, t=r[i + 1], pu=r[i + 2], msg=r[i + 3], link=r[i + 4], from_pu=r[i + 5])


def _fault(r: list[Any], i: int, seq: int) -> Event:
    return Fault(seq=seq, t=r[i + 1], pu=r[i + 2], pid=r[i + 3], error=r[i + 4])


def _run_end(r: list[Any], i: int, seq: int) -> Event:
    return RunEnd(seq=seq, t=r[i + 1], pu=r[i + 2], reason=r[i + 3], t_end=r[i + 4])


#: The builder of each record code: ``BUILD[code](records, i, seq)`` is an event.
BUILD: Final[tuple[_Build, ...]] = (
    _proc,
    _state,
    _svc,
    _wait,
    _compute,
    _send,
    _buf_alloc,
    _buf_free,
    _msg_send,
    _msg_deliver,
    _msg_receive,
    _link_tx,
    _link_rx,
    _fault,
    _run_end,
    _send_to,
    _alarm,
)


def iter_events(seq: int, records: list[Any]) -> Iterator[Event]:
    """The events of one batch, as Structs; ``seq`` is the first record's."""
    build, width = BUILD, WIDTH
    i, end = 0, len(records)
    while i < end:
        code = records[i]
        yield build[code](records, i, seq)
        seq += 1
        i += width[code]


def events(seq: int, records: list[Any]) -> list[Event]:
    """The events of one batch, as a list of Structs."""
    out: list[Event] = []
    add = out.append
    build, width = BUILD, WIDTH
    i, end = 0, len(records)
    while i < end:
        code = records[i]
        add(build[code](records, i, seq))
        seq += 1
        i += width[code]
    return out


def count(records: list[Any]) -> int:
    """How many records a batch holds."""
    width = WIDTH
    n = i = 0
    end = len(records)
    while i < end:
        i += width[records[i]]
        n += 1
    return n


def count_code(records: list[Any], code: int) -> int:
    """How many records of a batch have record code ``code``."""
    width = WIDTH
    n = i = 0
    end = len(records)
    while i < end:
        c = records[i]
        if c == code:
            n += 1
        i += width[c]
    return n
