"""Jobs from the trace: releases, ends, response and execution times, in one pass.

A *job* of a process starts when a message is delivered to it while it waits (its
release, a ``msg_deliver``) or when it is activated at boot ("after the process
descriptors are initialized all processes go into the active state"), and ends when
it next calls ``wait`` with an empty queue (``state`` running -> wait). Messages
delivered while a job is open are processed by that job (``merged``): RCS hands them
over on the job's next ``wait`` without the process ever leaving the processor.

- *response time* = end - release;
- *execution time* = the job's running time (``state`` to running until it leaves
  running) minus one context switch per resumption after a preemption: RCS charges
  ``switch_us`` to the process switched in (docs/kernel.md), so a resumption is the
  preempter's cost, not the job's. The analysis charges it to the preempter.

Discussion: memory is flat. Each process keeps a fixed set of counters, a delta-min
vector of fixed depth and the top percent of its samples for an exact p99
(``stats.Top``); nothing is kept per job. ``on_job`` sees every finished job, for the
replay's response-time track and the chains.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any, Final

from yamabico.timing.chains import ChainTracker
from yamabico.timing.stats import Dmin, Top
from yamabico.trace.events import (
    RUNNING,
    WAIT,
    Event,
    Fault,
    MsgDeliver,
    MsgReceive,
    MsgSend,
    Proc,
    RunEnd,
    State,
    Svc,
)

#: The context switch of the 6809 cost model [us] (``CostModel.switch_us``).
DEFAULT_SWITCH_US: Final = 30
DMIN_DEPTH: Final = 8  # windows of 2 .. 9 consecutive releases


@dataclass(frozen=True, slots=True)
class Job:
    """One finished job, as ``on_job`` sees it."""

    pu: str
    pid: int
    release_t: int  # [us]
    release_seq: int
    end_t: int  # [us]
    end_seq: int
    exec_us: int
    preemptions: int
    merged: int  # messages it processed besides the one that released it

    @property
    def response_us(self) -> int:
        """End minus release [us]."""
        return self.end_t - self.release_t


class ProcTiming:
    """What the trace shows of one process's jobs (counters only)."""

    __slots__ = (
        "alarm_due",
        "alarms",
        "busy_max",
        "busy_seq",
        "dispatches",
        "dmin",
        "exec_max",
        "exec_max_seq",
        "exec_top",
        "exec_unit_max",
        "exec_unit_seq",
        "faulted",
        "in_job",
        "job_merged",
        "jobs",
        "merged",
        "msg_dmin",
        "name",
        "open_age",
        "open_exec",
        "open_seq",
        "pid",
        "preemptions_max",
        "priority",
        "pu",
        "rcs_gap_max",
        "rcs_gap_min",
        "rcs_gaps",
        "rcs_gaps_total",
        "rcs_prev",
        "release_rcs",
        "release_seq",
        "release_t",
        "resp_max",
        "resp_max_end_seq",
        "resp_max_seq",
        "resp_top",
        "run_since",
        "run_us",
        "single_max",
        "single_seq",
        "switch_us",
    )

    def __init__(self, pu: str, pid: int, name: str, priority: int, switch_us: int) -> None:
        self.pu = pu
        self.pid = pid
        self.name = name
        self.priority = priority
        self.switch_us = switch_us
        self.jobs = 0
        self.merged = 0
        self.alarms = 0  # alarm SVCs that succeeded: the process asks RCS for a cycle time
        self.alarm_due: dict[int, int] = {}  # when its pending alarms fire [us] -> how many
        self.faulted = False
        # Invariant: in_job is False exactly while the process waits with an empty queue.
        self.in_job = False
        self.release_t = 0
        self.release_seq = 0
        self.release_rcs = False  # the open job was released by one of its own alarms
        self.run_since: int | None = None
        self.run_us = 0
        self.dispatches = 0
        self.job_merged = 0
        self.exec_max: int | None = None
        self.exec_max_seq = 0
        self.exec_top = Top()
        self.resp_max: int | None = None
        self.resp_max_seq = 0
        self.resp_max_end_seq = 0
        self.resp_top = Top()
        # A job that processed one message is bounded by R; one that merged several is a
        # busy period of the process, bounded by the busy window L (docs/timing.md).
        self.single_max: int | None = None
        self.single_seq = 0
        self.busy_max: int | None = None
        self.busy_seq = 0
        self.exec_unit_max: int | None = None  # execution per message processed [us]
        self.exec_unit_seq = 0
        self.preemptions_max = 0
        self.dmin = Dmin(DMIN_DEPTH)  # of job releases
        # of every delivery: what declared arrivals (which count messages) are checked on
        self.msg_dmin = Dmin(DMIN_DEPTH)
        self.rcs_prev: int | None = None  # release time of the last alarm-released job
        self.rcs_gaps = 0
        self.rcs_gaps_total = 0
        self.rcs_gap_min: int | None = None
        self.rcs_gap_max: int | None = None
        self.open_age: int | None = None  # a job still open at the end: its age so far [us]
        self.open_exec: int | None = None  # and its execution so far [us]
        self.open_seq: int | None = None

    @property
    def label(self) -> str:
        """``pu/NAME``."""
        return f"{self.pu}/{self.name}"

    def release(self, t: int, seq: int, rcs: bool) -> None:
        """A job starts at ``t``."""
        self.in_job = True
        self.release_t = t
        self.release_seq = seq
        self.release_rcs = rcs
        self.run_us = 0
        self.dispatches = 0
        self.job_merged = 0
        self.dmin.add(t)
        if rcs:
            prev = self.rcs_prev
            if prev is not None:
                gap = t - prev
                self.rcs_gaps += 1
                self.rcs_gaps_total += gap
                if self.rcs_gap_min is None or gap < self.rcs_gap_min:
                    self.rcs_gap_min = gap
                if self.rcs_gap_max is None or gap > self.rcs_gap_max:
                    self.rcs_gap_max = gap
            self.rcs_prev = t

    def executed(self, t: int) -> int:
        """The open job's execution time up to ``t`` [us] (resumptions' switches excluded)."""
        run_us = self.run_us if self.run_since is None else self.run_us + t - self.run_since
        return run_us - max(0, self.dispatches - 1) * self.switch_us

    def close(self, t: int) -> None:
        """The log ends at ``t`` with the job still open: keep its age and its execution."""
        self.open_age = t - self.release_t
        self.open_exec = self.executed(t)
        self.open_seq = self.release_seq

    def finish(self, t: int, seq: int) -> Job:
        """The open job ends at ``t``: count it."""
        self.in_job = False
        self.jobs += 1
        preemptions = max(0, self.dispatches - 1)
        exec_us = self.run_us - preemptions * self.switch_us
        response = t - self.release_t
        if self.exec_max is None or exec_us > self.exec_max:
            self.exec_max = exec_us
            self.exec_max_seq = self.release_seq
        self.exec_top.add(exec_us)
        if self.resp_max is None or response > self.resp_max:
            self.resp_max = response
            self.resp_max_seq = self.release_seq
            self.resp_max_end_seq = seq
        self.resp_top.add(response)
        merged = self.job_merged
        if merged == 0:
            if self.single_max is None or response > self.single_max:
                self.single_max, self.single_seq = response, self.release_seq
        elif self.busy_max is None or response > self.busy_max:
            self.busy_max, self.busy_seq = response, self.release_seq
        unit = -(-exec_us // (1 + merged))
        if self.exec_unit_max is None or unit > self.exec_unit_max:
            self.exec_unit_max, self.exec_unit_seq = unit, self.release_seq
        if preemptions > self.preemptions_max:
            self.preemptions_max = preemptions
        return Job(
            self.pu,
            self.pid,
            self.release_t,
            self.release_seq,
            t,
            seq,
            exec_us,
            preemptions,
            self.job_merged,
        )

    @property
    def period(self) -> tuple[int, int, int] | None:
        """(mean, min, max) separation of jobs released by its own alarms [us]."""
        if not self.alarms or not self.rcs_gaps:
            return None
        assert self.rcs_gap_min is not None and self.rcs_gap_max is not None
        return (self.rcs_gaps_total // self.rcs_gaps, self.rcs_gap_min, self.rcs_gap_max)


class JobDeriver:
    """Feeds on trace events; keeps one ``ProcTiming`` per process."""

    def __init__(
        self,
        switch_us: Mapping[str, int] | None = None,
        on_job: Callable[[Job], None] | None = None,
        chains: ChainTracker | None = None,
    ) -> None:
        self.switch_us = dict(switch_us or {})
        self.on_job = on_job
        self.chains = chains
        self.procs: dict[str, dict[int, ProcTiming]] = {}
        self.rcs_msgs: set[int] = set()  # alarm messages not yet delivered
        self.events = 0
        self.t_end: int | None = None
        self.complete = False
        self.last: tuple[int, int] | None = None  # (t, seq) of the last event fed

    def proc(self, pu: str, pid: int) -> ProcTiming:
        """The record of ``pu``/``pid``, made on first sight (a log without its ``proc``)."""
        on_pu = self.procs.setdefault(pu, {})
        p = on_pu.get(pid)
        if p is None:
            p = on_pu[pid] = ProcTiming(
                pu, pid, f"pid{pid}", 0, self.switch_us.get(pu, DEFAULT_SWITCH_US)
            )
        return p

    def feed(self, events: Iterable[Event]) -> None:
        """Consume events in ``seq`` order."""
        procs = self.procs
        rcs_msgs = self.rcs_msgs
        on_job = self.on_job
        chains = self.chains
        n = 0
        # (type identity, not isinstance: this loop runs for every event of the log)
        stream: Iterable[Any] = events
        for ev in stream:
            n += 1
            cls = type(ev)
            if cls is State:
                try:
                    p = procs[ev.pu][ev.pid]
                except KeyError:
                    p = self.proc(ev.pu, ev.pid)
                to = ev.to
                if to == RUNNING:
                    p.run_since = ev.t
                    p.dispatches += 1
                elif ev.from_ == RUNNING:
                    if p.run_since is not None:
                        p.run_us += ev.t - p.run_since
                        p.run_since = None
                    if to == WAIT and p.in_job:
                        job = p.finish(ev.t, ev.seq)
                        if on_job is not None:
                            on_job(job)
                        if chains is not None:
                            chains.ended(ev.pu, ev.pid, ev.t)
                elif ev.from_ is None:
                    p.release(ev.t, ev.seq, False)  # the boot activation
                    if chains is not None:
                        chains.released(ev.pu, ev.pid, ev.t, ev.seq)
            elif cls is MsgDeliver:
                try:
                    p = procs[ev.pu][ev.pid]
                except KeyError:
                    p = self.proc(ev.pu, ev.pid)
                rcs = ev.msg in rcs_msgs
                if rcs:
                    rcs_msgs.discard(ev.msg)
                p.msg_dmin.add(ev.t, ev.seq)
                if p.in_job:
                    p.merged += 1
                    p.job_merged += 1
                elif not p.faulted:
                    p.release(ev.t, ev.seq, rcs)
                    if chains is not None:
                        chains.released(ev.pu, ev.pid, ev.t, ev.seq)
                if chains is not None:
                    chains.delivered(ev.msg, ev.t, ev.seq)
            elif cls is MsgSend:
                if ev.src_pid == 0:
                    # an RCS message: one of the receiver's alarms if it is due now (else
                    # a job command or a device's interrupt)
                    try:
                        due = procs[ev.dst_pu][ev.dst_pid].alarm_due
                    except KeyError:
                        due = {}
                    left = due.get(ev.t)
                    if left:
                        rcs_msgs.add(ev.msg)
                        if left == 1:
                            del due[ev.t]
                        else:
                            due[ev.t] = left - 1
                elif chains is not None:
                    chains.sent(ev.msg, (ev.src_pu, ev.src_pid), (ev.dst_pu, ev.dst_pid), ev.t)
            elif cls is MsgReceive:
                if chains is not None:
                    chains.received(ev.msg, ev.pu, ev.pid)
            elif cls is Svc:
                if ev.svc == "alarm" and ev.status == "ok":
                    p = self.proc(ev.pu, ev.pid)
                    p.alarms += 1
                    us = ev.args.get("us")
                    if isinstance(us, int):
                        at = ev.t + us
                        p.alarm_due[at] = p.alarm_due.get(at, 0) + 1
            elif cls is Proc:
                p = self.proc(ev.pu, ev.pid)
                p.name = ev.name
                p.priority = ev.priority
                if chains is not None:
                    chains.named(ev.pu, ev.pid, ev.name)
            elif cls is Fault:
                p = self.proc(ev.pu, ev.pid)
                p.faulted = True
                p.in_job = False  # the job never ends: it is not counted
            elif cls is RunEnd:
                self.t_end = ev.t
                self.complete = True
                self._close(ev.t, ev.seq)
        self.events += n
        if n:
            self.last = (ev.t, ev.seq)

    def _close(self, t: int, seq: int) -> None:
        for on_pu in self.procs.values():
            for p in on_pu.values():
                if p.in_job:
                    p.close(t)

    def finish(self) -> None:
        """The log is over: a log cut short leaves its open jobs as old as its last event."""
        if not self.complete and self.last is not None:
            self._close(*self.last)

    def processes(self) -> list[ProcTiming]:
        """Every process, by PU then pid."""
        return [p for pu in sorted(self.procs) for _, p in sorted(self.procs[pu].items())]
