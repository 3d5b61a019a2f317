"""Small builders and trace views shared by the kernel tests."""

from __future__ import annotations

from collections.abc import Generator, Iterable
from typing import Any

from yamabico.kernel import SVC, Context, Machine, Send, Wait
from yamabico.trace import ListSink
from yamabico.trace.events import Event, State, Svc


def machine(*pus: str, seed: int = 0, **pu_kw: Any) -> tuple[Machine, ListSink]:
    """A machine with the given PUs, recording into a list."""
    sink = ListSink()
    m = Machine(seed=seed, sink=sink)
    for name in pus:
        m.add_pu(name, **pu_kw)
    return m, sink


def idle(ctx: Context) -> Generator[SVC, Any, None]:
    """A process that only ever waits."""
    while True:
        yield Wait()


def echo(ctx: Context) -> Generator[SVC, Any, None]:
    """Answer every message with its own bytes (key first)."""
    while True:
        msg = yield Wait()
        yield Send(msg.sender, msg.data)


def states(events: Iterable[Event], pu: str | None = None) -> list[tuple[int, int, str, str]]:
    """``(t, pid, to, cause)`` of every state event (of one PU)."""
    return [
        (e.t, e.pid, e.to, e.cause)
        for e in events
        if isinstance(e, State) and (pu is None or e.pu == pu)
    ]


def dispatches(events: Iterable[Event], pu: str) -> list[int]:
    """The pids dispatched on ``pu``, in order."""
    return [e.pid for e in events if isinstance(e, State) and e.pu == pu and e.cause == "dispatch"]


def statuses(events: Iterable[Event], svc: str | None = None) -> list[tuple[int, str, str]]:
    """``(pid, svc, status)`` of every svc event (of one kind)."""
    return [
        (e.pid, e.svc, e.status)
        for e in events
        if isinstance(e, Svc) and (svc is None or e.svc == svc)
    ]


def kinds(events: Iterable[Event]) -> list[str]:
    """The kind of every event, in order."""
    return [str(type(e).__struct_config__.tag) for e in events]
