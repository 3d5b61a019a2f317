"""The timing entry points: derive jobs from events or a log, analyse, report."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Iterable, Sequence

from yamabico.timing.analysis import judge
from yamabico.timing.chains import ChainTracker
from yamabico.timing.declared import ChainSpec, TimingError, TimingSpec, spec_from_text
from yamabico.timing.jobs import Job, JobDeriver
from yamabico.timing.report import TimingReport
from yamabico.trace.events import Event
from yamabico.trace.reader import open_log


def deriver_for(spec: TimingSpec, on_job: Callable[[Job], None] | None = None) -> JobDeriver:
    """A job deriver with the PU costs and chains of ``spec``."""
    chains = ChainTracker(spec.chains) if spec.chains else None
    return JobDeriver(spec.switch_us, on_job=on_job, chains=chains)


def report_of(
    d: JobDeriver, spec: TimingSpec, *, path: str = "", problem: str | None = None
) -> TimingReport:
    """Judge what ``d`` has seen against ``spec``."""
    d.finish()
    names = {p.name for p in d.processes()}
    for name in [*spec.processes, *(n for c in spec.chains for n in c.path)]:
        if name not in names:
            known = ", ".join(sorted(names)) or "none"
            raise TimingError(f"{spec.source}: timing: no process {name!r} in the log ({known})")
    chains = d.chains.chains if d.chains is not None else []
    procs, chain_results, iterations = judge(d.processes(), chains, spec)
    if not d.complete and problem is None:
        problem = "the log does not end with run_end"
    return TimingReport(path, d.events, d.complete, problem, procs, chain_results, iterations)


def timing(events: Iterable[Event], spec: TimingSpec | None = None) -> TimingReport:
    """Jobs, bounds and verdicts of any iterable of trace events in ``seq`` order."""
    spec = spec or TimingSpec()
    d = deriver_for(spec)
    d.feed(events)
    return report_of(d, spec)


def timing_log(
    path: str | os.PathLike[str],
    *,
    scenario_text: str | None = None,
    scenario_source: str = "scenario",
    on_job: Callable[[Job], None] | None = None,
    chains: Sequence[ChainSpec] = (),
) -> TimingReport:
    """Analyse a log; its own scenario's ``[timing]`` unless ``scenario_text`` is given.

    Raises ``NotALogError`` if the file cannot be read as a log, ``TimingError`` if the
    ``[timing]`` table cannot be used. ``chains``: more chains to time, besides the
    scenario's.
    """
    with open_log(path) as log:
        if scenario_text is None:
            text, source = log.scenario_text, f"{os.fspath(path)} (its scenario)"
        else:
            text, source = scenario_text, scenario_source
        spec = spec_from_text(text, source)
        if chains:
            spec = dataclasses.replace(spec, chains=(*spec.chains, *chains))
        d = deriver_for(spec, on_job)
        for batch in log.event_batches():
            d.feed(batch)
        problem = None if log.complete else log.problem
    return report_of(d, spec, path=os.fspath(path), problem=problem)
