"""A reference model of the whole machine: several PUs, links, pools, alarms, the backlog.

It runs the same process programs as the kernel (generators yielding SVCs) on a
plain loop over one list of timed actions ordered by ``(t, order)``, where
``order`` counts the actions in the order they were scheduled (the rule of
docs/kernel.md: "one event heap ordered by (t_us, n), where n is an insertion
counter"). The rules it follows are the docs' (docs/kernel.md), one by one:

* per PU: three states; the highest priority active process runs, equal
  priorities in the order they became active, a preempted one re-queued behind
  its equals; no time slicing; every SVC pays its CPU cost first, preemptibly;
  a switch cost is running time of the process switched in;
* per PU, a pool of ``pool_bytes``; a buffer takes its message plus a 4-byte
  descriptor; a send that does not fit fails (ENOBUF); RCS's own messages
  (alarms, job commands) wait in the PU's backlog, in order;
* links: each direction a FIFO with one message on the wire, taking
  ``per_msg_us + per_byte_us * len``; the message keeps its source buffer until
  it lands; a message that finds its destination pool full stays at the head of
  the line (holding the wire) until a buffer is freed there; after a free the
  held lines land first (in the order they arrived), then the backlog;
* register A: a message's sender is ``(pu, pid)``, RCS being pid 0 of the
  destination PU;
* occupancy: a process's running time runs from its dispatch to the moment it
  leaves the processor (the switch cost included), and to the end of the run
  for the one still running (:meth:`MachineModel.occupancy`).

Observations are kept per PU (:class:`~yamabico.fuzz.observed.PuObserved`):
events of one PU at one instant come in one order, whatever the order of PUs;
:func:`~yamabico.fuzz.observed.first_difference` names the first event where the
kernel and the model disagree.
"""

from __future__ import annotations

import heapq
from collections import deque
from collections.abc import Generator
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Final

from yamabico.fuzz.observed import (
    PuObserved,
    first_difference,
    observe_machine,
    occupancy_difference,
)
from yamabico.fuzz.ops import echo_device, fuzz_program
from yamabico.fuzz.scenario import FuzzScenario
from yamabico.kernel import SVC, Alarm, Compute, Context, CostModel, Io, IoResult, Message, Send
from yamabico.kernel import Wait as WaitSvc
from yamabico.kernel.device import DeviceCall
from yamabico.trace.events import ACTIVE, RUNNING, WAIT

MAX_LEN: Final = 255  # "The length of a message should be from 0 to 255."
DESCRIPTOR: Final = 4  # [bytes] a buffer's descriptor (docs/kernel.md)
_BLOCKED: Final = object()

Addr = tuple[str, int]


@dataclass
class _Proc:
    pu: str
    pid: int
    priority: int
    gen: Generator[SVC, Any, None]
    state: str = ACTIVE
    queue: deque[tuple[int, Addr, bytes]] = field(default_factory=deque)
    held: tuple[int, int] | None = None  # (msg, footprint) of the message being processed
    pending: object = None
    resume: object = None
    busy_end: int | None = None
    token: int = 0
    owed_us: int = 0
    receiving: bool = False
    stamp: int = 0
    dead: bool = False
    run_us: int = 0  # running time so far [us] (occupancy)
    since: int = 0  # when it was last dispatched [us]


@dataclass
class _Flight:
    msg: int
    src: Addr
    dst: Addr
    data: bytes
    src_size: int


@dataclass
class _Line:
    """One direction of a link."""

    src: str
    dst: str
    per_msg_us: int
    per_byte_us: int
    queue: deque[_Flight] = field(default_factory=deque)
    wire: _Flight | None = None


@dataclass
class _Pu:
    name: str
    costs: CostModel
    capacity: int
    devices: frozenset[str]
    used: int = 0
    active: int = 0  # processes in the active state (a shortcut: none is the common case)
    running: _Proc | None = None
    procs: dict[int, _Proc] = field(default_factory=dict)
    lines: dict[str, _Line] = field(default_factory=dict)  # destination PU -> direction
    blocked: list[_Line] = field(default_factory=list)  # lines holding a message for it
    backlog: deque[tuple[int, bytes]] = field(default_factory=deque)  # RCS messages
    obs: PuObserved = field(default_factory=PuObserved)  # what it did (MachineModel.obs)

    def fits(self, n: int) -> bool:
        return self.used + n + DESCRIPTOR <= self.capacity


__all__ = [
    "MachineModel",
    "PuObserved",
    "first_difference",
    "observe_machine",
    "occupancy_difference",
]


class MachineModel:
    """The reference model of a whole fuzz scenario."""

    def __init__(self, scenario: FuzzScenario) -> None:
        self.obs: dict[str, PuObserved] = {}
        self.pus: dict[str, _Pu] = {}
        for spec in scenario.pus:
            self.pus[spec.name] = _Pu(
                spec.name, CostModel(**dict(spec.costs)), spec.pool_bytes, frozenset(spec.devices)
            )
            self.obs[spec.name] = self.pus[spec.name].obs
        for lk in scenario.links:
            for a, b in ((lk.a, lk.b), (lk.b, lk.a)):
                self.pus[a].lines[b] = _Line(a, b, lk.per_msg_us, lk.per_byte_us)
        for p in scenario.processes:
            ctx = Context(
                pu=p.pu,
                pid=p.pid,
                name=p.name,
                priority=p.priority,
                children=p.children,
                servers=p.servers,
                params=MappingProxyType({"ops": p.ops}),
            )
            self.pus[p.pu].procs[p.pid] = _Proc(p.pu, p.pid, p.priority, fuzz_program(ctx))
        self.until_us = scenario.until_us
        self.t = 0
        self.order = 0
        self.stamps = 0
        self.next_msg = 1
        self.heap: list[tuple[int, int, str, tuple[Any, ...]]] = []
        self.dirty: list[_Pu] = []
        for job in scenario.jobs:
            self._at(job.t_us, "rcs", (job.to, job.data))

    # -- the loop ------------------------------------------------------------------------

    def _at(self, t_us: int, what: str, args: tuple[Any, ...]) -> None:
        self.order += 1
        heapq.heappush(self.heap, (t_us, self.order, what, args))

    def run(self, max_actions: int = 1_000_000) -> dict[str, PuObserved]:
        """Boot, then run until nothing is left to do or ``until_us``."""
        for pu in self.pus.values():
            for proc in pu.procs.values():
                self._activate(pu, proc, "boot", None)
        self._settle()
        for _ in range(max_actions):
            if not self.heap:
                break
            if self.heap[0][0] > self.until_us:
                self.t = self.until_us  # the run ends at its duration
                break
            t, _, what, args = heapq.heappop(self.heap)
            self.t = t
            if what == "busy":
                proc, token = args
                if token == proc.token and not proc.dead:
                    proc.busy_end = None
                    self._advance(self.pus[proc.pu], proc)
            elif what == "rcs":
                self._rcs_send(*args)
            elif what == "arrive":
                self._arrive(*args)
            else:
                self._retry(*args)
            self._settle()
        return self.obs

    def occupancy(self) -> dict[str, int]:
        """After :meth:`run`: running time [us] per process (``pu/pid``) and per PU."""
        out: dict[str, int] = {}
        for pu in self.pus.values():
            total = 0
            for pid, p in pu.procs.items():
                us = p.run_us + (self.t - p.since if pu.running is p else 0)
                out[f"{pu.name}/{pid}"] = us
                total += us
            out[pu.name] = total
        return out

    # -- the dispatcher --------------------------------------------------------------------

    def _state(self, pu: _Pu, proc: _Proc, frm: str | None, to: str, cause: str) -> None:
        pu.obs.states.append((self.t, proc.pid, frm, to, cause))

    def _activate(self, pu: _Pu, proc: _Proc, cause: str, msg: int | None) -> None:
        self._state(pu, proc, None if cause == "boot" else proc.state, ACTIVE, cause)
        proc.state = ACTIVE
        pu.active += 1
        self.stamps += 1
        proc.stamp = self.stamps
        self.dirty.append(pu)

    def _leave(self, pu: _Pu, proc: _Proc, to: str, cause: str) -> None:
        self._state(pu, proc, RUNNING, to, cause)
        proc.run_us += self.t - proc.since
        pu.running = None
        proc.state = to
        if to == ACTIVE:
            pu.active += 1
        self.dirty.append(pu)

    def _top(self, pu: _Pu) -> _Proc | None:
        """The highest priority active process, the first to become active among equals."""
        if not pu.active:
            return None
        top = None
        for p in pu.procs.values():
            if p.state != ACTIVE or p.dead:
                continue
            if top is None or (p.priority, -p.stamp) > (top.priority, -top.stamp):
                top = p
        return top

    def _settle(self) -> None:
        while self.dirty:
            pu = self.dirty.pop(0)
            while True:
                top = self._top(pu)
                if top is None:
                    break
                run = pu.running
                if run is not None:
                    if top.priority <= run.priority:
                        break
                    if run.busy_end is not None:  # preempted while paying: owes the rest
                        run.owed_us = run.busy_end - self.t
                        run.busy_end = None
                        run.token += 1
                    self._leave(pu, run, ACTIVE, "preempt")
                    self.stamps += 1
                    run.stamp = self.stamps
                self._dispatch(pu, top)

    def _dispatch(self, pu: _Pu, proc: _Proc) -> None:
        self._state(pu, proc, ACTIVE, RUNNING, "dispatch")
        proc.state = RUNNING
        pu.active -= 1
        pu.running = proc
        proc.since = self.t
        if proc.receiving:
            proc.receiving = False
            proc.resume = self._receive(pu, proc)
        owed = proc.owed_us + pu.costs.switch_us
        proc.owed_us = 0
        if owed > 0:
            self._pay(proc, owed)
        else:
            self._advance(pu, proc)

    def _pay(self, proc: _Proc, us: int) -> None:
        proc.busy_end = self.t + us
        self._at(self.t + us, "busy", (proc, proc.token))

    def _advance(self, pu: _Pu, proc: _Proc) -> None:
        if proc.pending is not None:
            svc, proc.pending = proc.pending, None
            result = self._perform(pu, proc, svc)
            if result is _BLOCKED or proc.dead:
                return
            top = self._top(pu)
            if top is not None and top.priority > proc.priority:
                proc.resume = result
                return  # the process it woke preempts it before its next SVC
            value = result
        else:
            value, proc.resume = proc.resume, None
        try:
            nxt = proc.gen.send(value)
        except Exception:  # a program's end or crash is its own fault
            self._fault(pu, proc)
            return
        cost = self._cost(pu.costs, nxt)
        if cost is None:
            self._fault(pu, proc)
            return
        proc.pending = nxt
        self._pay(proc, cost)

    def _fault(self, pu: _Pu, proc: _Proc) -> None:
        pu.obs.faults.append((self.t, proc.pid))
        proc.dead = True
        proc.pending = None
        if pu.running is proc:
            proc.run_us += self.t - proc.since
            pu.running = None
        if proc.held is not None:
            self._free(pu, proc.held)
            proc.held = None
        self.dirty.append(pu)

    # -- SVCs --------------------------------------------------------------------------------

    @staticmethod
    def _cost(c: CostModel, svc: object) -> int | None:
        # By exact type, as the kernel dispatches an SVC (docs/kernel.md).
        if type(svc) is WaitSvc:
            return c.wait_us
        if type(svc) is Send:
            return c.send_us + c.send_per_byte_us * min(len(svc.data), MAX_LEN)
        if type(svc) is Compute:
            return c.compute_us + max(svc.us, 0)
        if type(svc) is Alarm:
            return c.alarm_us
        if type(svc) is Io:
            return c.io_us
        return None

    def _svc(self, pu: _Pu, proc: _Proc, name: str, status: str) -> None:
        pu.obs.svcs.append((self.t, proc.pid, name, status))

    def _perform(self, pu: _Pu, proc: _Proc, svc: object) -> object:
        if type(svc) is WaitSvc:
            self._svc(pu, proc, "wait", "ok")
            if proc.held is not None:
                self._free(pu, proc.held)  # "freed after the message is processed"
                proc.held = None
            if proc.queue:
                return self._receive(pu, proc)
            self._leave(pu, proc, WAIT, "wait")
            proc.receiving = True
            return _BLOCKED
        if type(svc) is Send:
            return self._send(pu, proc, svc)
        if type(svc) is Compute:
            status = "ok" if svc.us >= 0 else "EINVAL"
            self._svc(pu, proc, "compute", status)
            return status
        if type(svc) is Alarm:
            status = "ok" if svc.us >= 0 and len(svc.data) <= MAX_LEN else "EINVAL"
            self._svc(pu, proc, "alarm", status)
            if status == "ok":
                self._at(self.t + svc.us, "rcs", ((pu.name, proc.pid), svc.data))
            return status
        assert isinstance(svc, Io)
        if svc.device not in pu.devices:
            result = IoResult("ENODEV")
        elif len(svc.data) > MAX_LEN:
            result = IoResult("EINVAL")
        else:
            result = echo_device(DeviceCall(self.t, pu.name, proc.pid, svc.data))
        self._svc(pu, proc, "io", result.status)
        return result

    def _send(self, pu: _Pu, proc: _Proc, svc: Send) -> str:
        dst = svc.dst
        to_pu, pid = (pu.name, dst) if isinstance(dst, int) else dst
        target = self.pus.get(to_pu)
        if len(svc.data) > MAX_LEN:
            status = "EINVAL"
        elif target is None or pid not in target.procs:
            status = "ENOPROC"
        elif target is not pu and to_pu not in pu.lines:
            status = "ENOLINK"
        elif target is pu and pid == proc.pid:
            status = "ESELF"  # "can't wake up by itself"
        elif not pu.fits(len(svc.data)):
            status = "ENOBUF"  # the sender's pool: the message waits in it for its link
        else:
            status = "ok"
        self._svc(pu, proc, "send", status)
        if status != "ok":
            return status
        assert target is not None
        data = bytes(svc.data)
        msg = self._new_message(pu, (pu.name, proc.pid), (to_pu, pid), data)
        if target is pu:
            self._deliver(pu, pu.procs[pid], msg, (pu.name, proc.pid), data)
        else:
            line = pu.lines[to_pu]
            line.queue.append(_Flight(msg, (pu.name, proc.pid), (to_pu, pid), data, len(data)))
            if line.wire is None:
                self._start(line)
        return status

    # -- messages, buffers, links --------------------------------------------------------------

    def _new_message(self, pu: _Pu, src: Addr, dst: Addr, data: bytes) -> int:
        msg = self.next_msg
        self.next_msg += 1
        self._alloc(pu, msg, len(data))
        pu.obs.sends.append((self.t, msg, src[1], dst[0], dst[1], data.hex()))
        return msg

    def _alloc(self, pu: _Pu, msg: int, n: int) -> None:
        pu.used += n + DESCRIPTOR
        pu.obs.buffers.append(("alloc", self.t, msg))

    def _free(self, pu: _Pu, held: tuple[int, int]) -> None:
        msg, n = held
        pu.used -= n + DESCRIPTOR
        pu.obs.buffers.append(("free", self.t, msg))
        if pu.backlog or pu.blocked:
            self._at(self.t, "retry", (pu,))

    def _deliver(self, pu: _Pu, proc: _Proc, msg: int, src: Addr, data: bytes) -> None:
        proc.queue.append((msg, src, data))
        pu.obs.delivers.append((self.t, msg, proc.pid))
        if proc.state == WAIT and not proc.dead:
            self._activate(pu, proc, "message", msg)

    def _receive(self, pu: _Pu, proc: _Proc) -> Message:
        msg, src, data = proc.queue.popleft()
        proc.held = (msg, len(data))
        pu.obs.receives.append((self.t, msg, proc.pid))
        return Message(sender=src, data=data, msg=msg)  # register A

    def _start(self, line: _Line) -> None:
        f = line.queue.popleft()
        line.wire = f
        self.obs[line.src].links.append(("tx", self.t, f.msg, line.dst))
        latency = line.per_msg_us + line.per_byte_us * len(f.data)
        self._at(self.t + latency, "arrive", (line,))

    def _arrive(self, line: _Line) -> None:
        dst = self.pus[line.dst]
        f = line.wire
        assert f is not None
        if not dst.fits(len(f.data)):
            dst.blocked.append(line)  # held at the head of its line, holding the wire
            return
        self._land(line, dst, f)

    def _land(self, line: _Line, dst: _Pu, f: _Flight) -> None:
        self._alloc(dst, f.msg, len(f.data))
        dst.obs.links.append(("rx", self.t, f.msg, line.src))
        self._free(self.pus[line.src], (f.msg, f.src_size))
        self._deliver(dst, dst.procs[f.dst[1]], f.msg, f.src, f.data)
        line.wire = None
        if line.queue:
            self._start(line)

    def _rcs_send(self, to: Addr, data: bytes) -> None:
        pu = self.pus[to[0]]
        if pu.backlog or not pu.fits(len(data)):
            pu.backlog.append((to[1], data))  # RCS messages keep their order
            return
        self._rcs_message(pu, to[1], data)

    def _rcs_message(self, pu: _Pu, pid: int, data: bytes) -> None:
        msg = self._new_message(pu, (pu.name, 0), (pu.name, pid), data)
        self._deliver(pu, pu.procs[pid], msg, (pu.name, 0), data)

    def _retry(self, pu: _Pu) -> None:
        while pu.blocked:
            line = pu.blocked[0]
            f = line.wire
            assert f is not None
            if not pu.fits(len(f.data)):
                break
            pu.blocked.pop(0)
            self._land(line, pu, f)
        while pu.backlog and pu.fits(len(pu.backlog[0][1])):
            pid, data = pu.backlog.popleft()
            self._rcs_message(pu, pid, data)
