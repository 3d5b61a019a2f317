"""One run of a target under a recording chooser: its choices, footprints and audit.

Discussion: exploration is stateless (as in stateless model checking): every
schedule is a fresh run from the start, steered by a *prefix* of choices; past the
prefix a *fallback* decides (the default for ``dfs``, a seeded draw for ``random``
and ``pct``). The recorder notes each choice point taken and where in the event
list it happened, so that the explorer can compute what each stretch of the run
touched (its *footprint*: the PUs its events name, and ``world`` for devices).

User properties may talk about the simulator's ``/sim/*`` channels (``/sim/pose``'s
clearance to the walls, ...): a target that declares the topics its properties
read is built with an observer that keeps those samples, each placed after the
kernel events emitted before it, so a property is checked on every explored run
as it is on a recorded log.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from yamabico.explore.audit import Snapshot, audit, events_from
from yamabico.explore.trail import final_state, footprints
from yamabico.kernel import Choice, Machine
from yamabico.kernel.choice import ORDER
from yamabico.trace.events import Event
from yamabico.trace.sink import ListSink
from yamabico.verify import Checker

#: How the error of a fault that the scenario itself injected starts (not a finding).
INJECTED = "injected fault"  # yamabico.sim.faults.INJECTED_PREFIX, without importing sim


@dataclass(frozen=True, slots=True)
class Target:
    """What is explored: a name and a function that builds a machine for a sink."""

    name: str
    #: builds the machine for a sink, its chooser installed: (machine, until_us, max_events);
    #: with ``sim_topics``, called with a third argument, the simulator's observer
    build: Callable[..., tuple[Machine, int, int | None]]
    #: user properties (``yamabico.props``) checked on every run beside the invariants
    props: Sequence[Any] = ()
    #: the ``/sim/*`` channels the properties read (the simulator's samples are kept)
    sim_topics: frozenset[str] = frozenset()


@dataclass(slots=True)
class Point:
    """A choice point as it was met in one run."""

    label: str
    kind: str
    options: tuple[str, ...]
    pick: int
    mark: int  # events emitted before it


class Follower(Protocol):
    """What follows a reduced run (the sleep sets), asked at the choice points."""

    def live(self, i: int) -> bool:
        """Whether :meth:`stop` must be asked at point ``i`` (it needs the stretches
        up to point ``i``); when not, the run goes on and ``stop`` would say no."""

    def stop(self, i: int, choice: Choice, footprints: dict[int, frozenset[str]]) -> bool:
        """Whether to cut the run at point ``i`` (already recorded)."""


class Recorder:
    """A chooser that follows ``prefix``, then ``fallback``, and records every point.

    With a ``follower`` (a reduced search), the recorder also notes the footprint of
    each stretch of the run, from one choice point to the next, read off the records
    (``trail.footprints``): at a point where the follower is live, the machine is
    flushed and the stretches so far are read; the rest when the run ends.
    """

    def __init__(
        self,
        prefix: Sequence[int],
        fallback: Callable[[Choice, int], int],
        sink: ListSink,
        follower: Follower | None = None,
    ) -> None:
        self.prefix = prefix
        self.fallback = fallback
        self.sink = sink
        self.points: list[Point] = []
        self.follower = follower
        self.footprints: dict[int, frozenset[str]] = {}  # stretch i: from point i to i+1
        self._scanned = 0  # the sink's batches already read into footprints
        self.machine: Machine | None = None

    def choose(self, choice: Choice) -> int:
        """Follow the prefix, then the fallback; remember the point."""
        points = self.points
        i = len(points)
        n = len(choice.options)
        pick = self.prefix[i] if i < len(self.prefix) else self.fallback(choice, i)
        if not 0 <= pick < n:
            pick = 0
        m = self.machine  # None while the target is built (a fault chosen at power-on)
        points.append(Point(choice.label, choice.kind, choice.options, pick,
                            0 if m is None else m.events_emitted))  # fmt: skip
        follower = self.follower
        if follower is not None and m is not None and follower.live(i):
            m.flush()  # the events so far reach the sink: the stretch before is complete
            self.read_stretches(i)
            if follower.stop(i, choice, self.footprints):
                m.stop("pruned")
        return pick

    def read_stretches(self, upto: int) -> None:
        """The footprints of the stretches not read yet before point ``upto`` (every
        event the sink holds belongs to them)."""
        first = len(self.footprints)
        if first >= upto:
            return
        batches = self.sink.batches()
        marks = [p.mark for p in self.points[first:upto]]
        got = footprints(batches, self._scanned, marks)
        self._scanned = len(batches)
        for k, here in enumerate(got, first):
            point = self.points[k]
            if point.kind == ORDER:
                here.add(point.options[point.pick])
            self.footprints[k] = frozenset(here)


@dataclass(slots=True)
class Outcome:
    """The result of one run."""

    points: list[Point]
    transitions: int  # kernel events
    reason: str
    final_state: str
    failed: tuple[str, ...]
    detail: str = ""
    pruned: bool = False
    #: the footprint of each stretch from a choice point to the next (reduced runs only)
    footprints: dict[int, frozenset[str]] = field(default_factory=dict)
    #: the verifier's state at the marks the caller asked for (run_once's copies_at)
    copies: dict[int, Checker] = field(default_factory=dict)

    @property
    def picks(self) -> tuple[int, ...]:
        """The option taken at each choice point."""
        return tuple(p.pick for p in self.points)

    @property
    def deviations(self) -> tuple[tuple[int, int], ...]:
        """``(position, option)`` of every choice that is not the default."""
        return tuple((i, p.pick) for i, p in enumerate(self.points) if p.pick)

    def footprint(self, i: int) -> frozenset[str]:
        """What the stretch of the run from choice point ``i`` to the next touched."""
        return self.footprints[i]


@dataclass(frozen=True, slots=True)
class Run:
    """What an exploration keeps of one run: plain data, small, picklable.

    A run on a worker process comes back as this (its events stay there); the
    explorer counts it and a failure is shrunk and written from it.
    """

    labels: tuple[str, ...]  # the label of each choice point met, in order
    picks: tuple[int, ...]  # the option taken at each
    transitions: int  # kernel events
    reason: str
    final_state: str
    failed: tuple[str, ...]
    detail: str = ""
    pruned: bool = False

    @classmethod
    def of(cls, out: Outcome) -> Run:
        """The record of an outcome (labels interned: a batch of runs pickles small)."""
        return cls(
            tuple(sys.intern(p.label) for p in out.points),
            out.picks,
            out.transitions,
            out.reason,
            out.final_state,
            out.failed,
            out.detail,
            out.pruned,
        )

    @property
    def deviations(self) -> tuple[tuple[int, int], ...]:
        """``(position, option)`` of every choice that is not the default."""
        return tuple((i, pick) for i, pick in enumerate(self.picks) if pick)


class Samples:
    """The simulator's observer during an explored run: keeps the samples of ``topics``.

    Each sample is noted with the number of kernel events in the sink before it
    (the machine is flushed first), so that :func:`records` puts it where a
    recorded log has it: after the events emitted before it was taken.
    """

    def __init__(self, topics: frozenset[str], sink: ListSink) -> None:
        self.topics = topics
        self.sink = sink
        self.machine: Machine | None = None
        self.taken: list[tuple[int, str, int, Any]] = []  # (events before it, topic, t_us, obj)

    def sample(self, topic: str, t_us: int, obj: Any) -> None:
        """One sample of the simulator."""
        if topic in self.topics:
            m = self.machine
            if m is not None:
                m.flush()  # every event so far is in the sink
            self.taken.append((0 if m is None else m.events_emitted, topic, t_us, obj))


def records(events: Sequence[Event], taken: Sequence[tuple[int, str, int, Any]]) -> list[Any]:
    """The events with the samples among them, in the order of a recorded log."""
    out: list[Any] = []
    at = 0
    for mark, topic, t_us, obj in taken:
        out.extend(events[at:mark])
        at = mark
        out.append((topic, t_us, obj))
    out.extend(events[at:])
    return out


def run_once(
    target: Target,
    prefix: Sequence[int],
    fallback: Callable[[Choice, int], int],
    follower: Follower | None = None,
    *,
    start: Snapshot | None = None,
    copies_at: Callable[[Outcome], Sequence[int]] | None = None,
) -> Outcome:
    """Run ``target`` once under a recorder; audit it and sum up its final state.

    With a ``follower`` (asked at each choice point: cut the run there?) the
    footprint of every stretch is noted too. The run is audited on its records:
    the event Structs are built once, for the verifier and the properties. With
    ``start`` (the parent's verifier state at this run's branch point) only the
    events from there are audited; ``copies_at`` (asked with the outcome before its
    audit) names the marks where the verifier's state is copied for the children
    (``Outcome.copies``; ``yamabico.explore.audit``).
    """
    sink = ListSink()
    recorder = Recorder(prefix, fallback, sink, follower)
    samples = Samples(target.sim_topics, sink) if target.sim_topics and target.props else None
    if samples is None:
        machine, until_us, max_events = target.build(sink, recorder)
    else:
        machine, until_us, max_events = target.build(sink, recorder, samples)
        samples.machine = machine
    recorder.machine = machine
    points = recorder.points
    try:
        reason = machine.run(until_us, max_events=max_events)
    except Exception as exc:  # a kernel bug under some schedule: the finding itself
        n = machine.events_emitted
        return Outcome(points, n, "crash", "crash", ("kernel-error",), repr(exc))
    n = machine.events_emitted
    if reason == "pruned":  # its children need the stretches up to the cut (read there)
        return Outcome(points, n, reason, "", (), pruned=True, footprints=recorder.footprints)
    if follower is not None:
        recorder.read_stretches(len(points))  # the rest, the last up to the end
    batches = sink.batches()
    state, faults = final_state(machine, batches, INJECTED)
    out = Outcome(points, n, reason, state, (), footprints=recorder.footprints)
    marks = () if copies_at is None else copies_at(out)
    first = 0 if start is None else start.mark
    if target.props:  # the properties read the whole run: every Struct, once
        events = sink.events
        report, out.copies = audit(events[first:], start, marks)
        from yamabico.props import check

        held = check(events if samples is None else records(events, samples.taken),
                     target.props)  # fmt: skip
        props_failed = [f"property:{name}" for name in held.failed]
    else:
        report, out.copies = audit(events_from(batches, first), start, marks)
        props_failed = []
    failed = [*report.failed, *props_failed]
    if faults:
        failed.append("fault")
        pu, pid, error = faults[0]
        out.detail = f"{pu}/{pid}: {error}"
    elif report.failed:
        out.detail = ", ".join(report.failed)
    out.failed = tuple(failed)
    return out
