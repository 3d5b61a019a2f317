"""The machine: processing units, links and one virtual clock.

Discussion: the whole simulation is one heap of ``(t_us, n, action, args)``; ``n``
is an insertion counter owned by the machine, so ties are broken by insertion
order and every run is a pure function of its configuration and seed (as in
SimPy's core). After each action the machine *settles*: every PU whose ready set
or running process may have changed is re-dispatched. Dispatching takes no
virtual time; a context-switch cost is running time of the process switched in.

A process's life is a loop: step its generator, which yields an SVC; pay the
SVC's CPU cost (preemptible, it is running time); let the SVC take effect (the
``svc`` event is emitted then) and send its result back into the generator.
``Wait`` with an empty queue moves the process to the wait state instead; the
message that wakes it is taken from the queue when it is next dispatched.
"""

from __future__ import annotations

import contextlib
import heapq
import itertools
import random
from collections.abc import Callable, Iterable, Mapping
from types import MappingProxyType
from typing import Any

from yamabico.errors import MachineError
from yamabico.kernel import calls, transport
from yamabico.kernel.choice import Chooser, choice_loop
from yamabico.kernel.costs import CostModel
from yamabico.kernel.device import DeviceHandler
from yamabico.kernel.link import Direction, link_name
from yamabico.kernel.process import Context, Process, Program
from yamabico.kernel.pu import ProcessingUnit
from yamabico.trace.events import (
    ACTIVE,
    RUNNING,
    Address,
    Fault,
    Proc,
    RunEnd,
    State,
)
from yamabico.trace.sink import NullSink, Sink

Action = Callable[..., None]


class Machine:
    """A deterministic model of RCS on several processing units.

    Args:
        seed: seeds ``rng``, the only randomness of a run (devices, noise).
        sink: receives every event in ``seq`` order; dropped when None.
    """

    def __init__(self, seed: int = 0, sink: Sink | None = None) -> None:
        self.seed = seed
        self.rng = random.Random(seed)
        self.sink: Sink = sink if sink is not None else NullSink()
        self.now_us = 0
        self.pus: dict[str, ProcessingUnit] = {}
        self.links: list[tuple[str, Direction, Direction]] = []
        self._heap: list[tuple[int, int, Action, tuple[Any, ...]]] = []
        self._n = 0  # insertion counter: the tie-breaker of the heap
        self._seqs = itertools.count()  # seq numbers: 0, 1, 2, ...
        self._take = self._seqs.__next__
        self._act = 0  # the next activation stamp (order of becoming active)
        self._next_msg = 1
        self._next_buf = 1
        self._dirty: list[ProcessingUnit] = []
        self._children: dict[Address, tuple[Address, ...]] = {}
        self._booted = False
        self._ended: str | None = None
        self._stop_reason: str | None = None
        self.chooser: Chooser | None = None  # asked at each choice point (kernel/choice.py)

    # -- configuration (before boot) ---------------------------------------------------

    def add_pu(self, name: str, *, pool_bytes: int = 2048, costs: CostModel | None = None) -> None:
        """Add a processing unit with a buffer pool of ``pool_bytes``."""
        self._before_boot("add a processing unit")
        if not name or name in self.pus:
            raise MachineError(f"processing unit {name!r} is empty or already exists")
        if pool_bytes < 0:
            raise MachineError(f"pool of PU {name!r} must be >= 0 bytes, not {pool_bytes}")
        self.pus[name] = ProcessingUnit(name, pool_bytes, costs or CostModel())

    def add_link(
        self, pu_a: str, pu_b: str, *, per_msg_us: int = 500, per_byte_us: int = 100
    ) -> str:
        """Join two PUs by a full-duplex serial line; returns the link's name."""
        self._before_boot("add a link")
        a, b = self._pu(pu_a), self._pu(pu_b)
        if a is b or pu_b in a.links:
            raise MachineError(f"cannot link {pu_a!r} to {pu_b!r}: same PU or already linked")
        if per_msg_us < 0 or per_byte_us < 0:
            raise MachineError("link latencies must be >= 0 us")
        name = link_name(pu_a, pu_b)
        ab = Direction(name, pu_a, pu_b, per_msg_us, per_byte_us)
        ba = Direction(name, pu_b, pu_a, per_msg_us, per_byte_us)
        a.links[pu_b] = ab
        b.links[pu_a] = ba
        self.links.append((name, ab, ba))
        return name

    def add_process(
        self,
        pu: str,
        pid: int,
        name: str,
        program: Program,
        *,
        priority: int,
        children: Iterable[Address] = (),
        servers: Iterable[Address] = (),
        params: Mapping[str, Any] | None = None,
    ) -> Context:
        """Declare a process; the process set is fixed before boot.

        "Processes need not be dynamically generated nor killed. Each process is
        considered to be a portion of the robot's intelligence and just exists."
        """
        self._before_boot("add a process")
        unit = self._pu(pu)
        if not isinstance(pid, int) or not 1 <= pid <= 255:
            raise MachineError(f"pid {pid!r} on {pu!r} must be 1..255 (pid 0 is RCS)")
        if pid in unit.procs:
            raise MachineError(f"pid {pid} already exists on {pu!r}")
        if not isinstance(priority, int) or not 0 <= priority <= 255:
            raise MachineError(f"priority of {name!r} must be 0..255, not {priority!r}")
        ctx = Context(
            pu=pu,
            pid=pid,
            name=name,
            priority=priority,
            children=tuple((str(p), int(i)) for p, i in children),
            servers=tuple((str(p), int(i)) for p, i in servers),
            params=MappingProxyType(dict(params or {})),
        )
        proc = Process(ctx, program)
        unit.procs[pid] = proc
        self._children[ctx.address] = ctx.children
        return ctx

    def add_device(self, pu: str, name: str, handler: DeviceHandler) -> None:
        """Attach a device to a PU; its processes reach it with ``Io(name, data)``."""
        self._before_boot("attach a device")
        self._pu(pu).devices[name] = handler

    # -- scheduling from outside: job commands, devices, the world ----------------------

    def job(self, t_us: int, dst: Address, data: bytes) -> None:
        """Schedule a job command: RCS sends ``data`` to ``dst`` at ``t_us``.

        "If a process has to be 'called', we use a 'wake up' job command."
        """
        self._process(dst)
        if len(data) > 255:
            raise MachineError(f"job message to {dst} is {len(data)} bytes; at most 255")
        self.at(t_us, transport.rcs_send, self, dst, bytes(data))

    def post(self, dst: Address, data: bytes, delay_us: int = 0) -> None:
        """RCS sends ``data`` to ``dst`` after ``delay_us`` (a device's interrupt)."""
        self._process(dst)
        if len(data) > 255:  # a device bug: never cut a message silently
            raise MachineError(f"device message to {dst} is {len(data)} bytes; at most 255")
        self.at(self.now_us + delay_us, transport.rcs_send, self, dst, bytes(data))

    def call_at(self, t_us: int, fn: Callable[[], None]) -> None:
        """Call ``fn()`` at virtual time ``t_us`` (world updates of the simulator)."""
        self.at(t_us, fn)

    def stop(self, reason: str) -> None:
        """End the run after the current action, with ``run_end`` reason ``reason``."""
        self._stop_reason = reason

    def at(self, t_us: int, action: Action, *args: Any) -> None:
        """Schedule ``action(*args)`` at ``t_us`` (kernel-internal and for the world)."""
        if t_us < self.now_us:
            raise MachineError(f"cannot schedule at {t_us} us, before now ({self.now_us} us)")
        self._n += 1
        heapq.heappush(self._heap, (t_us, self._n, action, args))

    # -- running -------------------------------------------------------------------------

    def run(self, until_us: int, *, max_events: int | None = None) -> str:
        """Run until ``until_us`` (or a stop); emit ``run_end`` and return its reason."""
        if self._ended is not None:
            raise MachineError("this machine has already run; build a new one")
        if not self._booted:
            self._boot()
        if self.chooser is not None:
            reason = choice_loop(self, until_us, max_events, self.chooser)
            self._finish(reason)
            return reason
        heap = self._heap
        reason = "duration"
        while True:
            if self._stop_reason is not None:
                reason = self._stop_reason
                break
            if max_events is not None and self.events_emitted >= max_events:
                reason = "max_events"
                break
            if not heap:
                reason = "idle"
                break
            if heap[0][0] > until_us:
                self.now_us = until_us
                break
            t_us, _, action, args = heapq.heappop(heap)
            self.now_us = t_us
            action(*args)
            if self._dirty:
                self._settle()
        self._finish(reason)
        return reason

    @property
    def events_emitted(self) -> int:
        """How many events this machine has emitted so far."""
        # Peek at the counter by taking one number and restarting the count from it.
        n = next(self._seqs)
        self._seqs = itertools.count(n)
        self._take = self._seqs.__next__
        return n

    def occupancy(self) -> dict[str, float]:
        """Each PU's busy fraction over the run so far."""
        span = max(self.now_us, 1)
        return {name: self._busy_now(pu) / span for name, pu in self.pus.items()}

    def process_busy_us(self) -> dict[Address, int]:
        """Each process's running time so far [us]."""
        out: dict[Address, int] = {}
        for name, pu in self.pus.items():
            for pid, proc in pu.procs.items():
                extra = self.now_us - pu.run_start if pu.running is proc else 0
                out[(name, pid)] = proc.busy_us + extra
        return out

    # -- kernel internals, shared with calls.py and transport.py -------------------------

    def take_seq(self) -> int:
        """The seq of the next event (hot paths call the bound ``_take`` directly)."""
        return self._take()

    def new_msg(self) -> int:
        """A fresh message id."""
        msg = self._next_msg
        self._next_msg = msg + 1
        return msg

    def new_buf(self) -> int:
        """A fresh buffer id."""
        buf = self._next_buf
        self._next_buf = buf + 1
        return buf

    def mark(self, pu: ProcessingUnit) -> None:
        """Re-dispatch ``pu`` when the current action is done."""
        self._dirty.append(pu)

    def activate(self, proc: Process, pu: ProcessingUnit, cause: str, msg: int | None) -> None:
        """Move ``proc`` to the active state and enter it in the ready list."""
        self.sink.emit(
            State(
                seq=self._take(),
                t=self.now_us,
                pu=pu.name,
                pid=proc.pid,
                from_=proc.state if cause != "boot" else None,
                to=ACTIVE,
                cause=cause,
                msg=msg,
            )
        )
        proc.state = ACTIVE
        self._act += 1
        proc.act_seq = self._act
        pu.push_ready(proc)
        self._dirty.append(pu)

    def leave_running(self, proc: Process, pu: ProcessingUnit, to: str, cause: str) -> None:
        """Take the running ``proc`` off the processor into state ``to``."""
        self.sink.emit(
            State(
                seq=self._take(),
                t=self.now_us,
                pu=pu.name,
                pid=proc.pid,
                from_=RUNNING,
                to=to,
                cause=cause,
                msg=None,
            )
        )
        self._stop_running(proc, pu)
        proc.state = to
        self._dirty.append(pu)

    def fault(self, proc: Process, pu: ProcessingUnit, error: str) -> None:
        """Record a process fault; the process is never scheduled again.

        RCS reclaims the buffer of the message it was processing; messages queued
        for it stay queued (a sender cannot know that its receiver has died).
        """
        self.sink.emit(
            Fault(seq=self._take(), t=self.now_us, pu=pu.name, pid=proc.pid, error=error)
        )
        proc.faulted = True
        proc.pending = None
        if pu.running is proc:
            self._stop_running(proc, pu)
        with contextlib.suppress(Exception):  # its own cleanup failing is its business
            proc.gen.close()
        if proc.current_buf is not None:
            transport.free_buffer(self, pu, proc.current_buf)
            proc.current_buf = None
        self._dirty.append(pu)

    # -- the dispatcher -------------------------------------------------------------------

    def _settle(self) -> None:
        dirty = self._dirty
        while dirty:
            pu = dirty.pop(0)
            self._reschedule(pu)

    def _reschedule(self, pu: ProcessingUnit) -> None:
        while True:
            top = pu.top_ready()
            if top is None:
                return
            running = pu.running
            if running is not None:
                if top.priority <= running.priority:
                    return  # no time slicing: equal or lower never preempts
                self._preempt(running, pu)
            pu.pop_ready()
            self._dispatch(top, pu)

    def _preempt(self, proc: Process, pu: ProcessingUnit) -> None:
        if proc.busy_end is not None:
            proc.remaining_us = proc.busy_end - self.now_us
            proc.busy_end = None
            proc.token += 1  # the scheduled end of its busy period is now stale
        self.leave_running(proc, pu, ACTIVE, "preempt")
        self._act += 1
        proc.act_seq = self._act
        pu.push_ready(proc)

    def _dispatch(self, proc: Process, pu: ProcessingUnit) -> None:
        self.sink.emit(
            State(
                seq=self._take(),
                t=self.now_us,
                pu=pu.name,
                pid=proc.pid,
                from_=ACTIVE,
                to=RUNNING,
                cause="dispatch",
                msg=None,
            )
        )
        proc.state = RUNNING
        pu.running = proc
        pu.run_start = self.now_us
        if proc.receiving:
            proc.receiving = False
            proc.resume = transport.receive(self, proc, pu)
        owed = proc.remaining_us + pu.costs.switch_us
        proc.remaining_us = 0
        if owed > 0:
            self._busy(proc, owed)
        else:
            self._advance(proc, pu)

    def _busy(self, proc: Process, us: int) -> None:
        end = self.now_us + us
        proc.busy_end = end
        self._n += 1
        heapq.heappush(self._heap, (end, self._n, self._busy_done, (proc, proc.token)))

    def _busy_done(self, proc: Process, token: int) -> None:
        if token != proc.token or proc.faulted:
            return  # preempted meanwhile: a fresh busy end was scheduled at its dispatch
        proc.busy_end = None
        pu = self.pus[proc.ctx.pu]
        self._advance(proc, pu)

    def _advance(self, proc: Process, pu: ProcessingUnit) -> None:
        """Let the pending SVC take effect, then step the program to its next SVC."""
        svc = proc.pending
        if svc is not None:
            proc.pending = None
            result = calls.HANDLERS[type(svc)](self, proc, pu, svc)
            if result is calls.BLOCKED or proc.faulted:
                return
            if pu.ready:
                top = pu.top_ready()
                if top is not None and top.priority > proc.priority:
                    proc.resume = result
                    return  # the SVC woke a higher-priority process: _settle preempts us now
            value = result
        else:
            value, proc.resume = proc.resume, None
        try:
            nxt = proc.gen.send(value)
        except StopIteration:
            self.fault(proc, pu, "program returned: an RCS process never ends, it waits")
            return
        except Exception as exc:  # a process's crash is data, not a kernel bug
            self.fault(proc, pu, f"{type(exc).__name__}: {exc}")
            return
        cost = calls.cost(pu.costs, nxt)
        if cost is None:
            self.fault(proc, pu, f"yielded {nxt!r} ({type(nxt).__name__}), which is not an SVC")
            return
        proc.pending = nxt
        end = self.now_us + cost
        proc.busy_end = end
        self._n += 1
        heapq.heappush(self._heap, (end, self._n, self._busy_done, (proc, proc.token)))

    # -- boot and end ---------------------------------------------------------------------

    def _boot(self) -> None:
        """Power on: "after the process descriptors are initialized all processes go
        into the active state"; the dispatcher then runs them in priority order."""
        for children in self._children.values():
            for child in children:
                self._process(child)  # a declared child must exist
        for name, pu in self.pus.items():
            for pid, proc in pu.procs.items():
                ctx = proc.ctx
                self.sink.emit(
                    Proc(
                        seq=self._take(),
                        t=0,
                        pu=name,
                        pid=pid,
                        name=ctx.name,
                        priority=ctx.priority,
                        program=proc.program_name,
                        children=list(ctx.children),
                        servers=list(ctx.servers),
                    )
                )
        for pu in self.pus.values():
            for proc in pu.procs.values():
                self.activate(proc, pu, "boot", None)
        self._booted = True
        self._settle()

    def _finish(self, reason: str) -> None:
        self._ended = reason
        first = next(iter(self.pus), "rcs")
        self.sink.emit(
            RunEnd(seq=self._take(), t=self.now_us, pu=first, reason=reason, t_end=self.now_us)
        )

    def _stop_running(self, proc: Process, pu: ProcessingUnit) -> None:
        ran = self.now_us - pu.run_start
        pu.busy_us += ran
        proc.busy_us += ran
        pu.running = None

    def _busy_now(self, pu: ProcessingUnit) -> int:
        return pu.busy_us + (self.now_us - pu.run_start if pu.running is not None else 0)

    def _before_boot(self, what: str) -> None:
        if self._booted:
            raise MachineError(f"cannot {what} after boot: the process set is fixed at power-on")

    def _pu(self, name: str) -> ProcessingUnit:
        try:
            return self.pus[name]
        except KeyError:
            known = ", ".join(self.pus) or "none"
            raise MachineError(f"no processing unit {name!r} (known: {known})") from None

    def _process(self, address: Address) -> Process:
        pu, pid = address
        proc = self._pu(pu).procs.get(pid)
        if proc is None:
            raise MachineError(f"no process {pid} on {pu!r}")
        return proc

    def process(self, address: Address) -> Process:
        """The descriptor at ``address`` (for calls.py, transport.py and tests)."""
        return self._process(address)
