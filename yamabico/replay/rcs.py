"""The kernel's side of the replay: per-PU occupancy and buffers, per-process state tracks.

* ``/rcs/<pu>/occupancy``: the busy fraction of the PU over a sliding window
  (default 1 s, as the verifier's ``occupancy-under-100``), sampled every tenth of
  a window. "The total of each process's occupation rate should be less than
  100 % of the time of the processor."
* ``/rcs/<pu>/buffers``: bytes of the PU's pool in use. "Each message buffer is
  allocated by RCS if requested, and it is freed after the message is processed
  by the receiver."
* ``/rcs/<pu>/<process>/state``: one track per process. "Each process takes one
  of the following three states": as a :class:`rerun.StateChange` lane (the
  task-timeline view) and as a level (running 2, active 1, wait 0; a faulted
  process, never scheduled again, -1) for time-series plots.

Everything is computed from the trace alone, with the states as the trace
reports them; a trace that breaks the rules still replays (the verifier says
what is wrong with it).
"""

from __future__ import annotations

from collections import deque
from typing import Any, Final

import numpy as np
import rerun as rr

from yamabico.replay.columns import Recorder, Track, scalars, utf8
from yamabico.replay.names import ProcessTable, pu_entity
from yamabico.trace.events import (
    ACTIVE,
    RUNNING,
    WAIT,
    Address,
    BufAlloc,
    BufFree,
    Fault,
    Proc,
    State,
)

FAULT: Final = "fault"
#: The level of each state on the ``state`` time series.
LEVELS: Final = {RUNNING: 2.0, ACTIVE: 1.0, WAIT: 0.0, FAULT: -1.0}
#: Colours of the state lanes (RGBA): running green, active amber, wait grey, fault red.
STATE_COLORS: Final = {
    RUNNING: 0x3FB950FF,
    ACTIVE: 0xD29922FF,
    WAIT: 0x6E7681FF,
    FAULT: 0xF85149FF,
}
#: Occupancy samples per window.
SAMPLES_PER_WINDOW: Final = 10

_level = LEVELS.get
_NAN: Final = float("nan")


def _state_columns(values: list[list[Any]]) -> list[Any]:
    levels = np.asarray(values[1], dtype=np.float64)
    return [*rr.StateChange.columns(state=utf8(values[0])), *rr.Scalars.columns(scalars=levels)]


class _PU:
    """Busy time and pool use of one PU, as the trace tells them."""

    __slots__ = (
        "buffers",
        "buffers_add",
        "busy_us",
        "history",
        "occupancy",
        "occupancy_add",
        "running",
        "since_us",
        "used",
    )

    def __init__(self, recorder: Recorder, pu: str, history: int) -> None:
        base = pu_entity(pu)
        self.occupancy = Track(recorder, f"{base}/occupancy", scalars, 3)
        self.buffers = Track(recorder, f"{base}/buffers", scalars, 3)
        self.buffers_add = self.buffers.flat.extend
        self.occupancy_add = self.occupancy.flat.extend
        self.busy_us = 0  # busy time up to since_us
        self.since_us = 0
        self.running = 0  # processes the trace says are running (1 when the rules hold)
        self.used = 0  # pool bytes in use
        # (t_us, busy time up to t_us) at the last samples: the window's left edge.
        self.history: deque[tuple[int, int]] = deque([(0, 0)], maxlen=history)

    def busy_at(self, t_us: int) -> int:
        return self.busy_us + (t_us - self.since_us if self.running else 0)

    def start(self, t_us: int) -> None:
        if not self.running:
            self.since_us = t_us
        self.running += 1

    def stop(self, t_us: int) -> None:
        if self.running == 1:
            self.busy_us += t_us - self.since_us
            self.since_us = t_us
        self.running = max(self.running - 1, 0)


class _Proc:
    """One process's state as the trace reports it, and its track."""

    __slots__ = ("add", "pu", "state")

    def __init__(self, pu: _PU, track: Track) -> None:
        self.pu = pu
        self.add = track.flat.extend
        self.state: str | None = None


class RcsTracks:
    """Builds the per-PU and per-process tracks from kernel events, in one pass."""

    def __init__(self, recorder: Recorder, procs: ProcessTable, *, window_us: int) -> None:
        self._recorder = recorder
        self._procs = procs
        self.window_us = max(window_us, SAMPLES_PER_WINDOW)
        self.step_us = self.window_us // SAMPLES_PER_WINDOW
        self.next_sample_us = self.step_us
        # The left edge of the window is the sample SAMPLES_PER_WINDOW steps back.
        self._history = SAMPLES_PER_WINDOW
        self._pus: dict[str, _PU] = {}
        self._proc: dict[Address, _Proc] = {}
        self._bufs: dict[int, tuple[_PU, int]] = {}

    # -- events ------------------------------------------------------------------

    def on_proc(self, ev: Proc) -> None:
        """Open the state track of a declared process."""
        self._get(ev.pu, ev.pid)

    def on_state(self, ev: State) -> None:
        """A state transition: the lane, the level and the PU's busy time."""
        # (the commonest event: _PU.start and _PU.stop are written out here)
        p = self._proc.get((ev.pu, ev.pid)) or self._get(ev.pu, ev.pid)
        before = p.state
        to = ev.to
        t = ev.t
        if before == RUNNING:
            if to != RUNNING:
                pu = p.pu
                running = pu.running
                if running == 1:
                    pu.busy_us += t - pu.since_us
                    pu.since_us = t
                pu.running = running - 1 if running > 0 else 0
        elif before == FAULT:
            return  # "never scheduled again": a later transition is the verifier's business
        elif to == RUNNING:
            pu = p.pu
            if not pu.running:
                pu.since_us = t
            pu.running += 1
        p.state = to
        p.add((t, ev.seq, to, _level(to, _NAN)))

    def on_fault(self, ev: Fault) -> None:
        """A faulted process leaves the processor for good."""
        p = self._get(ev.pu, ev.pid)
        if p.state == RUNNING:
            p.pu.stop(ev.t)
        p.state = FAULT
        p.add((ev.t, ev.seq, FAULT, LEVELS[FAULT]))

    def on_buf_alloc(self, ev: BufAlloc) -> None:
        """Bytes taken from the PU's pool."""
        pu = self._pus.get(ev.pu) or self._pu(ev.pu)
        size = ev.size
        self._bufs[ev.buf] = (pu, size)
        used = pu.used = pu.used + size
        pu.buffers_add((ev.t, ev.seq, used))

    def on_buf_free(self, ev: BufFree) -> None:
        """Bytes given back to the pool they came from."""
        held = self._bufs.pop(ev.buf, None)
        if held is None:
            return  # a free of an unknown buffer: buffers-freed reports it
        pu = held[0]
        used = pu.used = pu.used - held[1]
        pu.buffers_add((ev.t, ev.seq, used))

    # -- occupancy -----------------------------------------------------------------

    def sample_until(self, t_us: int, seq: int) -> None:
        """Emit the occupancy samples due at or before ``t_us`` (``seq``: the last event).

        No event happens between the samples of one call, so each PU's busy state is
        the same throughout: once a whole window has passed, every later sample has
        the same value. A call emits that window's samples and the last one due, and
        skips those in between: the samples, like the rest of the replay, are bounded
        by the events, not by the span of virtual time (``t`` may be up to 2**64 - 1).
        """
        step = self.step_us
        ts = self.next_sample_us
        pus = self._pus.values()
        steady = ts + SAMPLES_PER_WINDOW * step  # from here on, each window lies in the gap
        last = ts + (t_us - ts) // step * step  # the last sample due
        if last > steady + step:
            self._sample_steps(ts, steady, seq)
            ts = last - self._history * step
            for pu in pus:  # the window behind ``last``, as the skipped samples left it
                pu.history.clear()
                pu.history.extend((x, pu.busy_at(x)) for x in range(ts, last, step))
            ts = last
        self.next_sample_us = self._sample_steps(ts, t_us, seq)

    def _sample_steps(self, ts: int, t_us: int, seq: int) -> int:
        """Emit a sample every step from ``ts`` up to ``t_us``; the next sample's time."""
        step = self.step_us
        pus = self._pus.values()
        while ts <= t_us:
            for pu in pus:  # (_sample written out: it runs for every PU every step)
                busy = pu.busy_us + (ts - pu.since_us if pu.running else 0)
                history = pu.history
                t0, busy0 = history[0]
                span = ts - t0
                pu.occupancy_add((ts, seq, (busy - busy0) / span if span > 0 else 0.0))
                history.append((ts, busy))
            ts += step
        return ts

    def finish(self, t_end_us: int, seq: int) -> None:
        """Close the run: the last samples, including one at the end time."""
        self.sample_until(t_end_us, seq)
        last = self.next_sample_us - self.step_us
        if t_end_us > last:
            for pu in self._pus.values():
                self._sample(pu, t_end_us, seq)

    @staticmethod
    def _sample(pu: _PU, ts: int, seq: int) -> None:
        busy = pu.busy_at(ts)
        history = pu.history
        t0, busy0 = history[0]
        span = ts - t0
        pu.occupancy_add((ts, seq, (busy - busy0) / span if span > 0 else 0.0))
        history.append((ts, busy))

    # -- tracks --------------------------------------------------------------------

    def _pu(self, name: str) -> _PU:
        pu = self._pus.get(name)
        if pu is None:
            self._procs.see_pu(name)
            pu = self._pus[name] = _PU(self._recorder, name, self._history)
        return pu

    def _get(self, pu: str, pid: int) -> _Proc:
        address = (pu, pid)
        p = self._proc.get(address)
        if p is None:
            entity = f"{self._procs.entity(pu, pid)}/state"
            p = self._proc[address] = _Proc(
                self._pu(pu), Track(self._recorder, entity, _state_columns, 4)
            )
            self._recorder.log_static(
                entity,
                rr.StateConfiguration(
                    values=list(STATE_COLORS),
                    labels=list(STATE_COLORS),
                    colors=np.asarray(list(STATE_COLORS.values()), dtype=np.uint32),
                ),
            )
        return p
