"""The dispatcher: the three states of a process, and its steps from SVC to SVC.

Discussion: "If there exists more than one active process, the highest priority one
is selected to be in running state by the dispatcher routine in RCS." After each
action the machine *settles*: every PU whose ready set or running process may have
changed is re-dispatched, in the order it was marked. Dispatching takes no virtual
time; a context-switch cost is running time of the process switched in. A process's
life is a loop: step its generator, which yields an SVC; pay the SVC's CPU cost
(preemptible, it is running time); let the SVC take effect and send its result
back into the generator (``_advance``).

These are the general methods, which the fast path's settle (``kernel/settle.py``)
and bursts (``kernel/burst.py``) are held to by the differential test. They are
methods of :class:`Dispatcher`, which :class:`yamabico.kernel.machine.Machine`
extends, so ``Machine._dispatch`` and the rest are found (and patched) on it.
"""

from __future__ import annotations

import contextlib
import heapq
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, cast

from yamabico.kernel import calls, transport
from yamabico.kernel.pu import ProcessingUnit
from yamabico.kernel.settle import settle_fast
from yamabico.kernel.svc import Compute, Send, Wait
from yamabico.trace.events import ACTIVE, RUNNING
from yamabico.trace.records import R_FAULT, R_STATE

if TYPE_CHECKING:
    from yamabico.kernel.machine import Machine
    from yamabico.kernel.process import Process

Action = Callable[..., None]


class Dispatcher:
    """The state changes and the dispatcher of a machine (the ``Machine`` holds the state)."""

    now_us: int
    _heap: list[tuple[int, int, Action, tuple[Any, ...]]]
    _n: int
    _act: int
    _dirty: list[ProcessingUnit]
    _fast: bool
    _handlers: dict[type, Callable[..., Any]]
    _busy_action: Action

    if TYPE_CHECKING:

        def rec(self, fields: tuple[Any, ...]) -> None:
            """Emit one event as its record (``Machine.rec``)."""

    @property
    def _machine(self) -> Machine:
        """This dispatcher as the machine it is (for the functions that take one)."""
        return cast("Machine", self)

    # -- the three states ---------------------------------------------------------------

    def activate(self, proc: Process, pu: ProcessingUnit, cause: str, msg: int | None) -> None:
        """Move ``proc`` to the active state and enter it in the ready list."""
        from_ = proc.state if cause != "boot" else None
        self.rec((R_STATE, self.now_us, pu.name, proc.pid, from_, ACTIVE, cause, msg))
        proc.state = ACTIVE
        self._act += 1
        proc.act_seq = self._act
        pu.push_ready(proc)
        self._dirty.append(pu)

    def leave_running(self, proc: Process, pu: ProcessingUnit, to: str, cause: str) -> None:
        """Take the running ``proc`` off the processor into state ``to``."""
        self.rec((R_STATE, self.now_us, pu.name, proc.pid, RUNNING, to, cause, None))
        self._stop_running(proc, pu)
        proc.state = to
        self._dirty.append(pu)

    def fault(self, proc: Process, pu: ProcessingUnit, error: str) -> None:
        """Record a process fault; the process is never scheduled again.

        RCS reclaims the buffer of the message it was processing; messages queued
        for it stay queued (a sender cannot know that its receiver has died).
        """
        self.rec((R_FAULT, self.now_us, pu.name, proc.pid, error))
        proc.faulted = True
        proc.pending = None
        if pu.running is proc:
            self._stop_running(proc, pu)
        with contextlib.suppress(Exception):  # its own cleanup failing is its business
            proc.gen.close()
        if proc.current_buf is not None:
            transport.free_buffer(self._machine, pu, proc.current_buf)
            proc.current_buf = None
        self._dirty.append(pu)

    def _stop_running(self, proc: Process, pu: ProcessingUnit) -> None:
        ran = self.now_us - pu.run_start
        pu.busy_us += ran
        proc.busy_us += ran
        pu.running = None

    # -- the dispatcher -------------------------------------------------------------------

    def _settle(self) -> None:
        """Re-dispatch every PU marked dirty, in the order they were marked."""
        if not self._fast:
            dirty = self._dirty
            while dirty:
                self._reschedule(dirty.pop(0))
            return
        settle_fast(self._machine)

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
        now = self.now_us
        self.rec((R_STATE, now, pu.name, proc.pid, ACTIVE, RUNNING, "dispatch", None))
        proc.state = RUNNING
        pu.running = proc
        pu.run_start = now
        if proc.receiving:
            proc.receiving = False
            proc.resume = transport.receive(self._machine, proc, pu)
        owed = proc.remaining_us + pu.costs.switch_us
        proc.remaining_us = 0
        if owed > 0:
            end = now + owed
            proc.busy_end = end
            self._n += 1
            heapq.heappush(self._heap, (end, self._n, self._busy_action, (proc, proc.token)))
        elif self._advance(proc, pu) >= 0:
            self._push_busy(proc)

    def _push_busy(self, proc: Process) -> None:
        """Schedule the end of ``proc``'s busy period (its number was taken by _advance)."""
        assert proc.busy_end is not None  # _advance just set it
        entry = (proc.busy_end, proc.busy_n, self._busy_action, (proc, proc.token))
        heapq.heappush(self._heap, entry)

    def _busy_done(self, proc: Process, token: int) -> None:
        """The end of a busy period, as a heap action (the loop does this inline)."""
        if token != proc.token or proc.faulted:
            return  # preempted meanwhile: a fresh busy end was scheduled at its dispatch
        proc.busy_end = None
        if self._advance(proc, proc.unit) >= 0:
            self._push_busy(proc)

    def _advance(self, proc: Process, pu: ProcessingUnit) -> int:
        """Let the pending SVC take effect, then step the program to its next SVC.

        Returns the end of the process's next busy period (its heap number taken in
        ``proc.busy_n``, the caller pushes it), or -1 when it is not busy.
        """
        svc = proc.pending
        if svc is not None:
            proc.pending = None
            result = self._handlers[type(svc)](self, proc, pu, svc)
            if result is calls.BLOCKED or proc.faulted:
                return -1
            if self._dirty and pu.ready:  # only an activation can put a higher one there
                top = pu.top_ready()
                if top is not None and top.priority > proc.priority:
                    proc.resume = result
                    return -1  # the SVC woke a higher-priority process: _settle preempts us now
            value = result
        else:
            value, proc.resume = proc.resume, None
        try:
            nxt: Any = proc.gen.send(value)
        except StopIteration:
            self.fault(proc, pu, "program returned: an RCS process never ends, it waits")
            return -1
        except Exception as exc:  # a process's crash is data, not a kernel bug
            self.fault(proc, pu, f"{type(exc).__name__}: {exc}")
            return -1
        kind = type(nxt)
        costs = pu.costs
        # calls.cost, inlined for the three common SVCs
        if kind is Wait:
            cost = costs.wait_us
        elif kind is Compute and type(nxt.us) is int:
            us: int = nxt.us
            cost = costs.compute_us + (us if us > 0 else 0)
        elif kind is Send and type(nxt.data) is bytes:
            size = len(nxt.data)
            cost = costs.send_us + costs.send_per_byte_us * (size if size < 255 else 255)
        else:
            general = calls.cost(costs, nxt)
            if general is None:
                self.fault(proc, pu, f"yielded {nxt!r} ({type(nxt).__name__}), which is not an SVC")
                return -1
            cost = general
        proc.pending = nxt
        end = self.now_us + cost
        proc.busy_end = end
        self._n += 1
        proc.busy_n = self._n
        return end
