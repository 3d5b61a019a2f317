"""Feed a log's records to every property's monitor, in one pass, incrementally.

:class:`PropsChecker` takes kernel events and ``/sim/*`` samples one at a time (or
as :meth:`~yamabico.trace.reader.LogReader.records` yields them), advances the
log's clock for the deadlines before each, and hands each record only to the
monitors that name its topic. A record no property reads costs a dict lookup.
The same object serves ``verify`` (a whole log), ``record`` (online, event by
event, with ``on_violation`` to stop the run) and the fuzzer's in-memory audit.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

import msgspec

from yamabico.props import language as L
from yamabico.props import topics
from yamabico.props.compiler import referenced_fields
from yamabico.props.monitors import Monitor
from yamabico.props.report import Point, Report, Witness
from yamabico.trace.events import EVENT_TYPES, Event

_TAGS: dict[type, str] = {cls: cls.__struct_config__.tag for cls in EVENT_TYPES}  # type: ignore[misc]


def _pid_of(cls: type) -> Callable[[Any], int | None]:
    """A witness's pid of an event: its ``pid``, else its ``src_pid``, else None."""
    names = {f.name for f in msgspec.structs.fields(cls)}
    for attr in ("pid", "src_pid"):
        if attr in names:
            return operator.attrgetter(attr)
    return lambda ev: None


_PID: dict[type, Callable[[Any], int | None]] = {cls: _pid_of(cls) for cls in EVENT_TYPES}
_NO_FIELDS: dict[str, Any] = {}


class PropsChecker:
    """Checks properties over a stream of records; :meth:`report` gives the verdicts."""

    def __init__(
        self,
        props: Sequence[L.Property],
        on_violation: Callable[[Witness], None] | None = None,
    ) -> None:
        self.monitors = [Monitor(p, on_violation) for p in props]
        self._by_topic: dict[str, list[Monitor]] = {}
        for m in self.monitors:
            for topic in sorted(m.topics):
                self._by_topic.setdefault(topic, []).append(m)
        self._index = {topic: _Index(topic, ms) for topic, ms in self._by_topic.items()}
        self._seen: set[str] = set()
        fields = {f for p in props for f in referenced_fields(p)}
        wanted = set(self._by_topic)
        join = bool(wanted & (topics.MESSAGE_KINDS - {"msg_send"}))
        pose = any(t == "/sim/pose" and f in topics.POSE_DERIVED for t, f in fields)
        # Only the fields some predicate reads are built (a message's args only when read).
        read: dict[str, set[str]] = {}
        for t, f in fields:
            read.setdefault(t, set()).add(f)
        self.context = topics.Context(
            join=join,
            pose_derived=pose,
            fields={t: frozenset(fs) for t, fs in read.items() if t in topics.KERNEL_FIELDS},
        )
        #: Kernel kinds whose field dicts are built (msg_send too, to join later events).
        self._kinds = {t for t in wanted if t in topics.KERNEL_FIELDS}
        if join:
            self._kinds.add("msg_send")
        #: Event classes :meth:`event` must see: the read ones, ``proc`` (names) and
        #: ``run_end`` (the end).
        self._wanted_types = frozenset(
            cls for cls, kind in _TAGS.items() if kind in self._kinds | {"proc", "run_end"}
        )
        self._passing_types = frozenset(set(_TAGS) - self._wanted_types)
        #: ``/sim/*`` channels to read from a log (``/sim/world`` for the walls).
        self.sim_topics = frozenset(
            {t for t in wanted if t in topics.SIM_FIELDS} | ({"/sim/world"} if pose else set())
        )
        self._deadline_monitors = [m for m in self.monitors if m.kind in (L.RESPONSE, L.EXISTENCE)]
        self._next_deadline: int | None = None
        self._started = False
        self.events = 0
        self.t_end: int | None = None
        self._last_t = 0

    # -- feeding -----------------------------------------------------------

    def feed(self, records: Iterable[Event | tuple[str, int, Any]]) -> None:
        """Take kernel events and ``(topic, t_us, obj)`` samples, in log order.

        :meth:`tee`'s loop without passing the events on: this loop is where a log's
        million events go by, and a generator's switch per event is a tenth of it.
        """
        passing = self._passing_types
        event, sample = self.event, self.sample
        skipped = 0
        last: Event | None = None
        # Before the first record every one is handled (it starts the monitors): -1.
        nd = self._next_deadline if self._started else -1
        for r in records:
            cls = type(r)
            if cls in passing:  # no property reads it: only the clock, if a deadline is due
                if nd is None or r.t <= nd:  # type: ignore[union-attr]
                    skipped += 1
                    last = r  # type: ignore[assignment]
                    continue
            elif cls is tuple:
                if last is not None:
                    self.context.last_seq = last.seq
                sample(*r)  # type: ignore[misc]
                last = None
                nd = self._next_deadline
                continue
            event(r)  # type: ignore[arg-type]
            last = None
            nd = self._next_deadline
        self.events += skipped
        if last is not None:
            self.context.last_seq = last.seq
            self._last_t = max(self._last_t, last.t)

    def tee(self, records: Iterable[Event | tuple[str, int, Any]]) -> Iterator[Event]:
        """Check ``records`` and pass their kernel events on (to the verifier, in one read).

        An event no property reads is only counted, and looked at for its time when a
        deadline is due: this loop is where a log's million events go by.
        """
        wanted = self._wanted_types
        event, sample = self.event, self.sample
        skipped = 0
        last: Event | None = None
        for r in records:
            cls = type(r)
            if cls is tuple:
                if last is not None:
                    self.context.last_seq = last.seq
                    last = None
                sample(*r)  # type: ignore[misc]
                continue
            if cls in wanted:
                event(r)  # type: ignore[arg-type]
                last = None
            else:
                nd = self._next_deadline
                if (nd is not None and r.t > nd) or not self._started:  # type: ignore[union-attr]
                    event(r)  # type: ignore[arg-type]
                    last = None
                else:
                    skipped += 1
                    last = r  # type: ignore[assignment]
            yield r  # type: ignore[misc]
        self.events += skipped
        if last is not None:
            self.context.last_seq = last.seq
            self._last_t = max(self._last_t, last.t)

    def _start(self, pt: Point) -> None:
        self._started = True
        for m in self.monitors:
            m.start(pt)  # a scope that opens here may set a deadline (some E within T)
            d = m.next_deadline
            if d is not None and (self._next_deadline is None or d < self._next_deadline):
                self._next_deadline = d

    def _expire(self, t: int) -> None:
        nxt: int | None = None
        for m in self._deadline_monitors:
            d = m.next_deadline
            if d is not None and d < t:
                m.expire(t)
                d = m.next_deadline
            if d is not None and (nxt is None or d < nxt):
                nxt = d
        self._next_deadline = nxt

    def _dispatch(
        self, entries: list[tuple[Monitor, int]], topic: str, rec: dict[str, Any], pt: Point
    ) -> None:
        for m, roles in entries:
            if roles & m.live:
                m.on(topic, rec, pt)
                d = m.next_deadline
                if d is not None and (self._next_deadline is None or d < self._next_deadline):
                    self._next_deadline = d

    def event(self, ev: Event) -> None:
        """One kernel event."""
        self.events += 1
        cls = type(ev)
        kind = _TAGS[cls]
        ctx = self.context
        if kind == "proc":
            ctx.note_proc(ev)  # type: ignore[arg-type]
        elif kind == "run_end":
            self.t_end = ev.t_end  # type: ignore[union-attr]
        t = ev.t
        seq = ev.seq
        ctx.last_seq = seq
        if not self._started:
            self._start(Point(seq, t, ev.pu, _PID[cls](ev)))
        nd = self._next_deadline
        if nd is not None and t > nd:
            self._expire(t)
        self._last_t = t
        if kind not in self._kinds:
            return
        self._seen.add(kind)
        index = self._index.get(kind)
        if kind in topics.MESSAGE_KINDS:
            sent = ctx.message_head(ev, kind)
            if index is None:
                return
            if index.by_head:
                # Which monitors the message concerns is told by its head fields (names,
                # key): the rest of its fields are made only for the few it concerns now.
                if sent is None:
                    entries = index.select(_NO_FIELDS)
                else:
                    answers = sent[1]  # per head (sender, receiver, key, names of now)
                    known: list[tuple[Monitor, int]] | None = answers.get(kind)
                    if known is None:
                        known = answers[kind] = index.select(sent[0])
                    entries = known
                for m, roles in entries:
                    if roles & m.live:
                        rec = ctx.message_rec(ev, kind, sent)
                        self._dispatch(entries, kind, rec, Point(seq, t, ev.pu, _PID[cls](ev)))
                        break
                return
            rec = ctx.message_rec(ev, kind, sent)
        elif index is None:
            return
        else:
            rec = ctx.lean(ev, kind)
        entries = index.select(rec)
        for m, roles in entries:
            if roles & m.live:  # most events concern no monitor now: no point to make
                self._dispatch(entries, kind, rec, Point(seq, t, ev.pu, _PID[cls](ev)))
                break

    def sample(self, topic: str, t_us: int, obj: Any) -> None:
        """One ``/sim/*`` sample recorded at ``t_us``."""
        if topic not in self.sim_topics:
            return
        ctx = self.context
        pt = Point(ctx.last_seq, t_us, "sim", None)
        if not self._started:
            self._start(pt)
        nd = self._next_deadline
        if nd is not None and t_us > nd:
            self._expire(t_us)
        self._last_t = t_us
        rec = ctx.sample(topic, t_us, obj)
        self._seen.add(topic)
        index = self._index.get(topic)
        if index is not None:
            self._dispatch(index.select(rec), topic, rec, pt)

    def report_after(self, records: Iterable[Event | tuple[str, int, Any]]) -> Report:
        """Feed ``records``, then :meth:`report`."""
        self.feed(records)
        return self.report()

    # -- the end -----------------------------------------------------------

    def report(self, *, complete: bool | None = None, problem: str | None = None) -> Report:
        """The verdicts; ``complete`` defaults to whether ``run_end`` was seen."""
        whole = self.t_end is not None if complete is None else complete
        t_end = self.t_end if self.t_end is not None else self._last_t
        seen = frozenset(self._seen)
        results = [m.finish(t_end, whole, seen) for m in self.monitors]
        if not whole and problem is None:
            problem = "the log does not end with run_end"
        return Report(results, self.events, whole, problem)


#: Value tuples an index remembers its answer for; beyond, it works each one out.
_CACHE_MAX = 4096


class _Index:
    """Which monitors of one topic an event can concern, and in which roles, by the
    values it has.

    A matcher that requires some ``field = "text"`` (a ``dst_name = "CD"``) can match
    only the events with that value; the others can match every event of the topic.
    :meth:`select` gives, for an event, each monitor one of whose matchers it can
    match, with the roles (:data:`~yamabico.props.monitors.ACTIVATOR`, ...) of those
    matchers, in the monitors' order; the checker shows the event to a monitor only
    if one of those roles is :attr:`~yamabico.props.monitors.Monitor.live`.
    """

    def __init__(self, topic: str, monitors: list[Monitor]) -> None:
        self.monitors = monitors
        #: Per monitor, the roles of its matchers that can match any event of the topic.
        self.always: list[int] = [0] * len(monitors)
        #: ``(field, "text")`` -> (monitor's position, roles) of the matchers requiring it.
        self.by_value: dict[tuple[str, str], list[tuple[int, int]]] = {}
        fields: list[str] = []
        for i, m in enumerate(monitors):
            for matcher, role in m.role_matchers():
                if matcher.topic != topic:
                    continue
                key = matcher.key
                if key is None:
                    self.always[i] |= role
                    continue
                self.by_value.setdefault(key, []).append((i, role))
                if key[0] not in fields:
                    fields.append(key[0])
        self.fields = tuple(fields)
        #: Whether a message's head fields (names, key) hold every field the index reads.
        self.by_head = set(fields) <= topics.HEAD_FIELDS
        self._every = self._entries([0] * len(monitors))
        #: The answer per tuple of the fields' values (process names, commands: few).
        self._cache: dict[Any, list[tuple[Monitor, int]]] = {}

    def _entries(self, masks: list[int]) -> list[tuple[Monitor, int]]:
        return [
            (m, mask | always)
            for m, mask, always in zip(self.monitors, masks, self.always, strict=True)
            if mask | always
        ]

    def select(self, rec: dict[str, Any]) -> list[tuple[Monitor, int]]:
        """The monitors ``rec`` can concern, each with the roles it can play for it."""
        if not self.fields:
            return self._every
        try:
            values = tuple(map(rec.get, self.fields))
            found = self._cache.get(values)
        except TypeError:  # a value that cannot be hashed (a list): no string, not cached
            return self._select(rec)
        if found is None:
            found = self._select(rec)
            if len(self._cache) < _CACHE_MAX:
                self._cache[values] = found
        return found

    def _select(self, rec: dict[str, Any]) -> list[tuple[Monitor, int]]:
        masks = [0] * len(self.monitors)
        for f in self.fields:
            value = rec.get(f)
            if isinstance(value, str):
                for i, role in self.by_value.get((f, value), ()):
                    masks[i] |= role
        return self._entries(masks)
