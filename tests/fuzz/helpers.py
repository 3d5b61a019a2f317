"""Shared builders for the fuzz tests: small scenarios and the planted kernel bugs."""

from __future__ import annotations

import weakref
from collections.abc import Callable
from typing import Any

import pytest

from yamabico.fuzz.ops import OpCompute, OpSend, OpSleep, OpWait
from yamabico.fuzz.scenario import FuzzScenario, JobSpec, LinkSpec, ProcessSpec, PuSpec
from yamabico.kernel import Alarm, Send, Wait, calls, transport
from yamabico.kernel.link import Direction
from yamabico.kernel.machine import Machine
from yamabico.kernel.pool import BUF_HEADER_BYTES, BufferPool
from yamabico.kernel.pu import ProcessingUnit
from yamabico.trace.events import ACTIVE, OK, WAIT


def ping_pong() -> FuzzScenario:
    """Two PUs: a parent on pu0 calls its child on pu1, which answers register A."""
    return FuzzScenario(
        pus=(PuSpec("pu0", 256, ("echo",)), PuSpec("pu1")),
        links=(LinkSpec("pu0", "pu1", 300, 10),),
        processes=(
            ProcessSpec(
                "pu0",
                1,
                "parent",
                5,
                children=(("pu1", 7),),
                ops=(OpSend(("pu1", 7), 2, 0), OpWait(), OpCompute(100)),
            ),
            ProcessSpec("pu1", 7, "child", 3, ops=(OpWait(), OpSend("sender", 1, 0))),
            ProcessSpec("pu1", 9, "low", 1, ops=(OpSleep(500), OpCompute(50))),
        ),
        jobs=(JobSpec(2000, ("pu1", 9), b"\x00"),),
        name="ping-pong",
    )


# -- planted bugs: each breaks one rule of the paper ----------------------------------


def _wait_without_free(m: Machine, proc: Any, pu: ProcessingUnit, svc: Wait) -> Any:
    """Wait, but forget the last message's buffer instead of freeing it."""
    calls._record(m, pu, proc, "wait", {}, OK)
    proc.current_buf = None
    if proc.queue:
        return transport.receive(m, proc, pu)
    m.leave_running(proc, pu, WAIT, "wait")
    proc.receiving = True
    return calls.BLOCKED


def _send_accepting_self(m: Machine, proc: Any, pu: ProcessingUnit, svc: Send) -> Any:
    """Send, but let a process send to itself."""
    dst = svc.dst
    address = (pu.name, dst) if isinstance(dst, int) else tuple(dst)
    data = svc.data
    if address == proc.ctx.address and len(data) <= 255 and pu.pool.fits(len(data)):
        args = {"dst": list(address), "len": len(data), "key": data[0] if data else None}
        calls._record(m, pu, proc, "send", args, OK)
        transport.send_local(m, pu, proc.ctx.address, proc, bytes(data))
        return OK
    return calls._send(m, proc, pu, svc)


def _push_ready_lowest_first(self: ProcessingUnit, proc: Any) -> None:
    """Enter the ready list with the priority order turned round."""
    import heapq

    heapq.heappush(self.ready, (proc.priority, proc.act_seq, proc.pid))


def _reschedule_without_preemption(self: Machine, pu: ProcessingUnit) -> None:
    """Dispatch only an idle PU: a running process is never preempted."""
    while pu.running is None:
        top = pu.top_ready()
        if top is None:
            return
        pu.pop_ready()
        self._dispatch(top, pu)


def _reschedule_equal_preempts(self: Machine, pu: ProcessingUnit) -> None:
    """Let an equal priority preempt (``<`` for ``<=``): two equal processes take the
    processor from each other for ever, at one virtual instant."""
    while True:
        top = pu.top_ready()
        if top is None:
            return
        running = pu.running
        if running is not None:
            if top.priority < running.priority:
                return
            self._preempt(running, pu)
        pu.pop_ready()
        self._dispatch(top, pu)


def _free_without_retry(m: Machine, pu: ProcessingUnit, buf: int) -> None:
    """Free a buffer, but forget that a held message or RCS's backlog waits for it."""
    from yamabico.trace.records import R_BUF_FREE

    pu.pool.give(buf)
    m.rec((R_BUF_FREE, m.now_us, pu.name, buf))


def _land_without_next(m: Machine, direction: Any, dst_pu: ProcessingUnit, item: Any) -> None:
    """Land a message, but leave the next one of its line waiting (the wire is free)."""
    queue = direction.queue
    held, direction.queue = queue, type(queue)()
    try:
        _LAND(m, direction, dst_pu, item)
    finally:
        held.extend(direction.queue)
        direction.queue = held


_LAND: Callable[..., None] = transport.land


def _fits_one_short(self: Any, size: int) -> bool:
    """Room test off by one: a message that would fill the pool exactly is refused."""
    return bool(self.used + size + BUF_HEADER_BYTES < self.capacity)


def _arrive_testing_the_source_pool(m: Machine, direction: Any) -> None:
    """On arrival, test the *source* PU's pool for room instead of the destination's."""
    direction.arrived = True
    dst_pu = m.pus[direction.dst_pu]
    item = direction.on_wire
    assert item is not None
    if not m.pus[direction.src_pu].pool.fits(len(item.data)):
        dst_pu.blocked_links.append(direction)
        return
    transport.land(m, direction, dst_pu, item)


def _latency_per_message_only(self: Any, size: int) -> int:
    """A link's time forgets the bytes: per message only."""
    return int(self.per_msg_us)


def _retry_backlog_newest_first(m: Machine, pu: ProcessingUnit) -> None:
    """After a free, land held lines, then RCS's backlog newest first (an ordering slip)."""
    while pu.blocked_links:
        direction = pu.blocked_links[0]
        item = direction.on_wire
        assert item is not None
        if not pu.pool.fits(len(item.data)):
            break
        pu.blocked_links.pop(0)
        transport.land(m, direction, pu, item)
    while pu.backlog:
        pid, data = pu.backlog[-1]
        if not pu.pool.fits(len(data)):
            break
        pu.backlog.pop()
        transport.send_local(m, pu, (pu.name, 0), pu.procs[pid], data)


def _land_with_the_local_pu_in_register_a(
    m: Machine, direction: Any, dst_pu: ProcessingUnit, item: Any
) -> None:
    """Land a remote message, but give the receiver its own PU as the sender's."""
    from yamabico.kernel.link import InFlight

    wrong = InFlight(item.msg, (dst_pu.name, item.src[1]), item.dst, item.data, item.src_buf)
    _LAND(m, direction, dst_pu, wrong)


def _alarm_from_the_dispatch(m: Machine, proc: Any, pu: ProcessingUnit, svc: Any) -> str:
    """An alarm measured from when the process was dispatched, not from the SVC."""
    if not isinstance(svc.us, int) or svc.us < 0 or len(svc.data) > 255:
        return str(calls._alarm(m, proc, pu, svc))  # bad calls as before
    calls._record(m, pu, proc, "alarm", {"us": svc.us, "len": len(svc.data)}, OK)
    m.at(max(m.now_us, pu.run_start + svc.us), transport.rcs_send, m, proc.ctx.address, svc.data)
    return OK


_DISPATCH: Callable[..., None] = Machine._dispatch


def _dispatch_keeping_the_old_clock(self: Machine, proc: Any, pu: ProcessingUnit) -> None:
    """Dispatch, but a process resumed after a preemption keeps the PU's old start time:
    its running time is counted from when the process before it was dispatched."""
    resumed = proc.remaining_us > 0
    before = pu.run_start
    _DISPATCH(self, proc, pu)
    if resumed:
        pu.run_start = before


def _plant_buffer_ids_recycled(monkeypatch: pytest.MonkeyPatch) -> None:
    """Hand out a freed buffer's id again, as a slot allocator would: ids stop being
    unique within the run, though no id is ever held twice."""
    freed: weakref.WeakKeyDictionary[Machine, list[int]] = weakref.WeakKeyDictionary()
    free_buffer: Callable[..., None] = transport.free_buffer
    new_buf: Callable[[Machine], int] = Machine.new_buf

    def free_and_keep(m: Machine, pu: ProcessingUnit, buf: int) -> None:
        free_buffer(m, pu, buf)
        freed.setdefault(m, []).append(buf)

    def recycled(self: Machine) -> int:
        spare = freed.get(self)
        return spare.pop() if spare else new_buf(self)

    monkeypatch.setattr(transport, "free_buffer", free_and_keep)
    monkeypatch.setattr(Machine, "new_buf", recycled)


def plant(monkeypatch: pytest.MonkeyPatch, bug: str) -> None:
    """Plant one kernel bug by name, in the general handlers.

    The fast path inlines what these bugs patch, so machines run on the general
    path here; that both paths give the same events is the differential test's
    business (tests/kernel/test_fast_path.py).
    """
    monkeypatch.setattr(Machine, "FAST_DEFAULT", False)
    if bug == "buffer-not-freed":
        monkeypatch.setitem(calls.HANDLERS, Wait, _wait_without_free)
    elif bug == "send-to-self-accepted":
        monkeypatch.setitem(calls.HANDLERS, Send, _send_accepting_self)
    elif bug == "lower-priority-dispatched":
        monkeypatch.setattr(ProcessingUnit, "push_ready", _push_ready_lowest_first)
    elif bug == "message-delivered-twice":
        original: Callable[..., None] = transport.deliver

        def twice(*args: Any) -> None:
            original(*args)
            original(*args)

        monkeypatch.setattr(transport, "deliver", twice)
    elif bug == "preemption-skipped":
        monkeypatch.setattr(Machine, "_reschedule", _reschedule_without_preemption)
    elif bug == "buffer-ids-recycled":
        _plant_buffer_ids_recycled(monkeypatch)
    elif bug == "retry-forgotten":
        monkeypatch.setattr(transport, "free_buffer", _free_without_retry)
    elif bug == "link-forgets-its-line":
        monkeypatch.setattr(transport, "land", _land_without_next)
    elif bug == "pool-full-one-byte-early":
        monkeypatch.setattr(BufferPool, "fits", _fits_one_short)
    elif bug == "arrival-tests-the-source-pool":
        monkeypatch.setattr(transport, "arrive", _arrive_testing_the_source_pool)
    elif bug == "link-time-ignores-bytes":
        monkeypatch.setattr(Direction, "latency_us", _latency_per_message_only)
    elif bug == "backlog-newest-first":
        monkeypatch.setattr(transport, "retry_waiting", _retry_backlog_newest_first)
    elif bug == "register-a-names-the-local-pu":
        monkeypatch.setattr(transport, "land", _land_with_the_local_pu_in_register_a)
    elif bug == "alarm-from-the-dispatch":
        monkeypatch.setitem(calls.HANDLERS, Alarm, _alarm_from_the_dispatch)
    elif bug == "occupancy-from-the-old-dispatch":
        monkeypatch.setattr(Machine, "_dispatch", _dispatch_keeping_the_old_clock)
    elif bug == "equal-priority-preempts":
        monkeypatch.setattr(Machine, "_reschedule", _reschedule_equal_preempts)
    else:
        raise ValueError(bug)


#: Each planted bug and the invariant that must catch it.
BUGS: dict[str, str] = {
    "buffer-not-freed": "buffers-freed",
    "send-to-self-accepted": "no-self-wake",
    "lower-priority-dispatched": "priority-dispatch",
    "message-delivered-twice": "exactly-once-delivery",
    "preemption-skipped": "priority-dispatch",
    "buffer-ids-recycled": "buffers-freed",
    "equal-priority-preempts": "run-ends",
}

#: Bugs of several PUs, links and full pools, and the invariant that must catch each.
MACHINE_BUGS: dict[str, str] = {
    "retry-forgotten": "held-message-moves",
    "link-forgets-its-line": "link-carries",
}

#: Bugs only the reference model of the whole machine sees (no invariant is broken).
MODEL_BUGS: tuple[str, ...] = (
    "pool-full-one-byte-early",
    "arrival-tests-the-source-pool",
    "link-time-ignores-bytes",
    "backlog-newest-first",
    "register-a-names-the-local-pu",
    "alarm-from-the-dispatch",
    "occupancy-from-the-old-dispatch",
)


def _push_ready_newest_first(self: ProcessingUnit, proc: Any) -> None:
    """Enter the ready list with equal priorities in the reverse order of becoming active."""
    import heapq

    heapq.heappush(self.ready, (-proc.priority, -proc.act_seq, proc.pid))


def _top_ready_newest_first(self: ProcessingUnit) -> Any:
    """The ready list's head, for entries made by ``_push_ready_newest_first``."""
    import heapq

    while self.ready:
        _, neg_act_seq, pid = self.ready[0]
        proc = self.procs[pid]
        if proc.state == ACTIVE and proc.act_seq == -neg_act_seq and not proc.faulted:
            return proc
        heapq.heappop(self.ready)
    return None


def plant_fifo_reversed(monkeypatch: pytest.MonkeyPatch) -> None:
    """A bug no invariant sees: equal priorities run newest first (the model sees it)."""
    monkeypatch.setattr(Machine, "FAST_DEFAULT", False)
    monkeypatch.setattr(ProcessingUnit, "push_ready", _push_ready_newest_first)
    monkeypatch.setattr(ProcessingUnit, "top_ready", _top_ready_newest_first)


def rewrite_log(src: Any, dst: Any, alter: Callable[[Any], Any]) -> None:
    """Copy a log event by event through ``alter`` (None drops the event)."""
    from yamabico.trace.reader import open_log
    from yamabico.trace.writer import McapWriter

    reserved = ("format_version", "scenario", "seed", "yamabico_version", "start_time_ns")
    with open_log(src) as log:
        meta = log.metadata
        with McapWriter(
            dst,
            scenario_name=meta["scenario"],
            scenario_text=log.scenario_text,
            seed=int(meta["seed"]),
            extra_metadata={k: v for k, v in meta.items() if k not in reserved},
            start_time_ns=int(meta["start_time_ns"]) if "start_time_ns" in meta else None,
        ) as writer:
            for event in log.events():
                changed = alter(event)
                if changed is not None:
                    writer.emit(changed)
