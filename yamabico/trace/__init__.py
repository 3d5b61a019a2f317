"""The trace contract: event types, their JSON Schema, sinks, the MCAP writer and reader."""

from __future__ import annotations

from yamabico.trace.events import (
    FORMAT_VERSION,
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
from yamabico.trace.sink import ListSink, NullSink, Sink

__all__ = [
    "FORMAT_VERSION",
    "BufAlloc",
    "BufFree",
    "Event",
    "Fault",
    "LinkRx",
    "LinkTx",
    "ListSink",
    "MsgDeliver",
    "MsgReceive",
    "MsgSend",
    "NullSink",
    "Proc",
    "RunEnd",
    "Sink",
    "State",
    "Svc",
]
