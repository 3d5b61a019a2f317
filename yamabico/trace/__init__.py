"""The trace contract: event types, their JSON Schema, sinks, the MCAP writer and reader."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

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
from yamabico.trace.sink import BatchSink, EventSink, ListSink, NullSink, Sink

if TYPE_CHECKING:
    from yamabico.trace.reader import LogReader, MalformedEventError, open_log
    from yamabico.trace.writer import McapWriter, interrupt_guard

# The MCAP reader and writer are imported on first use: the kernel and the
# fuzzer import this package for the event types and never touch a file.
_LAZY = {
    "LogReader": "yamabico.trace.reader",
    "MalformedEventError": "yamabico.trace.reader",
    "open_log": "yamabico.trace.reader",
    "McapWriter": "yamabico.trace.writer",
    "interrupt_guard": "yamabico.trace.writer",
}


def __getattr__(name: str) -> Any:
    """Import the reader or writer when one of their names is first used."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


__all__ = [
    "FORMAT_VERSION",
    "BatchSink",
    "BufAlloc",
    "BufFree",
    "Event",
    "EventSink",
    "Fault",
    "LinkRx",
    "LinkTx",
    "ListSink",
    "LogReader",
    "MalformedEventError",
    "McapWriter",
    "MsgDeliver",
    "MsgReceive",
    "MsgSend",
    "NullSink",
    "Proc",
    "RunEnd",
    "Sink",
    "State",
    "Svc",
    "interrupt_guard",
    "open_log",
]
