"""The one streaming pass: kernel events and ``/sim/*`` messages merged on one clock.

Discussion: the pass reads one stream of *records*, kernel events and the
simulator's ``(topic, t_us, obj)`` messages, in the order they were written
(:meth:`yamabico.trace.reader.LogReader.records`: the file is read once; or
:func:`merge` of an in-memory trace and its messages). Events and messages are
merged by virtual time: a message at ``t`` is taken after every event with a
time up to ``t``, and its rows carry the ``seq`` of the last such event, so that
stepping through ``seq`` moves the robot with the kernel. A message is therefore
held back until the first event later than it (the simulator writes its message
of time ``t`` among the kernel's events of time ``t``); messages are taken in the
order written, and one written after later events goes with the next event.

The pass is a generator: every so many events it sends the rows gathered so far
and yields the events of the kinds its consumer asked for (the verifier wants
all of them, the graph builder a few), so that a consumer audits the very same
pass, in constant memory. Handing over lists rather than one event at a time
keeps the loop free of a generator switch per event.

A log cut short ends the pass where it ends: what was read is replayed, and
:attr:`Timeline.problem` says why it stopped. A log that cannot be read (a
malformed event, a corrupt chunk) is refused as every command refuses it: the
reader's :class:`~yamabico.errors.NotALogError` goes up to the caller (exit 2).
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterable, Iterator
from typing import Any, Final, TypeAlias, cast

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
#: What the pass reads: a kernel event or a channel message.
Record: TypeAlias = Event | ChannelMessage

#: Every track's rows are sent every 2**16 events (a mask of the event count), so
#: memory is bounded by that many events' rows whatever the length of the log.
_CHECK_EVERY: Final = (1 << 16) - 1
#: Later than any virtual time.
_NEVER: Final = 1 << 63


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

    def tap(self, records: Iterable[Record], keep: Collection[type] = ()) -> Iterator[list[Event]]:
        """Record every event and message; yield, in batches, the events of the kinds in ``keep``.

        The first and the last event are yielded whatever their kind, so that a
        consumer of a few kinds still sees when the run starts and ends.
        """
        table = self._table
        rcs = self.rcs
        pending: list[ChannelMessage] = []  # messages waiting for a later event
        kept: list[Event] = []
        last: Event | None = None
        due = -_NEVER  # the time from which an event has more to do than its handler
        count = 0
        mask = _CHECK_EVERY
        more = iter(records).__next__
        try:
            while True:
                try:
                    rec = more()
                except StopIteration:
                    break
                kind = type(rec)
                if kind is tuple:
                    msg = cast(ChannelMessage, rec)
                    pending.append(msg)  # (taken in the order written, at the next event)
                    if msg[1] < due:
                        due = msg[1] + 1
                    continue
                ev: Any = rec
                t = ev.t
                if t >= due:
                    if last is None and kind not in keep:
                        kept.append(ev)  # the first event, whatever its kind
                    if t >= rcs.next_sample_us:
                        rcs.sample_until(t, last.seq if last is not None else 0)
                    if pending and pending[0][1] < t:
                        self._take(pending, t, last)
                    due = rcs.next_sample_us
                    if pending and pending[0][1] < due:
                        due = pending[0][1] + 1
                table[kind](ev)
                last = ev
                count += 1
                if kind in keep:
                    kept.append(ev)
                if not count & mask:
                    self.recorder.flush_all()
                    batch, kept = kept, []
                    yield batch
        finally:
            self.events += count
            self.last = last
        self._take(pending, _NEVER, last)  # the simulator's messages after the last event
        if last is not None and count > 1 and type(last) not in keep:
            kept.append(last)
        if kept:
            yield kept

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

    def merge(
        self, events: Iterable[Event], channels: Iterable[ChannelMessage]
    ) -> Iterator[Record]:
        """One stream of ``events`` (in ``seq`` order) and ``channels`` (in time order).

        Each message comes before the first event later than it. When the channels
        fail, the events go on (:attr:`problem` says why the messages stopped); when
        the events fail, the messages left come first, then the failure.
        """
        chan = self._guard_channels(channels)
        pending = next(chan, None)
        try:
            for ev in events:
                t = ev.t
                while pending is not None and pending[1] < t:
                    yield pending
                    pending = next(chan, None)
                yield ev
        except YamabicoError:
            while pending is not None:
                yield pending
                pending = next(chan, None)
            raise
        while pending is not None:
            yield pending
            pending = next(chan, None)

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

    def _take(self, pending: list[ChannelMessage], t: int, last: Event | None) -> None:
        """Take the held-back messages earlier than ``t``, in the order they came."""
        seq = last.seq if last is not None else 0
        on_message = self.world.on_message
        n = 0
        for topic, t_us, obj in pending:
            if t_us >= t:
                break
            on_message(topic, t_us, seq, obj if isinstance(obj, dict) else _builtins(obj))
            n += 1
        self.messages += n
        del pending[:n]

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
