"""``yamabico export LOG --perfetto OUT.pftrace``: the kernel's timeline as a Perfetto trace.

What the trace holds (times are the trace's virtual ``t``, in ns from 0):

* a **process track per PU** and under it a **thread track per process** ("Each process
  takes one of the following three states": a slice is drawn while it is *running*);
* a **slice for every running interval**, from the ``state`` event that made the
  process running to the one that ended it, named by how it ended: the SVC it issued
  last when it went to wait (normally ``wait``), ``preempt`` when a higher-priority
  process took the PU ("the highest priority one is selected to be in running state"),
  ``fault`` when it faulted, ``running`` when the log ends first;
* **instants** ``send <key>`` and ``receive <key>`` on the sender's and receiver's
  tracks, joined by a **flow** per message (flow id = message id + 1; RCS's own sends
  sit on the PU's track), and an instant for every **fault** and every **violation**
  the caller passes in (the verifier's, from the CLI: this package reads the trace only);
* **counters** per PU: ``buffers`` (bytes of the pool in use: "Each message buffer is
  allocated by RCS if requested, and it is freed after the message is processed by the
  receiver") and ``occupancy`` (% busy over a sliding window, default 1 s, sampled every
  tenth of a window, as the verifier's ``occupancy-under-100`` and the replay measure it).

One streaming pass: memory holds one record per PU and process, the live buffers and
the last window of busy times, never the events. A slice's begin is written when the
slice ends (its name is known only then), so packets are not in time order; Perfetto
sorts a trace by timestamp when it loads it.
"""

from __future__ import annotations

import os
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import BinaryIO, Final, NamedTuple

from yamabico.export import packets as pk
from yamabico.trace.events import (
    RUNNING,
    BufAlloc,
    BufFree,
    Event,
    Fault,
    MsgReceive,
    MsgSend,
    Proc,
    RunEnd,
    State,
    Svc,
)
from yamabico.trace.reader import open_log

_NS: Final = 1000  # ns per us
_U64: Final = 2**64 - 1
#: Packets gathered before one write to the file.
FLUSH_EVERY: Final = 8192
#: Occupancy samples per window.
SAMPLES_PER_WINDOW: Final = 10


class Mark(NamedTuple):
    """An instant to draw on a process's (or a PU's) track: e.g. a violation."""

    t_us: int
    pu: str
    pid: int | None
    name: str


@dataclass(slots=True)
class ExportSummary:
    """What an export wrote."""

    events: int = 0
    packets: int = 0
    process_tracks: int = 0  # one per PU
    thread_tracks: int = 0  # one per process
    counter_tracks: int = 0
    slices: int = 0
    flows: int = 0  # flows started (one per msg_send)
    flows_ended: int = 0  # of them, ended by their msg_receive
    instants: int = 0  # faults and marks (the send/receive instants are counted as flows)
    complete: bool = True
    problem: str | None = None
    slice_names: dict[str, int] = field(default_factory=dict)


class _PU:
    __slots__ = (
        "buffers",
        "busy_us",
        "history",
        "occupancy",
        "pid",
        "running",
        "since_us",
        "sizes",
        "track",
        "used",
    )

    def __init__(self, track: int, pid: int, buffers: int, occupancy: int) -> None:
        self.track = track
        self.pid = pid
        self.buffers = buffers  # counter track uuids
        self.occupancy = occupancy
        self.sizes: dict[int, int] = {}  # live buffer -> size
        self.used = 0
        self.running = 0  # processes running (1 in a sound log)
        self.since_us = 0
        self.busy_us = 0
        # (t, busy) of the last samples: the oldest is one window before the next sample
        self.history: deque[tuple[int, int]] = deque(maxlen=SAMPLES_PER_WINDOW)

    def busy_at(self, t_us: int) -> int:
        return self.busy_us + (t_us - self.since_us if self.running else 0)


class _Proc:
    __slots__ = ("last_svc", "pu", "start_us", "track")

    def __init__(self, track: int, pu: _PU) -> None:
        self.track = track
        self.pu = pu
        self.start_us: int | None = None  # start of the running interval, if running
        self.last_svc: str | None = None  # the last SVC issued in it


class PerfettoExport:
    """Turns a stream of events into Perfetto packets written to ``out``."""

    def __init__(self, out: BinaryIO, *, window_ms: int = 1000) -> None:
        self._out = out
        self._buf: list[bytes] = []
        self._add = self._buf.append
        self._p = pk.Packets()
        self._pus: dict[str, _PU] = {}
        self._procs: dict[tuple[str, int], _Proc] = {}
        self._names: dict[tuple[str, int], str] = {}
        self._uuid = 0
        self._tid = 10_000  # thread ids apart from the PUs' process ids (1, 2, ...)
        self._window_us = window_ms * 1000
        self._step_us = max(self._window_us // SAMPLES_PER_WINDOW, 1)
        self._next_sample_us = 0
        self._last_t_us = 0
        self.summary = ExportSummary()
        self._add(pk.first_packet())
        self._handlers = {
            State: self._state,
            Svc: self._svc,
            BufAlloc: self._alloc,
            BufFree: self._free,
            MsgSend: self._send,
            MsgReceive: self._receive,
            Fault: self._fault,
            Proc: self._proc_event,
            RunEnd: self._run_end,
        }

    # -- the pass -------------------------------------------------------------------

    def feed(self, batch: Iterable[Event]) -> None:
        """Take events in ``seq`` order (a list at a time is fastest)."""
        handlers = self._handlers
        n, t = 0, self._last_t_us
        for event in batch:
            n += 1
            t = event.t
            if t >= self._next_sample_us:
                self._sample_until(t)
            handler = handlers.get(type(event))
            if handler is not None:
                handler(event)  # type: ignore[operator]
        self.summary.events += n
        self._last_t_us = max(self._last_t_us, t)
        if len(self._buf) >= FLUSH_EVERY:
            self.flush()

    def marks(self, marks: Iterable[Mark]) -> None:
        """Draw ``marks`` (e.g. the verifier's violations) as instants."""
        for m in marks:
            track = self._track_of(m.pu, m.pid)
            self._add(self._p.instant(_ns(m.t_us), track, m.name))
            self.summary.instants += 1

    def finish(self, t_end_us: int | None = None) -> ExportSummary:
        """Close what is still open at ``t_end_us`` (default: the last event's time)."""
        t_end = self._last_t_us if t_end_us is None else max(t_end_us, self._last_t_us)
        for proc in self._procs.values():
            if proc.start_us is not None:
                self._close(proc, t_end, "running")
        self._sample_until(t_end)
        if t_end > self._next_sample_us - self._step_us:
            for pu in self._pus.values():
                self._sample(pu, t_end)
        self.flush()
        return self.summary

    def flush(self) -> None:
        """Write the packets gathered so far."""
        if self._buf:
            self.summary.packets += len(self._buf)
            self._out.write(b"".join(self._buf))
            self._buf.clear()

    # -- tracks ---------------------------------------------------------------------

    def _new_uuid(self) -> int:
        self._uuid += 1
        return self._uuid

    def _pu(self, name: str) -> _PU:
        pu = self._pus.get(name)
        if pu is None:
            track, pid = self._new_uuid(), len(self._pus) + 1
            self._add(pk.process_track(track, pid, name))
            buffers, occupancy = self._new_uuid(), self._new_uuid()
            self._add(pk.counter_track(buffers, track, f"{name} buffers", unit_bytes=True))
            self._add(pk.counter_track(occupancy, track, f"{name} occupancy", unit_bytes=False))
            pu = self._pus[name] = _PU(track, pid, buffers, occupancy)
            self.summary.process_tracks += 1
            self.summary.counter_tracks += 2
        return pu

    def _proc(self, pu_name: str, pid: int) -> _Proc:
        key = (pu_name, pid)
        proc = self._procs.get(key)
        if proc is None:
            pu = self._pu(pu_name)
            track = self._new_uuid()
            self._tid += 1
            name = f"{self._names.get(key, f'#{pid}')} (pid {pid})"
            self._add(pk.thread_track(track, pu.pid, self._tid, name))
            proc = self._procs[key] = _Proc(track, pu)
            self.summary.thread_tracks += 1
        return proc

    def _track_of(self, pu: str, pid: int | None) -> int:
        """The thread track of a process; the PU's own track for RCS (pid 0) or none."""
        if pid is None or pid == 0:
            return self._pu(pu).track
        return self._proc(pu, pid).track

    # -- events ---------------------------------------------------------------------

    def _proc_event(self, ev: Proc) -> None:
        self._names[(ev.pu, ev.pid)] = ev.name
        self._proc(ev.pu, ev.pid)

    def _state(self, ev: State) -> None:
        proc = self._proc(ev.pu, ev.pid)
        if ev.to == RUNNING and proc.start_us is None:
            proc.start_us = ev.t
            proc.last_svc = None
            pu = proc.pu
            if not pu.running:
                pu.since_us = ev.t
            pu.running += 1
        elif ev.from_ == RUNNING and ev.to != RUNNING and proc.start_us is not None:
            how = proc.last_svc if ev.cause == "wait" and proc.last_svc else ev.cause
            self._close(proc, ev.t, how)

    def _close(self, proc: _Proc, t_us: int, name: str) -> None:
        start = proc.start_us
        assert start is not None
        add, p, track = self._add, self._p, proc.track
        add(p.slice_begin(_ns(start), track, name))
        add(p.slice_end(_ns(max(t_us, start)), track))
        proc.start_us = None
        pu = proc.pu
        pu.running -= 1
        if not pu.running:
            pu.busy_us += t_us - pu.since_us
        s = self.summary
        s.slices += 1
        s.slice_names[name] = s.slice_names.get(name, 0) + 1

    def _svc(self, ev: Svc) -> None:
        self._proc(ev.pu, ev.pid).last_svc = ev.svc

    def _alloc(self, ev: BufAlloc) -> None:
        pu = self._pu(ev.pu)
        old = pu.sizes.get(ev.buf)
        if old is not None:
            pu.used -= old  # a buffer allocated twice (the verifier says so): counted once
        pu.sizes[ev.buf] = ev.size
        pu.used += ev.size
        self._add(self._p.count(_ns(ev.t), pu.buffers, pu.used))

    def _free(self, ev: BufFree) -> None:
        pu = self._pu(ev.pu)
        pu.used -= pu.sizes.pop(ev.buf, 0)
        self._add(self._p.count(_ns(ev.t), pu.buffers, pu.used))

    def _send(self, ev: MsgSend) -> None:
        track = self._track_of(ev.src_pu, ev.src_pid)
        key = "<>" if ev.key is None else f"<{ev.key}>"
        flow = _flow(ev.msg)
        self._add(self._p.flow_start(_ns(ev.t), track, f"send {key}", flow))
        self.summary.flows += 1

    def _receive(self, ev: MsgReceive) -> None:
        track = self._track_of(ev.pu, ev.pid)
        self._add(self._p.flow_end(_ns(ev.t), track, "receive", _flow(ev.msg)))
        self.summary.flows_ended += 1

    def _fault(self, ev: Fault) -> None:
        proc = self._proc(ev.pu, ev.pid)
        if proc.start_us is not None:
            self._close(proc, ev.t, "fault")
        self._add(self._p.instant(_ns(ev.t), proc.track, f"fault: {ev.error}"))
        self.summary.instants += 1

    def _run_end(self, ev: RunEnd) -> None:
        self._last_t_us = max(ev.t, ev.t_end)

    # -- occupancy --------------------------------------------------------------------

    def _sample_until(self, t_us: int) -> None:
        """Occupancy samples at every step up to ``t_us``, bounded by the events.

        No event falls between the samples of one call (each PU's busy state holds
        throughout), so past the first window every sample has the same value: the
        window's samples and the last one are written, those in between skipped, as
        the replay does (``t`` may be up to 2**64 - 1).
        """
        ts, step = self._next_sample_us, self._step_us
        steady = ts + SAMPLES_PER_WINDOW * step  # from here on, each window lies in the gap
        last = ts + (t_us - ts) // step * step  # the last sample due
        if last > steady + step:
            self._sample_steps(ts, steady)
            for pu in self._pus.values():  # the window behind ``last``, as if sampled
                pu.history.clear()
                start = last - SAMPLES_PER_WINDOW * step
                pu.history.extend((x, pu.busy_at(x)) for x in range(start, last, step))
            ts = last
        self._next_sample_us = self._sample_steps(ts, t_us)

    def _sample_steps(self, ts: int, t_us: int) -> int:
        """A sample every step from ``ts`` up to ``t_us``; the next sample's time."""
        step = self._step_us
        while ts <= t_us:
            for pu in self._pus.values():
                self._sample(pu, ts)
            ts += step
        return ts

    def _sample(self, pu: _PU, ts: int) -> None:
        busy, history = pu.busy_at(ts), pu.history
        t0, busy0 = history[0] if history else (0, 0)
        span = ts - t0
        share = 100.0 * (busy - busy0) / span if span > 0 else 0.0
        self._add(self._p.level(_ns(ts), pu.occupancy, share))
        history.append((ts, busy))


def _ns(t_us: int) -> int:
    """A virtual time as a Perfetto timestamp (ns; u64, so clamped)."""
    return min(max(t_us * _NS, 0), _U64)


def _flow(msg: int) -> int:
    """A message's flow id: its id + 1 (Perfetto's flow ids are non-zero u64)."""
    return ((msg + 1) & _U64) or 1


def export_perfetto(
    log_path: str | os.PathLike[str],
    out: BinaryIO,
    *,
    marks: Iterable[Mark] = (),
    window_ms: int = 1000,
) -> ExportSummary:
    """Write the Perfetto trace of the log at ``log_path`` to ``out``, in one pass."""
    exporter = PerfettoExport(out, window_ms=window_ms)
    with open_log(log_path) as log:
        for batch in log.event_batches():
            exporter.feed(batch)
        exporter.marks(marks)
        summary = exporter.finish()
        summary.complete = log.complete
        summary.problem = log.problem
    return summary
