"""A tiny reference model of RCS that writes valid traces, for the verifier's tests.

It is *not* the kernel: it is a second, independent reading of the trace
contract, small enough to trust, so that verifier tests do not depend on the
kernel (which the verifier must be able to catch out). Each operation checks
its own preconditions and emits the events the contract prescribes, in order.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import msgspec

from yamabico.trace.events import (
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

Address = tuple[str, int]


@dataclass
class _P:
    pu: str
    pid: int
    name: str
    priority: int
    children: list[Address]
    servers: list[Address]
    state: str | None = None
    act: int = 0
    queue: deque[tuple[int, Address, int]] = field(default_factory=deque)
    current_buf: int | None = None
    receiving: bool = False
    faulted: bool = False
    known: set[Address] = field(default_factory=set)


@dataclass
class _Flight:
    msg: int
    src: Address
    dst: Address
    size: int
    src_buf: int


class TraceBuilder:
    """Build a valid trace operation by operation; ``events`` is the result."""

    def __init__(self) -> None:
        self.events: list[Event] = []
        self.t = 0
        self.procs: dict[Address, _P] = {}
        self.pus: list[str] = []
        self.running: dict[str, _P | None] = {}
        self.links: set[frozenset[str]] = set()
        self.wire: dict[tuple[str, str], _Flight | None] = {}
        self.fifo: dict[tuple[str, str], deque[_Flight]] = {}
        self._act = 0
        self._msg = 0
        self._buf = 0
        self.booted = False

    # -- configuration ------------------------------------------------------------

    def proc(
        self,
        pu: str,
        pid: int,
        name: str,
        priority: int,
        children: Iterable[Address] = (),
        servers: Iterable[Address] = (),
    ) -> TraceBuilder:
        """Declare a process (before boot)."""
        assert not self.booted
        if pu not in self.pus:
            self.pus.append(pu)
            self.running[pu] = None
        p = _P(pu, pid, name, priority, list(children), list(servers))
        p.known = set(p.children) | set(p.servers)
        self.procs[(pu, pid)] = p
        return self

    def link(self, a: str, b: str) -> TraceBuilder:
        """Join two PUs."""
        self.links.add(frozenset((a, b)))
        for d in ((a, b), (b, a)):
            self.wire[d] = None
            self.fifo[d] = deque()
        return self

    def boot(self) -> TraceBuilder:
        """Power on: proc events, every process active, then dispatch by priority."""
        for p in self.procs.values():
            self._emit(
                Proc,
                p.pu,
                pid=p.pid,
                name=p.name,
                priority=p.priority,
                program=p.name.lower(),
                children=list(p.children),
                servers=list(p.servers),
            )
        for p in self.procs.values():
            self._activate(p, "boot", None)
        self.booted = True
        for pu in self.pus:
            self._settle(pu)
        return self

    # -- time and process actions -------------------------------------------------

    def advance(self, us: int) -> TraceBuilder:
        """Let virtual time pass."""
        assert us > 0
        self.t += us
        return self

    def runner(self, pu: str) -> _P:
        """The running process of ``pu`` (it must have one)."""
        p = self.running[pu]
        assert p is not None, f"nothing runs on {pu}"
        return p

    def compute(self, pu: str, us: int = 100) -> TraceBuilder:
        """The running process of ``pu`` issues Compute."""
        p = self.runner(pu)
        self._emit(Svc, pu, pid=p.pid, svc="compute", args={"us": us}, status="ok")
        return self

    def alarm(self, pu: str, us: int = 1000) -> TraceBuilder:
        """The running process of ``pu`` sets an alarm (deliver it later with ``rcs``)."""
        p = self.runner(pu)
        self._emit(Svc, pu, pid=p.pid, svc="alarm", args={"us": us, "len": 1}, status="ok")
        return self

    def send(self, pu: str, dst: Address, data: bytes = b"\x00", *, force: bool = False) -> int:
        """The running process of ``pu`` sends ``data`` to ``dst``; returns the message id.

        ``force`` lets a test send where the rules forbid it (to itself, to a stranger).
        """
        p = self.runner(pu)
        if not force:
            assert dst in p.known, f"{p.name} does not know {dst}"
            assert dst != (p.pu, p.pid)
        self._emit(
            Svc,
            pu,
            pid=p.pid,
            svc="send",
            args={"dst": list(dst), "len": len(data), "key": data[0] if data else None},
            status="ok",
        )
        return self._send((pu, p.pid), dst, data)

    def rcs(self, dst: Address, data: bytes = b"\x00") -> int:
        """RCS of ``dst``'s PU sends it ``data`` (an alarm, a job command)."""
        return self._send((dst[0], 0), dst, data)

    def wait(self, pu: str) -> TraceBuilder:
        """The running process of ``pu`` calls Wait."""
        p = self.runner(pu)
        self._emit(Svc, pu, pid=p.pid, svc="wait", args={}, status="ok")
        if p.current_buf is not None:
            self._emit(BufFree, pu, buf=p.current_buf)
            p.current_buf = None
        if p.queue:
            self._receive(p)
        else:
            self._leave_running(p, "wait", "wait")
            p.receiving = True
            self._settle(pu)
        return self

    def fault(self, pu: str) -> TraceBuilder:
        """The running process of ``pu`` raises."""
        p = self.runner(pu)
        self._emit(Fault, pu, pid=p.pid, error="RuntimeError: boom")
        p.faulted = True
        p.state = "faulted"
        self.running[pu] = None
        if p.current_buf is not None:
            self._emit(BufFree, pu, buf=p.current_buf)
            p.current_buf = None
        self._settle(pu)
        return self

    def on_wire(self) -> list[int]:
        """Messages now crossing a link."""
        return [f.msg for f in self.wire.values() if f is not None]

    def arrive(self, msg: int) -> TraceBuilder:
        """Message ``msg``, on the wire, reaches its destination PU."""
        (d, f) = next((d, f) for d, f in self.wire.items() if f is not None and f.msg == msg)
        src_pu, dst_pu = d
        buf = self._new_buf()
        self._emit(BufAlloc, dst_pu, buf=buf, size=f.size, msg=msg)
        self._emit(LinkRx, dst_pu, msg=msg, link=_link(src_pu, dst_pu), from_pu=src_pu)
        self._emit(BufFree, src_pu, buf=f.src_buf)
        self.wire[d] = None
        self._deliver(self.procs[f.dst], msg, f.src, buf)
        if self.fifo[d]:
            self._tx(d, self.fifo[d].popleft())
        self._settle(dst_pu)
        return self

    def end(self, reason: str = "duration") -> list[Event]:
        """Emit run_end; returns the trace."""
        self._emit(RunEnd, self.pus[0] if self.pus else "rcs", reason=reason, t_end=self.t)
        return self.events

    # -- internals -----------------------------------------------------------------

    def _emit(self, cls: type[Any], pu: str, **fields: Any) -> None:
        self.events.append(cls(seq=len(self.events), t=self.t, pu=pu, **fields))

    def _new_buf(self) -> int:
        self._buf += 1
        return self._buf

    def _send(self, src: Address, dst: Address, data: bytes) -> int:
        self._msg += 1
        msg = self._msg
        buf = self._new_buf()
        self._emit(BufAlloc, src[0], buf=buf, size=len(data), msg=msg)
        self._emit(
            MsgSend,
            src[0],
            msg=msg,
            src_pu=src[0],
            src_pid=src[1],
            dst_pu=dst[0],
            dst_pid=dst[1],
            len=len(data),
            key=data[0] if data else None,
            data=data.hex(),
            buf=buf,
        )
        if src[0] == dst[0]:
            self._deliver(self.procs[dst], msg, src, buf)
            self._settle(src[0])
        else:
            assert frozenset((src[0], dst[0])) in self.links
            d = (src[0], dst[0])
            flight = _Flight(msg, src, dst, len(data), buf)
            if self.wire[d] is None:
                self._tx(d, flight)
            else:
                self.fifo[d].append(flight)
        return msg

    def _tx(self, d: tuple[str, str], f: _Flight) -> None:
        self.wire[d] = f
        self._emit(LinkTx, d[0], msg=f.msg, link=_link(*d), to_pu=d[1])

    def _deliver(self, p: _P, msg: int, src: Address, buf: int) -> None:
        p.queue.append((msg, src, buf))
        self._emit(MsgDeliver, p.pu, msg=msg, pid=p.pid, buf=buf)
        if p.state == "wait":
            self._activate(p, "message", msg)

    def _receive(self, p: _P) -> None:
        msg, src, buf = p.queue.popleft()
        p.current_buf = buf
        if src[1] != 0:
            p.known.add(src)
        self._emit(MsgReceive, p.pu, msg=msg, pid=p.pid)

    def _activate(self, p: _P, cause: str, msg: int | None) -> None:
        frm = None if cause == "boot" else p.state
        self._emit(State, p.pu, pid=p.pid, from_=frm, to="active", cause=cause, msg=msg)
        p.state = "active"
        self._act += 1
        p.act = self._act

    def _leave_running(self, p: _P, to: str, cause: str) -> None:
        self._emit(State, p.pu, pid=p.pid, from_="running", to=to, cause=cause, msg=None)
        p.state = to
        self.running[p.pu] = None

    def _settle(self, pu: str) -> None:
        while True:
            ready = [p for p in self.procs.values() if p.pu == pu and p.state == "active"]
            if not ready:
                return
            top = min(ready, key=lambda p: (-p.priority, p.act))
            run = self.running[pu]
            if run is not None:
                if top.priority <= run.priority:
                    return
                self._leave_running(run, "active", "preempt")
                self._act += 1
                run.act = self._act
            self._emit(
                State, pu, pid=top.pid, from_="active", to="running", cause="dispatch", msg=None
            )
            top.state = "running"
            self.running[pu] = top
            if top.receiving:
                top.receiving = False
                self._receive(top)


def _link(a: str, b: str) -> str:
    return "-".join(sorted((a, b)))


# -- editing traces ------------------------------------------------------------------


def renumber(events: Sequence[Event]) -> list[Event]:
    """The same events with ``seq`` 0, 1, 2, ..."""
    return [msgspec.structs.replace(e, seq=i) for i, e in enumerate(events)]


def kind(e: Event) -> str:
    """The event's ``kind`` tag."""
    tag: str = type(e).__struct_config__.tag  # type: ignore[assignment]
    return tag


def find(events: Sequence[Event], k: str, nth: int = 0, **fields: Any) -> int:
    """The index of the ``nth`` event of kind ``k`` whose fields match."""
    hits = [
        i
        for i, e in enumerate(events)
        if kind(e) == k and all(getattr(e, f) == v for f, v in fields.items())
    ]
    assert len(hits) > nth, f"no {k} event #{nth} with {fields}"
    return hits[nth]


def replace(events: Sequence[Event], i: int, **changes: Any) -> list[Event]:
    """A copy with event ``i``'s fields changed."""
    out = list(events)
    out[i] = msgspec.structs.replace(out[i], **changes)
    return out


def delete(events: Sequence[Event], i: int) -> list[Event]:
    """A copy without event ``i``, renumbered."""
    return renumber([e for j, e in enumerate(events) if j != i])


def insert(events: Sequence[Event], i: int, e: Event) -> list[Event]:
    """A copy with ``e`` inserted before index ``i`` (at that event's time), renumbered."""
    out = list(events)
    out.insert(i, e)
    return renumber(out)


def baseline() -> list[Event]:
    """A valid trace: two PUs, a local and a remote exchange, a job and an alarm.

    A/1 P (priority 10) is the parent of A/2 C (priority 20) and of B/1 S (5).
    """
    b = TraceBuilder()
    b.proc("A", 1, "P", 10, children=[("A", 2), ("B", 1)])
    b.proc("A", 2, "C", 20)
    b.proc("B", 1, "S", 5)
    b.link("A", "B").boot()
    # All processes wait at power-on: C first (highest), then P; S on B.
    b.advance(50).wait("A").wait("B").advance(50).wait("A")
    b.advance(1000)
    b.rcs(("A", 1), b"\x00")  # job command: start P
    b.advance(60).compute("A", 200).advance(200)
    b.send("A", ("A", 2), b"\x00\x05")  # P -> C (local): C preempts P and receives
    b.advance(100).send("A", ("A", 1), b"\x01")  # C answers its parent (register A)
    b.advance(60).wait("A")  # C waits; P runs again
    b.advance(50).alarm("A", 5000)
    b.advance(80)
    remote = b.send("A", ("B", 1), b"\x02\x10\x20")  # P -> S over the link
    b.advance(60).wait("A")  # P takes C's answer from its queue
    b.advance(60).wait("A")  # P waits
    b.advance(800).arrive(remote)  # S wakes, receives
    b.advance(100)
    answer = b.send("B", ("A", 1), b"\x01")  # S answers (it heard from P)
    b.advance(60).wait("B")
    b.advance(700).arrive(answer)  # P wakes, receives
    b.advance(60).wait("A")
    b.advance(3000)
    b.rcs(("A", 1), b"\x07")  # the alarm
    b.advance(60).wait("A")
    b.advance(1000)
    return b.end()


def rounds(n: int) -> list[Event]:
    """A longer valid trace: ``n`` rounds of a job to P, P -> S over the link, S's answer."""
    b = TraceBuilder()
    b.proc("A", 1, "P", 10, children=[("B", 1)]).proc("B", 1, "S", 5).link("A", "B").boot()
    b.advance(50).wait("A").wait("B")
    for i in range(n):
        b.advance(1000).rcs(("A", 1), bytes([i % 256]))
        b.advance(60)
        out = b.send("A", ("B", 1), b"\x00\x01")
        b.advance(60).wait("A").advance(500).arrive(out).advance(100)
        back = b.send("B", ("A", 1), b"\x01")
        b.advance(60).wait("B").advance(500).arrive(back).advance(60).wait("A")
    b.advance(100)
    return b.end()
