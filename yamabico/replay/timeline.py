"""The one streaming pass: kernel events and ``/sim/*`` messages merged on one clock.

Discussion: the events (in ``seq`` order) and the simulator's messages (in time
order) are two streams of one run. They are merged by virtual time: a message
at ``t`` is taken after every event with a time up to ``t``, and its rows carry
the ``seq`` of the last such event, so that stepping through ``seq`` moves the
robot with the kernel. The pass is a generator that yields each event once it
has been turned into rows, so a consumer (the verifier, the graph builder) audits
the very same pass: the log is read once, in constant memory.

A source that fails in the middle (a truncated or corrupt log) ends the pass
there: what was read is replayed, and :attr:`Timeline.problem` says why it stopped.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import Any, Final

import msgspec

from yamabico.errors import YamabicoError
from yamabico.replay.columns import Recorder
from yamabico.replay.logtext import WARN, RcsLog
from yamabico.replay.names import ProcessTable
from yamabico.replay.rcs import RcsTracks
from yamabico.replay.world import WorldTracks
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

#: One message of a ``/sim/*`` channel: (topic, t_us, decoded JSON object).
ChannelMessage = tuple[str, int, Any]

#: Every track's rows are sent every 2**16 events (a mask of the event count), so
#: memory is bounded by that many events' rows whatever the length of the log.
_CHECK_EVERY: Final = (1 << 16) - 1


class Timeline:
    """Turns a run into columnar rows, one event and one message at a time."""

    def __init__(self, recorder: Recorder, *, window_us: int) -> None:
        self.recorder = recorder
        self.procs = ProcessTable()
        self.rcs = RcsTracks(recorder, self.procs, window_us=window_us)
        self.log = RcsLog(recorder, self.procs)
        self.world = WorldTracks(recorder)
        self.events = 0
        self.messages = 0
        self.last: Event | None = None
        self.end: RunEnd | None = None
        self.problem: str | None = None  # why the source stopped early, if it did
        # Until the first event after the boot's proc events, every kind but Proc goes
        # through _after_boot, which then installs the direct handlers (no check per event).
        self._direct: dict[type, Callable[[Any], None]] = {
            State: self.rcs.on_state,
            Svc: self.log.on_svc,
            MsgSend: self.log.on_send,
            MsgDeliver: self.log.on_deliver,
            MsgReceive: self.log.on_receive,
            BufAlloc: self.rcs.on_buf_alloc,
            BufFree: self.rcs.on_buf_free,
            LinkTx: self.log.on_link_tx,
            LinkRx: self.log.on_link_rx,
            Proc: self._on_proc,
            Fault: self._on_fault,
            RunEnd: self._on_run_end,
        }
        self._table: dict[type, Callable[[Any], None]] = dict.fromkeys(
            self._direct, self._after_boot
        )
        self._table[Proc] = self._on_proc

    def tap(self, events: Iterable[Event], channels: Iterable[ChannelMessage]) -> Iterator[Event]:
        """Record every event and message; yield each event after recording it."""
        chan = self._guard_channels(channels)
        pending = next(chan, None)
        table = self._table
        rcs = self.rcs
        next_sample = rcs.next_sample_us
        last: Event | None = None
        seq = 0
        count = 0
        try:
            for ev in self._guard(events):
                t = ev.t
                if t >= next_sample:
                    rcs.sample_until(t, seq)
                    next_sample = rcs.next_sample_us
                if pending is not None and pending[1] < t:
                    pending = self._messages_before(chan, pending, t, seq)
                table[type(ev)](ev)
                seq = ev.seq
                last = ev
                count += 1
                if not count & _CHECK_EVERY:
                    self.recorder.flush_all()
                yield ev
        finally:
            self.events += count
            self.last = last
        while pending is not None:  # the simulator's messages after the last event
            pending = self._messages_before(chan, pending, 2**63, seq)

    def finish(self) -> None:
        """Close the pass: the last samples, a warning if the log is cut short, send all."""
        self.log.boot_done()  # a log of proc events only
        last = self.last
        seq = last.seq if last is not None else 0
        t_end = last.t if last is not None else 0
        if self.end is not None:
            t_end = max(t_end, self.end.t_end)
        elif self.problem is None:
            self.problem = "the log does not end with run_end: the run did not finish"
        if self.problem is not None:
            where = f"seq {seq}, t = {t_end / 1e6:.6f} s" if last is not None else "no event"
            self.log.line(
                t_end, seq, f"incomplete log, replayed up to {where}: {self.problem}", WARN
            )
        self.rcs.finish(t_end, seq)
        self.recorder.flush_all()

    # -- handlers shared by several tracks ------------------------------------------

    def _after_boot(self, ev: Event) -> None:
        self._table.update(self._direct)  # in place: the pass holds this dict
        self.log.boot_done()
        self.recorder.ensure_attached()  # every PU is known: open the viewer or file now
        self._direct[type(ev)](ev)

    def _on_proc(self, ev: Proc) -> None:
        self.procs.add(ev)
        self.rcs.on_proc(ev)
        self.log.on_proc(ev)

    def _on_fault(self, ev: Fault) -> None:
        self.rcs.on_fault(ev)
        self.log.on_fault(ev)

    def _on_run_end(self, ev: RunEnd) -> None:
        if self.end is None:
            self.end = ev
        self.log.on_run_end(ev)

    # -- the channels ------------------------------------------------------------------

    def _messages_before(
        self, chan: Iterator[ChannelMessage], pending: ChannelMessage | None, t: int, seq: int
    ) -> ChannelMessage | None:
        """Take the messages earlier than ``t``; return the first one not taken."""
        world = self.world
        while pending is not None and pending[1] < t:
            topic, t_us, obj = pending
            if not isinstance(obj, dict):
                obj = _builtins(obj)
            world.on_message(topic, t_us, seq, obj)
            self.messages += 1
            pending = next(chan, None)
        return pending

    def _guard(self, events: Iterable[Event]) -> Iterator[Event]:
        """The events, ending quietly (with :attr:`problem` set) where the source fails."""
        try:
            yield from events
        except YamabicoError as exc:
            self.problem = str(exc)

    def _guard_channels(self, channels: Iterable[ChannelMessage]) -> Iterator[ChannelMessage]:
        try:
            yield from channels
        except YamabicoError as exc:
            if self.problem is None:
                self.problem = f"the simulator's channels stop early: {exc}"


def _builtins(obj: Any) -> Any:
    """A message object as plain JSON values (structs from an in-memory run)."""
    try:
        return msgspec.to_builtins(obj)
    except TypeError:
        return None
