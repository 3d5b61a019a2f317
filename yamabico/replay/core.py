"""Replay a run into Rerun: the events, the simulator's channels, the verdict and the graph.

Discussion: the core works on an *event source*, a function returning a fresh
iterator of events (``log.events`` for a file, ``lambda: iter(events)`` for an
in-memory trace), and the run's ``(topic, t_us, obj)`` channel messages, or on
one stream of both in file order (``log.records``, which reads a file once), so
that files and tests share one code path. The pass turns every event into rows
(:class:`~yamabico.replay.timeline.Timeline`). The verifier's report and graph
come from :mod:`yamabico.replay.audit`: for a file, from a second process that
reads the file at the same time (on two cores the audit then costs the replay
little); in memory, the verifier consumes the very events of the pass and the
graph takes a second pass.

The heavy modules (Rerun, networkx, the verifier) are imported when a replay
starts, not with this module: ``yamabico replay`` starts the second process
first, so that it reads the log while this one is still importing them.
"""

from __future__ import annotations

import functools
import os
import uuid
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from itertools import chain
from typing import TYPE_CHECKING, Final

from yamabico.replay import audit, collector
from yamabico.trace.events import Event
from yamabico.trace.reader import open_log

if TYPE_CHECKING:
    import networkx as nx

    from yamabico.props import Property
    from yamabico.props import Report as PropsReport
    from yamabico.replay.sink import Target
    from yamabico.replay.timeline import ChannelMessage, Record
    from yamabico.verify import Report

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
    properties: PropsReport | None = None  # the user properties', if any were checked
    notes: list[str] = field(default_factory=list)  # what the log's reader worked around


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
    records: Iterable[Record] | None = None,
    props_from: Callable[[], PropsReport] | None = None,
    timing: bool = False,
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
        records: the events and the messages in one stream, in the order written
            (``LogReader.records``); when given, the pass reads it instead of
            ``source()`` and ``channels``.
        props_from: the user properties' report (docs/properties.md), if any: their
            violations join the invariants', with a pass/fail track per property.
        timing: add each process's response-time track (a second read of ``source()``).
    """
    import rerun as rr

    from yamabico.replay import graph, violations
    from yamabico.replay.blueprint import default_blueprint
    from yamabico.replay.columns import Recorder
    from yamabico.replay.timeline import Timeline
    from yamabico.verify import build_graph, verify

    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id(name, seed))
    timeline: Timeline

    def attach() -> None:
        target.attach(rec, default_blueprint(timeline.procs.pus))
        rec.send_recording_name(f"{name} (seed {seed})" if seed is not None else name)

    recorder = Recorder(rec, attach)
    timeline = Timeline(recorder, window_us=window_ms * 1000)
    stream = timeline.merge(source(), channels) if records is None else records
    try:
        with collector.paused():
            report: Report | None = None
            if check and report_from is None:  # the verifier reads the pass's own events
                report = verify(
                    chain.from_iterable(timeline.tap(stream, audit.ALL_KINDS)), window_ms=window_ms
                )
                if graph_from is None:
                    g = build_graph(audit.until_failure(source()))
            elif graph_from is None:  # the graph is built from the pass's own events
                g = build_graph(chain.from_iterable(timeline.tap(stream, audit.GRAPH_KINDS)))
            else:
                for _ in timeline.tap(stream):
                    pass
            if check and report_from is not None:
                report = report_from()
            if graph_from is not None:
                g = graph_from()
            if timeline.problem is None and problem is not None:
                timeline.problem = problem()
            timeline.finish()
        if report is not None and timeline.problem is not None:
            report.complete = False
            report.problem = timeline.problem
        found = 0
        if report is not None:
            found = violations.log_violations(recorder, report, timeline.world.position_at)
        props_report: PropsReport | None = None
        if props_from is not None:
            from yamabico.replay.properties import log_properties

            props_report = props_from()
            found += log_properties(recorder, props_report, timeline.world.position_at)
        nodes, edges = graph.log_graph(recorder, g, timeline.procs.pus)
        if timing:
            from yamabico.replay.responses import log_responses

            with collector.paused():
                log_responses(recorder, timeline.procs, audit.until_failure(source()))
        recorder.ensure_attached()
    except BaseException:
        # No half recording under the user's name: a target that writes a file
        # removes it (``abort``); the others are just released.
        if recorder.attached:
            getattr(target, "abort", target.finish)(rec)
        raise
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
        properties=props_report,
    )


#: Records between two progress reports.
PROGRESS_EVERY: Final = 50_000


def _reporting(records: Iterable[Record], on_progress: Callable[[int], None]) -> Iterator[Record]:
    """Pass ``records`` through, telling ``on_progress`` how many went by now and then."""
    n = 0
    for n, record in enumerate(records, 1):
        yield record
        if not n % PROGRESS_EVERY:
            on_progress(n)
    on_progress(n)


def replay_log(
    path: str | os.PathLike[str],
    target: Target,
    *,
    check: bool = True,
    window_ms: int = 1000,
    parallel: bool = True,
    on_progress: Callable[[int], None] | None = None,
    props: Sequence[Property] = (),
    log_props: bool = True,
    timing: bool = False,
) -> ReplayResult:
    """Replay a recorded log; raises ``NotALogError`` when it cannot be read as one.

    ``props`` (and, with ``log_props``, the properties the log's scenario carries) are
    checked over the log after the pass and shown with the invariants' violations.

    With ``parallel`` a second process reads the log meanwhile, for the verifier's
    report (or, with ``check=False``, its graph); it is started before anything
    heavy is imported here. ``on_progress(records_read)`` is called every
    ``PROGRESS_EVERY`` records (events and ``/sim/*`` messages) and at the end.
    """
    log = open_log(path)
    background = None
    if parallel:
        job = audit.AUDIT if check else audit.GRAPH
        background = audit.Background(job, path, window_ms=window_ms)
    try:
        with collector.paused():  # (importing Rerun makes many objects, no garbage)
            from yamabico.replay import world

        report_from: Callable[[], Report] | None = None
        graph_from: Callable[[], nx.MultiDiGraph] | None = None
        if background is not None:
            got = background.result
            if check:
                both = functools.cache(got)  # (report, graph)
                report_from, graph_from = (lambda: both()[0]), (lambda: both()[1])
            else:
                graph_from = got
        meta = log.metadata
        records = log.records(world.TOPICS)
        every = list(props)
        # (a cheap look first: the property language is imported only when needed)
        if log_props and log.scenario_text and "properties" in log.scenario_text:
            from yamabico.props.scenario import from_scenario

            given = {p.name for p in every}
            own = from_scenario(log.scenario_text, f"{os.fspath(path)} (scenario)")
            every += [p for p in own if p.name not in given]
        props_from: Callable[[], PropsReport] | None = None
        if every:
            from yamabico.props import check as check_props

            props_from = functools.partial(check_props, path, every)
        result = replay_events(
            log.events,
            (),
            target,
            check=check,
            window_ms=window_ms,
            name=meta.get("scenario") or os.path.basename(os.fspath(path)),
            seed=meta.get("seed"),
            problem=lambda: None if log.complete else log.problem,
            report_from=report_from,
            graph_from=graph_from,
            records=records if on_progress is None else _reporting(records, on_progress),
            props_from=props_from,
            timing=timing,
        )
        result.notes = list(log.notes)
        return result
    finally:
        if background is not None:
            background.close()
        log.close()
