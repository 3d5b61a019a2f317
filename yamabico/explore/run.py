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

import hashlib
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from yamabico.kernel import Choice, Machine
from yamabico.kernel.choice import WORLD
from yamabico.trace.events import Event, Fault, MsgReceive, MsgSend, RunEnd, Svc
from yamabico.trace.sink import ListSink
from yamabico.verify import verify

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


class Recorder:
    """A chooser that follows ``prefix``, then ``fallback``, and records every point."""

    def __init__(
        self, prefix: Sequence[int], fallback: Callable[[Choice, int], int], sink: ListSink
    ) -> None:
        self.prefix = prefix
        self.fallback = fallback
        self.sink = sink
        self.points: list[Point] = []
        self.stop: Callable[[int, Choice], bool] | None = None  # asked before each pick
        self.machine: Machine | None = None

    def choose(self, choice: Choice) -> int:
        """Follow the prefix, then the fallback; remember the point."""
        i = len(self.points)
        n = len(choice.options)
        pick = self.prefix[i] if i < len(self.prefix) else self.fallback(choice, i)
        pick = pick if 0 <= pick < n else 0
        m = self.machine
        mark = 0 if m is None else m.events_emitted  # the seq of the next event
        self.points.append(Point(choice.label, choice.kind, choice.options, pick, mark))
        if self.stop is not None and m is not None:
            m.flush()  # the events so far reach the sink: the follower reads them
            if self.stop(i, choice):
                m.stop("pruned")
        return pick


@dataclass(slots=True)
class Outcome:
    """The result of one run."""

    points: list[Point]
    events: list[Event]
    reason: str
    final_state: str
    failed: tuple[str, ...]
    detail: str = ""
    pruned: bool = False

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
        start = self.points[i].mark
        end = self.points[i + 1].mark if i + 1 < len(self.points) else len(self.events)
        point = self.points[i]
        keys = {point.options[point.pick]} if point.kind == "order" else set()
        return frozenset(keys | footprint_of(self.events[start:end]))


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
            len(out.events),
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


def footprint_of(events: Sequence[Event]) -> set[str]:
    """The PUs the events name; ``world`` when a device was used."""
    out: set[str] = set()
    for e in events:
        out.add(e.pu)
        if type(e) is Svc and e.svc == "io":
            out.add(WORLD)
    return out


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
            if self.machine is not None:
                self.machine.flush()
            self.taken.append((len(self.sink.events), topic, t_us, obj))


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
    stop: Callable[[int, Choice], bool] | None = None,
    follower: Any = None,
) -> Outcome:
    """Run ``target`` once under a recorder; audit it and sum up its final state."""
    sink = ListSink()
    recorder = Recorder(prefix, fallback, sink)
    recorder.stop = stop
    samples = Samples(target.sim_topics, sink) if target.sim_topics and target.props else None
    if samples is None:
        machine, until_us, max_events = target.build(sink, recorder)
    else:
        machine, until_us, max_events = target.build(sink, recorder, samples)
        samples.machine = machine
    recorder.machine = machine
    if follower is not None:  # sees the points and events as the run goes
        follower.out_points = recorder.points
        follower.sink = sink
    failed: list[str] = []
    detail = ""
    try:
        reason = machine.run(until_us, max_events=max_events)
    except Exception as exc:  # a kernel bug under some schedule: the finding itself
        return Outcome(recorder.points, sink.events, "crash", "crash", ("kernel-error",), repr(exc))
    if reason == "pruned":
        return Outcome(recorder.points, sink.events, reason, "", (), pruned=True)
    report = verify(sink.events)
    failed.extend(report.failed)
    if target.props:
        from yamabico.props import check

        machine.flush()
        held = check(sink.events if samples is None else records(sink.events, samples.taken),
                     target.props)  # fmt: skip
        failed.extend(f"property:{name}" for name in held.failed)
    faults = [e for e in sink.events if type(e) is Fault and INJECTED not in e.error]
    if faults:
        failed.append("fault")
        detail = f"{faults[0].pu}/{faults[0].pid}: {faults[0].error}"
    elif report.failed:
        detail = ", ".join(report.failed)
    return Outcome(
        recorder.points,
        sink.events,
        reason,
        final_state(machine, sink.events),
        tuple(failed),
        detail,
    )


def final_state(machine: Machine, events: Sequence[Event]) -> str:
    """A digest of the end of a run that equivalent schedules share.

    Message and buffer ids and ``seq`` depend on the interleaving, so they are left
    out: each process's state, whether it faulted, its queue and the messages it
    received and sent (sender or receiver and data, in its own order), each PU's
    pool use and how the run ended.
    """
    sends: dict[int, MsgSend] = {}
    received: dict[str, list[object]] = {}
    sent: dict[str, list[object]] = {}
    end = ""
    for e in events:
        t = type(e)
        if t is MsgSend:
            assert isinstance(e, MsgSend)
            sends[e.msg] = e
            sent.setdefault(f"{e.src_pu}/{e.src_pid}", []).append([e.dst_pu, e.dst_pid, e.data])
        elif t is MsgReceive:
            assert isinstance(e, MsgReceive)
            s = sends[e.msg]
            received.setdefault(f"{e.pu}/{e.pid}", []).append([s.src_pu, s.src_pid, s.data])
        elif t is RunEnd:
            assert isinstance(e, RunEnd)
            end = e.reason
    procs = {}
    for name, pu in machine.pus.items():
        for pid, proc in pu.procs.items():
            queue = [[q[1][0], q[1][1], q[2].hex()] for q in proc.queue]
            procs[f"{name}/{pid}"] = [proc.state, proc.faulted, queue]
    pools = {name: pu.pool.used for name, pu in machine.pus.items()}
    blob = json.dumps([procs, pools, received, sent, end], sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]
