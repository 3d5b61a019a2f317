"""Replay a run into Rerun: the events, the simulator's channels, the verdict and the graph.

Discussion: the core works on an *event source*, a function returning a fresh
iterator of events (``log.events`` for a file, ``lambda: iter(events)`` for an
in-memory trace), and an iterable of ``(topic, t_us, obj)`` channel messages,
so that files and tests share one code path. The pass turns every event into
rows (:class:`~yamabico.replay.timeline.Timeline`). The verifier's report and
graph come from :mod:`yamabico.replay.audit`: for a file, from a second process
reading the file at the same time; in memory, one of them consumes the very
events of the pass and the other takes a second pass.
"""

from __future__ import annotations

import os
import uuid
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Final

import networkx as nx
import rerun as rr

from yamabico.replay import graph, violations, world
from yamabico.replay.audit import GRAPH, VERIFY, Background, until_failure
from yamabico.replay.blueprint import default_blueprint
from yamabico.replay.columns import Recorder
from yamabico.replay.sink import Target
from yamabico.replay.timeline import ChannelMessage, Timeline
from yamabico.trace.events import Event
from yamabico.trace.reader import open_log
from yamabico.verify import Report, build_graph, verify

APPLICATION_ID: Final = "yamabico"

#: A function returning a fresh iterator over a run's events.
EventSource = Callable[[], Iterable[Event]]


@dataclass
class ReplayResult:
    """What a replay did."""

    events: int
    messages: int  # /sim/* messages
    complete: bool
    problem: str | None
    t_end_us: int
    report: Report | None  # None with verify=False
    violations: int  # rows under /verify/violations
    nodes: int
    edges: int


def recording_id(name: str, seed: str | int | None) -> str:
    """A recording id that is the same for every replay of the same run."""
    return str(uuid.uuid5(uuid.NAMESPACE_URL, f"yamabico:{name}:{seed}"))


def replay_events(
    source: EventSource,
    channels: Iterable[ChannelMessage],
    target: Target,
    *,
    check: bool = True,
    window_ms: int = 1000,
    name: str = "events",
    seed: str | int | None = None,
    problem: Callable[[], str | None] | None = None,
    report_from: Callable[[], Report] | None = None,
    graph_from: Callable[[], nx.MultiDiGraph] | None = None,
) -> ReplayResult:
    """Replay a run into ``target``.

    Args:
        source: returns a fresh iterator of the run's events in ``seq`` order.
        channels: the ``/sim/*`` messages ``(topic, t_us, obj)`` in time order.
        target: where the recording goes (:mod:`yamabico.replay.sink`).
        check: audit the events with the verifier and pin its violations.
        window_ms: the sliding window of occupancy, as the verifier's.
        name: the run's name (the scenario), for the recording's title.
        seed: the run's seed, for the recording's title and id.
        problem: after the pass, why the source was incomplete (a log's reader).
        report_from: the verifier's report, computed elsewhere (a second process);
            by default the verifier reads the pass's own events.
        graph_from: the graph, computed elsewhere; by default from ``source`` here.
    """
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id(name, seed))
    timeline: Timeline

    def attach() -> None:
        target.attach(rec, default_blueprint(timeline.procs.pus))
        rec.send_recording_name(f"{name} (seed {seed})" if seed is not None else name)

    recorder = Recorder(rec, attach)
    timeline = Timeline(recorder, window_us=window_ms * 1000)
    try:
        tap = timeline.tap(source(), channels)
        report: Report | None = None
        if check and report_from is not None:
            g = build_graph(tap)
            report = report_from()
        elif check:
            report = verify(tap, window_ms=window_ms)
            g = graph_from() if graph_from is not None else build_graph(until_failure(source()))
        elif graph_from is not None:
            deque(tap, maxlen=0)
            g = graph_from()
        else:
            g = build_graph(tap)
        if timeline.problem is None and problem is not None:
            timeline.problem = problem()
        timeline.finish()
        if report is not None and timeline.problem is not None:
            report.complete = False
            report.problem = timeline.problem
        found = 0
        if report is not None:
            found = violations.log_violations(recorder, report, timeline.world.position_at)
        nodes, edges = graph.log_graph(recorder, g, timeline.procs.pus)
        recorder.ensure_attached()
    finally:
        if recorder.attached:
            target.finish(rec)
    last = timeline.last
    t_end = last.t if last is not None else 0
    if timeline.end is not None:
        t_end = max(t_end, timeline.end.t_end)
    return ReplayResult(
        events=timeline.events,
        messages=timeline.messages,
        complete=timeline.problem is None,
        problem=timeline.problem,
        t_end_us=t_end,
        report=report,
        violations=found,
        nodes=nodes,
        edges=edges,
    )


def replay_log(
    path: str | os.PathLike[str],
    target: Target,
    *,
    check: bool = True,
    window_ms: int = 1000,
    parallel: bool = True,
) -> ReplayResult:
    """Replay a recorded log; raises ``NotALogError`` when it cannot be read as one.

    With ``parallel`` a second process reads the log meanwhile, for the verifier's
    report (or, with ``check=False``, its graph).
    """
    log = open_log(path)
    background = None
    if parallel:
        background = Background(VERIFY if check else GRAPH, path, window_ms=window_ms)
    try:
        meta = log.metadata
        return replay_events(
            log.events,
            log.channel_messages(list(world.TOPICS)),
            target,
            check=check,
            window_ms=window_ms,
            name=meta.get("scenario") or os.path.basename(os.fspath(path)),
            seed=meta.get("seed"),
            problem=lambda: None if log.complete else log.problem,
            report_from=background.result if background is not None and check else None,
            graph_from=background.result if background is not None and not check else None,
        )
    finally:
        if background is not None:
            background.close()
        log.close()
