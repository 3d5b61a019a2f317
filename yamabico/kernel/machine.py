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

import heapq
import random
from collections.abc import Callable, Iterable, Mapping
from types import MappingProxyType
from typing import Any

from yamabico.errors import MachineError
from yamabico.kernel import calls, transport
from yamabico.kernel.choice import Chooser, choice_loop
from yamabico.kernel.choicefast import choice_fast_loop
from yamabico.kernel.costs import CostModel
from yamabico.kernel.device import DeviceHandler
from yamabico.kernel.dispatch import Action, Dispatcher
from yamabico.kernel.fast import HANDLERS as FAST_HANDLERS
from yamabico.kernel.link import Direction, link_name
from yamabico.kernel.loop import FLUSH_FIELDS, fast_loop
from yamabico.kernel.process import Context, Process, Program
from yamabico.kernel.pu import ProcessingUnit
from yamabico.trace.events import Address
from yamabico.trace.records import R_PROC, R_RUN_END
from yamabico.trace.sink import Sink, as_batch_sink

_NO_LIMIT = 1 << 62

#: Events one action may emit before the kernel hands them to the sink mid-action.
#: Far above what the loop's own flush lets wait (``FLUSH_FIELDS``, ~3,000 events),
#: so only a runaway action is cut into batches there.
RUNAWAY_EVENTS = 1 << 14


class Machine(Dispatcher):
    """A deterministic model of RCS on several processing units.

    Args:
        seed: seeds ``rng``, the only randomness of a run (devices, noise).
        sink: receives every event in ``seq`` order, in batches of records
            (``yamabico.trace.sink``); a sink with only ``emit(event)`` gets Structs.
            Dropped when None.
        trace: False builds no events at all (for users who only want the
            simulation); ``events_emitted`` and ``max_events`` still count them.
        fast: False carries every SVC out through the general handlers, settles
            the dispatcher through its general methods and schedules every busy
            period on the heap: the reference the fast path is tested against
            (the events are the same). None: ``FAST_DEFAULT``.
    """

    #: Whether machines use the fast path unless told (tests of the general path set it).
    FAST_DEFAULT = True

    def __init__(
        self,
        seed: int = 0,
        sink: Sink | None = None,
        *,
        trace: bool = True,
        fast: bool | None = None,
    ) -> None:
        if not trace and sink is not None:
            raise MachineError("a machine with trace=False builds no events: give it no sink")
        self.seed = seed
        self.rng = random.Random(seed)
        self.sink = sink  # as given; the kernel hands its batches to _sink
        self._sink = as_batch_sink(sink)
        # An emit-only sink gets each action's events at its end, as before batches
        # existed: it may stop the machine (a divergence, a property) exactly there.
        self._flush_at = FLUSH_FIELDS if self._sink is sink else 0
        self._trace = trace and self._sink is not None
        self._fast = self.FAST_DEFAULT if fast is None else fast
        self._handlers = FAST_HANDLERS if self._fast else calls.HANDLERS
        self.now_us = 0
        self.pus: dict[str, ProcessingUnit] = {}
        self.links: list[tuple[str, Direction, Direction]] = []
        self._heap: list[tuple[int, int, Action, tuple[Any, ...]]] = []
        self._n = 0  # insertion counter: the tie-breaker of the heap
        # The trace: records of events _flushed.._count-1 wait in _buf (flat fields).
        self._buf: list[Any] = []
        self._ext = self._buf.extend
        self._count = 0  # events emitted so far: the seq of the next one
        self._flushed = 0  # events handed to the sink so far
        # Inside one action too, once RUNAWAY_EVENTS wait: a kernel bug that loops at
        # one instant never returns to the loop's flush, and the sink (an event budget)
        # would never see the events nor the memory stop growing.
        self._flush_cap = RUNAWAY_EVENTS
        self._act = 0  # the next activation stamp (order of becoming active)
        self._next_msg = 1
        self._next_buf = 1
        self._dirty: list[ProcessingUnit] = []
        self._children: dict[Address, tuple[Address, ...]] = {}
        self._booted = False
        self._ended: str | None = None
        self._stop_reason: str | None = None
        self._busy_action: Action = self._busy_done  # one object: the loop tests `is`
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
        proc = Process(ctx, program, unit)
        unit.procs[pid] = proc
        self._children[ctx.address] = ctx.children
        return ctx

    def add_device(self, pu: str, name: str, handler: DeviceHandler) -> None:
        """Attach a device to a PU; its processes reach it with ``Io(name, data)``."""
        self._before_boot("attach a device")
        self._pu(pu).devices[name] = handler

    @property
    def fast(self) -> bool:
        """Whether the fast path (fast SVC handlers, run-ahead) is used."""
        return self._fast

    @fast.setter
    def fast(self, on: bool) -> None:
        self._before_boot("switch the fast path")
        self._fast = on
        self._handlers = FAST_HANDLERS if on else calls.HANDLERS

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
        self.at(t_us, self._outside, fn)

    def _outside(self, fn: Callable[[], None]) -> None:
        self.flush()  # code outside the kernel may write to the sink: the events first
        fn()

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
        try:
            if not self._booted:
                self._boot()
            reason = self._loop(until_us, _NO_LIMIT if max_events is None else max_events)
            self._finish(reason)
        finally:
            self.flush()  # even when a kernel bug raises: the sink gets every event
        return reason

    def _loop(self, until_us: int, limit: int) -> str:
        """The event loop: pop the next action, carry it out, settle the dispatcher."""
        if self.chooser is not None:  # exploration: ask at every tie (kernel/choice.py)
            if self._fast:  # and run ahead wherever there is none (kernel/choicefast.py)
                return choice_fast_loop(self, until_us, limit, self.chooser)
            return choice_loop(self, until_us, limit, self.chooser)
        if self._fast:
            return fast_loop(self, until_us, limit)
        heap = self._heap
        while True:
            if self._stop_reason is not None:
                return self._stop_reason
            if self._count >= limit:
                return "max_events"
            if not heap:
                return "idle"
            if heap[0][0] > until_us:
                self.now_us = until_us
                return "duration"
            t_us, _, action, args = heapq.heappop(heap)
            self.now_us = t_us
            action(*args)
            if self._dirty:
                self._settle()
            if len(self._buf) > self._flush_at:
                self.flush()

    @property
    def events_emitted(self) -> int:
        """How many events this machine has emitted so far (counted with trace=False too)."""
        return self._count

    @property
    def messages_sent(self) -> int:
        """How many messages were created so far (each one ``msg_send`` event)."""
        return self._next_msg - 1

    def flush(self) -> None:
        """Hand the events emitted so far to the sink (the kernel does it when it must)."""
        buf = self._buf
        if not buf:
            return
        seq = self._flushed
        self._flushed = self._count
        self._flush_cap = self._count + RUNAWAY_EVENTS
        self._buf = []
        self._ext = self._buf.extend
        assert self._sink is not None  # records are only kept when there is a sink
        self._sink.emit_batch(seq, buf)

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

    def rec(self, fields: tuple[Any, ...]) -> None:
        """Emit one event as its record (``yamabico.trace.records``)."""
        self._count += 1
        if self._trace:
            self._ext(fields)
            if self._count > self._flush_cap:
                self.flush()  # one action emitting without end: its sink must see it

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
                self.rec(
                    (R_PROC, 0, name, pid, ctx.name, ctx.priority, proc.program_name,
                     ctx.children, ctx.servers)
                )  # fmt: skip
        for pu in self.pus.values():
            for proc in pu.procs.values():
                self.activate(proc, pu, "boot", None)
        self._booted = True
        self._settle()

    def _finish(self, reason: str) -> None:
        self._ended = reason
        first = next(iter(self.pus), "rcs")
        self.rec((R_RUN_END, self.now_us, first, reason, self.now_us))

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
