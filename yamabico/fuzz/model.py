"""A small reference model of the paper's rules for one processing unit.

The model runs the same process programs as the kernel (generators yielding
SVCs) but is written the other way round, as a plain loop over time: at each
step, either the running process finishes what it is paying CPU time for, or
the next timer (an alarm, a job command, a retry after a buffer was freed)
fires, whichever comes first. Nothing else happens. Its rules, from the paper:

* three states: running, active, wait; "if there exists more than one active
  process, the highest priority one is selected to be in running state";
  equal priorities in the order they became active; no time slicing;
* a process goes to wait only by its ``wait`` SVC and "can't wake up by
  itself": a message from another process or from RCS makes it active, and
  preempts the running process at once if its priority is higher;
* message queues are FIFO; a message is 0..255 bytes, "allocated by RCS" from
  the PU's pool when sent and "freed after the message is processed by the
  receiver" (at its next ``wait``); a full pool makes ``send`` fail (ENOBUF)
  and makes RCS's own messages wait, in order, for room;
* every SVC costs CPU time first (the PU's :class:`CostModel`); dispatching
  takes no time, a switch cost is the switched-in process's running time.

:meth:`OnePuModel.run` returns the observations in :class:`Observed`, which
:func:`observe` also computes from a kernel trace, so that the two can be
compared kind by kind.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Generator, Iterable
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Final

from yamabico.fuzz.ops import echo_device, fuzz_program
from yamabico.fuzz.scenario import FuzzScenario
from yamabico.kernel import (
    SVC,
    Alarm,
    Compute,
    Context,
    CostModel,
    Io,
    IoResult,
    Message,
    Send,
    Wait,
)
from yamabico.kernel.device import DeviceCall
from yamabico.kernel.pool import BUF_HEADER_BYTES
from yamabico.trace.events import (
    ACTIVE,
    RUNNING,
    WAIT,
    BufAlloc,
    BufFree,
    Event,
    Fault,
    MsgDeliver,
    MsgReceive,
    MsgSend,
    State,
    Svc,
)

MAX_LEN: Final = 255  # "The length of a message should be from 0 to 255."
_UNSET: Final = object()


@dataclass
class Observed:
    """What a run did, kind by kind, in order: the part the model predicts."""

    states: list[tuple[int, int, str | None, str, str]] = field(default_factory=list)
    svcs: list[tuple[int, int, str, str]] = field(default_factory=list)  # t, pid, svc, status
    sends: list[tuple[int, int, int, int, str]] = field(default_factory=list)  # t msg src dst
    delivers: list[tuple[int, int, int]] = field(default_factory=list)  # t, msg, pid
    receives: list[tuple[int, int, int]] = field(default_factory=list)  # t, msg, pid
    buffers: list[tuple[str, int, int]] = field(default_factory=list)  # alloc/free, t, msg
    faults: list[tuple[int, int]] = field(default_factory=list)  # t, pid


def observe(events: Iterable[Event]) -> Observed:
    """The observations of a kernel trace of one PU."""
    out = Observed()
    buf_msg: dict[int, int] = {}
    for e in events:
        if isinstance(e, State):
            out.states.append((e.t, e.pid, e.from_, e.to, e.cause))
        elif isinstance(e, Svc):
            out.svcs.append((e.t, e.pid, e.svc, e.status))
        elif isinstance(e, MsgSend):
            out.sends.append((e.t, e.msg, e.src_pid, e.dst_pid, e.data))
        elif isinstance(e, MsgDeliver):
            out.delivers.append((e.t, e.msg, e.pid))
        elif isinstance(e, MsgReceive):
            out.receives.append((e.t, e.msg, e.pid))
        elif isinstance(e, BufAlloc):
            buf_msg[e.buf] = e.msg
            out.buffers.append(("alloc", e.t, e.msg))
        elif isinstance(e, BufFree):
            out.buffers.append(("free", e.t, buf_msg.get(e.buf, -1)))
        elif isinstance(e, Fault):
            out.faults.append((e.t, e.pid))
    return out


@dataclass
class ModelProcess:
    """The model's process descriptor."""

    pid: int
    priority: int
    gen: Generator[SVC, Any, None]
    state: str = ACTIVE
    queue: deque[tuple[int, int, bytes]] = field(default_factory=deque)  # msg, sender, data
    held: tuple[int, int] | None = None  # (msg, bytes) of the message being processed
    pending: object = None  # the SVC being paid for
    owed_us: int = 0  # CPU time still to pay for ``pending``
    resume: object = None  # what to send into the program next
    blocked: bool = False  # in wait: takes the queue head when dispatched
    stamp: int = 0  # order of becoming active
    dead: bool = False


class OnePuModel:
    """The reference model of one PU running the processes of a one-PU fuzz scenario."""

    def __init__(self, scenario: FuzzScenario) -> None:
        if len(scenario.pus) != 1 or scenario.links:
            raise ValueError("the reference model covers machines of exactly one PU")
        spec = scenario.pus[0]
        self.pu = spec.name
        self.costs = CostModel(**dict(spec.costs))
        self.devices = set(spec.devices)
        self.capacity = spec.pool_bytes
        self.used = 0
        self.until_us = scenario.until_us
        self.t = 0
        self.order = 0  # insertion order: ties at one instant go to what was scheduled first
        self.stamps = 0
        self.next_msg = 1
        self.timers: list[tuple[int, int, str, tuple[Any, ...]]] = []
        self.backlog: deque[tuple[int, bytes]] = deque()  # RCS messages waiting for room
        self.running: ModelProcess | None = None
        self.busy: tuple[int, int] | None = None  # (end, order) of the running one's payment
        self.obs = Observed()
        self.procs: dict[int, ModelProcess] = {}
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
            self.procs[p.pid] = ModelProcess(p.pid, p.priority, fuzz_program(ctx))
        for job in scenario.jobs:
            self._timer(job.t_us, "rcs", (job.to[1], job.data))

    # -- time ------------------------------------------------------------------------

    def _timer(self, t_us: int, what: str, args: tuple[Any, ...]) -> None:
        self.order += 1
        self.timers.append((t_us, self.order, what, args))
        self.timers.sort(key=lambda x: (x[0], x[1]))

    def run(self) -> Observed:
        """Boot, then run until nothing is left to do (or ``until_us``)."""
        for proc in self.procs.values():
            self._activate(proc, "boot", None)
        self._dispatch()
        while True:
            timer = self.timers[0] if self.timers else None
            busy = self.busy
            if busy is not None and (timer is None or (busy[0], busy[1]) < timer[:2]):
                if busy[0] > self.until_us:
                    break
                self.t = busy[0]
                self.busy = None
                assert self.running is not None
                self._advance(self.running)
            elif timer is not None:
                if timer[0] > self.until_us:
                    break
                self.timers.pop(0)
                self.t = timer[0]
                if timer[2] == "rcs":
                    self._rcs_send(*timer[3])
                else:
                    self._retry()
            else:
                break
            self._dispatch()
        return self.obs

    # -- the dispatcher ---------------------------------------------------------------

    def _top(self) -> ModelProcess | None:
        ready = [p for p in self.procs.values() if p.state == ACTIVE and not p.dead]
        return min(ready, key=lambda p: (-p.priority, p.stamp), default=None)

    def _activate(self, proc: ModelProcess, cause: str, msg: int | None) -> None:
        before = None if cause == "boot" else proc.state
        self.obs.states.append((self.t, proc.pid, before, ACTIVE, cause))
        proc.state = ACTIVE
        self.stamps += 1
        proc.stamp = self.stamps

    def _leave(self, proc: ModelProcess, to: str, cause: str) -> None:
        self.obs.states.append((self.t, proc.pid, RUNNING, to, cause))
        proc.state = to
        self.running = None

    def _dispatch(self) -> None:
        """Run the highest-priority active process; a higher one preempts at once."""
        while True:
            top = self._top()
            if top is None:
                return
            running = self.running
            if running is not None:
                if top.priority <= running.priority:
                    return
                if self.busy is not None:
                    running.owed_us = self.busy[0] - self.t
                    self.busy = None
                self._leave(running, ACTIVE, "preempt")
                self.stamps += 1
                running.stamp = self.stamps
            self.obs.states.append((self.t, top.pid, ACTIVE, RUNNING, "dispatch"))
            top.state = RUNNING
            self.running = top
            if top.blocked:
                top.blocked = False
                top.resume = self._receive(top)
            owed = top.owed_us + self.costs.switch_us
            top.owed_us = 0
            if owed > 0:
                self._pay(owed)
            else:
                self._advance(top)

    def _pay(self, us: int) -> None:
        self.order += 1
        self.busy = (self.t + us, self.order)

    def _advance(self, proc: ModelProcess) -> None:
        """The paid-for SVC takes effect; then the program says what it does next."""
        if proc.pending is not None:
            svc, proc.pending = proc.pending, None
            result = self._perform(proc, svc)
            if result is _UNSET or proc.dead:
                return
            proc.resume = result
            top = self._top()
            if top is not None and top.priority > proc.priority:
                return  # the woken process preempts us before our next SVC
        value, proc.resume = proc.resume, None
        try:
            nxt = proc.gen.send(value)
        except Exception:  # a program's end or crash is its own fault
            self._fault(proc)
            return
        cost = self._cost(nxt)
        if cost is None:
            self._fault(proc)
            return
        proc.pending = nxt
        self._pay(cost)

    def _fault(self, proc: ModelProcess) -> None:
        self.obs.faults.append((self.t, proc.pid))
        proc.dead = True
        proc.pending = None
        if self.running is proc:
            self.running = None
            self.busy = None
        if proc.held is not None:
            self._free(proc.held)
            proc.held = None

    # -- SVCs ---------------------------------------------------------------------------

    def _cost(self, svc: object) -> int | None:
        c = self.costs
        if isinstance(svc, Wait):
            return c.wait_us
        if isinstance(svc, Send):
            return c.send_us + c.send_per_byte_us * min(len(svc.data), MAX_LEN)
        if isinstance(svc, Compute):
            return c.compute_us + max(svc.us, 0)
        if isinstance(svc, Alarm):
            return c.alarm_us
        if isinstance(svc, Io):
            return c.io_us
        return None

    def _svc(self, proc: ModelProcess, name: str, status: str) -> None:
        self.obs.svcs.append((self.t, proc.pid, name, status))

    def _perform(self, proc: ModelProcess, svc: object) -> object:
        if isinstance(svc, Wait):
            self._svc(proc, "wait", "ok")
            if proc.held is not None:
                self._free(proc.held)  # "freed after the message is processed"
                proc.held = None
            if proc.queue:
                return self._receive(proc)
            self._leave(proc, WAIT, "wait")
            proc.blocked = True
            return _UNSET
        if isinstance(svc, Send):
            return self._send(proc, svc)
        if isinstance(svc, Compute):
            status = "ok" if svc.us >= 0 else "EINVAL"
            self._svc(proc, "compute", status)
            return status
        if isinstance(svc, Alarm):
            status = "ok" if svc.us >= 0 and len(svc.data) <= MAX_LEN else "EINVAL"
            self._svc(proc, "alarm", status)
            if status == "ok":
                self._timer(self.t + svc.us, "rcs", (proc.pid, svc.data))
            return status
        assert isinstance(svc, Io)
        if svc.device not in self.devices:
            result = IoResult("ENODEV")
        elif len(svc.data) > MAX_LEN:
            result = IoResult("EINVAL")
        else:
            result = echo_device(DeviceCall(self.t, self.pu, proc.pid, svc.data))
        self._svc(proc, "io", result.status)
        return result

    def _send(self, proc: ModelProcess, svc: Send) -> str:
        dst = svc.dst
        pu, pid = (self.pu, dst) if isinstance(dst, int) else dst
        if len(svc.data) > MAX_LEN:
            status = "EINVAL"
        elif pu != self.pu or pid not in self.procs:
            status = "ENOPROC"
        elif pid == proc.pid:
            status = "ESELF"  # "can't wake up by itself"
        elif not self._fits(len(svc.data)):
            status = "ENOBUF"
        else:
            status = "ok"
        self._svc(proc, "send", status)
        if status == "ok":
            self._message(proc.pid, self.procs[pid], svc.data)
        return status

    # -- messages and buffers -------------------------------------------------------------

    def _fits(self, size: int) -> bool:
        return self.used + size + BUF_HEADER_BYTES <= self.capacity

    def _message(self, src: int, dst: ModelProcess, data: bytes) -> None:
        msg = self.next_msg
        self.next_msg += 1
        self.used += len(data) + BUF_HEADER_BYTES
        self.obs.buffers.append(("alloc", self.t, msg))
        self.obs.sends.append((self.t, msg, src, dst.pid, data.hex()))
        dst.queue.append((msg, src, data))
        self.obs.delivers.append((self.t, msg, dst.pid))
        if dst.state == WAIT and not dst.dead:
            self._activate(dst, "message", msg)

    def _receive(self, proc: ModelProcess) -> Message:
        msg, src, data = proc.queue.popleft()
        proc.held = (msg, len(data))
        self.obs.receives.append((self.t, msg, proc.pid))
        return Message(sender=(self.pu, src), data=data, msg=msg)

    def _free(self, held: tuple[int, int]) -> None:
        msg, size = held
        self.used -= size + BUF_HEADER_BYTES
        self.obs.buffers.append(("free", self.t, msg))
        if self.backlog:
            self._timer(self.t, "retry", ())

    def _rcs_send(self, pid: int, data: bytes) -> None:
        if self.backlog or not self._fits(len(data)):
            self.backlog.append((pid, data))  # RCS messages keep their order
            return
        self._message(0, self.procs[pid], data)

    def _retry(self) -> None:
        while self.backlog and self._fits(len(self.backlog[0][1])):
            pid, data = self.backlog.popleft()
            self._message(0, self.procs[pid], data)

    # -- the end state ------------------------------------------------------------------------

    def final_state(self) -> dict[int, tuple[str, bool, tuple[int, ...], int | None]]:
        """Per pid: (state, faulted, queued message ids, message being processed)."""
        return {
            pid: (p.state, p.dead, tuple(m for m, _, _ in p.queue), p.held[0] if p.held else None)
            for pid, p in sorted(self.procs.items())
        }
