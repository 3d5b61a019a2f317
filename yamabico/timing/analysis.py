"""Models from the scenario or the log, the bounds, and the verdicts.

A process's model is *declared* when the scenario's ``[timing]`` gives both its WCET
and its arrivals (a period or a minimum inter-arrival time); anything it leaves out
is taken from the log (the longest execution, the delta-min vector of the releases)
and the model is then *observed, not a guarantee*: it describes this run only.

Chains get the holistic analysis of Tindell and Clark: a stage after the first is
released by its predecessor's message, so its release jitter is the predecessor's
jitter plus its response bound plus the hop; jitter raises the interference a stage
causes on its PU, which raises other bounds, so the analysis is repeated until no
jitter changes (a fixed point) or a bound diverges.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

from response_time_analysis.model import (
    MinimumSeparationVector,
    Periodic,
    PeriodicWithJitter,
    Sporadic,
)

from yamabico.timing.chains import ChainTiming
from yamabico.timing.declared import SWITCH_US, Declared, TimingSpec
from yamabico.timing.jobs import ProcTiming
from yamabico.timing.report import (
    MET,
    MISSED,
    NO_MODEL,
    OBSERVED_NOTE,
    OK,
    UNSCHEDULABLE,
    VIOLATION,
    ChainResult,
    ProcessResult,
)
from yamabico.timing.rta import Arrival, Bound, Source, TaskModel, analyse_pu, with_jitter

MAX_ITERATIONS: Final = 64  # of the holistic fixed point


def build_model(
    p: ProcTiming, d: Declared | None, inherited_us: int | None = None
) -> tuple[TaskModel | None, str]:
    """The model of one process, or None and why not.

    ``inherited_us``: the period of the chain this process is a later stage of, when the
    chain's head declares one; a stage released by its predecessor's messages then has
    the head's period and the jitter of the holistic analysis.
    """
    d = d or Declared()
    arrival: Arrival | None = None
    if d.period_us is None and d.min_interarrival_us is None and inherited_us is not None:
        arrival = Periodic(inherited_us)
    elif d.period_us is not None:
        arrival = (
            PeriodicWithJitter(d.period_us, d.jitter_us) if d.jitter_us else Periodic(d.period_us)
        )
    elif d.min_interarrival_us is not None:
        # a jittered sporadic release is covered by the same arrival curve
        arrival = PeriodicWithJitter(d.min_interarrival_us, d.jitter_us)
    declared = arrival is not None and d.wcet_us is not None
    per_message = arrival is not None
    if arrival is None:
        vector = p.dmin.vector()
        if not vector:
            return None, f"released {p.dmin.n} time(s): too few to observe its arrivals"
        arrival = MinimumSeparationVector(list(vector))
    # Declared arrivals count messages: a WCET is per message. Observed arrivals count
    # jobs (a job may have merged messages): its WCET is that of a whole job.
    observed_wcet = p.exec_unit_max if per_message else p.exec_max
    if observed_wcet is not None and p.open_exec is not None:
        # A job still open at the end has executed open_exec and is not done (it has not
        # called its wait): the model's WCET must allow more, or the run itself would be
        # no schedule of its own model (docs/timing.md, "A job that never ends").
        need = p.open_exec + 1
        if per_message:
            need = -(-need // (1 + p.job_merged))
        observed_wcet = max(observed_wcet, need)
    wcet = d.wcet_us if d.wcet_us is not None else observed_wcet
    if wcet is None or wcet < 1:
        return None, "no finished job: its execution time is unknown"
    source: Source = "declared" if declared else "observed"
    model = TaskModel(p.name, p.pu, p.priority, wcet, arrival, source, d.deadline_us, per_message)
    return model, ""


def arrival_text(a: Arrival) -> str:
    """A short name of an arrival model [us]."""
    if isinstance(a, PeriodicWithJitter):
        return f"T {a.period:,} J {a.jitter:,}"
    if isinstance(a, Periodic):
        return f"T {a.period:,}"
    if isinstance(a, MinimumSeparationVector):
        return f"dmin {a.dmin[0]:,}"
    return f"T >= {a.mit:,}"


def bounds(
    procs: Sequence[ProcTiming],
    models: dict[str, TaskModel | None],
    switch_us: dict[str, int],
    blind: dict[str, str] | None = None,
) -> dict[str, Bound]:
    """Every process's bounds; a process below one without a model has none (and
    ``blind`` says why)."""
    out: dict[str, Bound] = {}
    by_pu: dict[str, list[ProcTiming]] = {}
    for p in procs:
        by_pu.setdefault(p.pu, []).append(p)
    for pu, members in by_pu.items():
        have = [m for p in members if (m := models[p.label]) is not None]
        found = analyse_pu(have, switch_us.get(pu, SWITCH_US)) if have else {}
        for p in members:
            m = models[p.label]
            above = [q for q in members if models[q.label] is None and q.priority >= p.priority]
            out[p.label] = None if m is None or above else found.get(m.name)
            if m is not None and above and blind is not None:
                names = ", ".join(q.name for q in above)
                blind[p.label] = f"no model for {names} of higher or equal priority on its PU"
    return out


def judge(
    procs: Sequence[ProcTiming],
    chains: Sequence[ChainTiming],
    spec: TimingSpec,
) -> tuple[list[ProcessResult], list[ChainResult], int]:
    """Models, bounds (holistic over chains) and verdicts."""
    models: dict[str, TaskModel | None] = {}
    why: dict[str, str] = {}
    label_of = {(p.pu, p.pid): p.label for p in procs}
    inherited = _inherited(chains, spec, label_of)
    for p in procs:
        models[p.label], why[p.label] = build_model(
            p, spec.processes.get(p.name), inherited.get(p.label)
        )
    base = dict(models)
    switch = dict(spec.switch_us)
    jitter: dict[str, int] = {}
    blind: dict[str, str] = {}
    found = bounds(procs, models, switch, blind)
    iterations = 1
    converged = True
    while chains:
        new = _propagate(chains, base, found, label_of)
        if new == jitter:
            break
        if iterations == MAX_ITERATIONS:
            converged = False
            break
        jitter = new
        for label, j in jitter.items():
            m = base[label]
            if m is not None:
                models[label] = with_jitter(m, j)
        found = bounds(procs, models, switch)
        iterations += 1
    results = [
        _process_result(p, models[p.label], why[p.label] or blind.get(p.label, ""), found[p.label])
        for p in procs
    ]
    chain_results = [_chain_result(c, found, base, label_of) for c in chains]
    if not converged:
        for r in chain_results:
            if r.verdict == OK:
                r.verdict, r.bound_us = UNSCHEDULABLE, None
                r.why = f"the holistic analysis found no fixed point in {MAX_ITERATIONS} rounds"
    return results, chain_results, iterations


def _inherited(
    chains: Sequence[ChainTiming], spec: TimingSpec, label_of: dict[tuple[str, int], str]
) -> dict[str, int]:
    """The period each later stage of a chain takes from a periodic head [us]."""
    out: dict[str, int] = {}
    for c in chains:
        head = spec.processes.get(c.spec.path[0])
        period = None if head is None else (head.period_us or head.min_interarrival_us)
        if period is None:
            continue
        for end in c.ends[1:]:
            if end is not None:
                label = label_of[end]
                out[label] = min(out.get(label, period), period)
    return out


def _hops(c: ChainTiming) -> list[tuple[int | None, bool]]:
    """Per hop: its bound [us] (None unknown) and whether it came from the log."""
    out: list[tuple[int | None, bool]] = []
    for i, observed in enumerate(c.hop_max):
        a, b = c.ends[i], c.ends[i + 1]
        if a is not None and b is not None and a[0] == b[0]:
            out.append((0, False))  # a local send is delivered at once
        elif c.spec.link_us is not None:
            out.append((c.spec.link_us, False))
        else:
            out.append((observed, True))
    return out


def _propagate(
    chains: Sequence[ChainTiming],
    base: dict[str, TaskModel | None],
    found: dict[str, Bound],
    label_of: dict[tuple[str, int], str],
) -> dict[str, int]:
    """The release jitter of every stage after a chain's first [us]."""
    out: dict[str, int] = {}
    for c in chains:
        if any(e is None for e in c.ends):
            continue
        labels = [label_of[e] for e in c.ends if e is not None]
        head = base[labels[0]]
        if head is None or isinstance(head.arrival, MinimumSeparationVector):
            continue
        acc = getattr(head.arrival, "jitter", 0)
        for i, (hop, _obs) in enumerate(_hops(c)):
            b = found.get(labels[i])
            if b is None or hop is None:
                break
            acc += b[0] + hop
            nxt = labels[i + 1]
            out[nxt] = max(out.get(nxt, 0), acc)
    return out


def _process_result(p: ProcTiming, m: TaskModel | None, why: str, bounds_: Bound) -> ProcessResult:
    bound, busy = bounds_ if bounds_ is not None else (None, None)
    r = ProcessResult(
        pu=p.pu,
        pid=p.pid,
        name=p.name,
        priority=p.priority,
        jobs=p.jobs,
        merged=p.merged,
        exec_max_us=p.exec_max,
        exec_max_seq=p.exec_max_seq if p.exec_max is not None else None,
        exec_p99_us=p.exec_top.quantile(),
        preemptions_max=p.preemptions_max,
        dmin_us=p.dmin.vector(),
        period_us=p.period,
        resp_max_us=p.resp_max,
        resp_max_seq=p.resp_max_seq if p.resp_max is not None else None,
        resp_max_end_seq=p.resp_max_end_seq if p.resp_max is not None else None,
        resp_p99_us=p.resp_top.quantile(),
        open_age_us=p.open_age,
        model="" if m is None else m.source,
        wcet_us=None if m is None else m.wcet_us,
        arrival="" if m is None else arrival_text(m.arrival),
        bound_us=bound,
        busy_bound_us=busy,
        slack_us=None,
        verdict=OK,
        deadline_us=None if m is None else m.deadline_us,
    )
    if m is None:
        r.verdict, r.why = NO_MODEL, why
    elif bound is None:
        r.verdict = NO_MODEL if why else UNSCHEDULABLE
        r.why = why or "the busy window does not end: no bound"
        if not why and r.resp_max_us is None:
            r.why += " (and no job finished)"
        elif not why and p.open_exec is not None and p.open_exec >= (p.exec_max or 0):
            r.why += f" (a job still open at the end has executed {p.open_exec:,} us)"
    else:
        assert busy is not None
        problems = _per_message(p, m, bound, busy) if m.per_message else _per_job(p, m, bound)
        if m.per_message and p.single_max is not None:
            r.slack_us = bound - p.single_max
        elif not m.per_message and p.resp_max is not None:
            r.slack_us = bound - p.resp_max
        if problems:
            r.verdict = VIOLATION
            r.why = "; ".join(text for text, _ in problems)
            r.verdict_seq = problems[0][1]
        elif m.source == "observed":
            r.why = OBSERVED_NOTE
    if r.deadline_us is not None:
        _deadline(r, p)
    return r


def _per_job(p: ProcTiming, m: TaskModel, bound: int) -> list[tuple[str, int]]:
    """Arrivals and WCET count jobs: every job's response is bounded by R."""
    problems: list[tuple[str, int]] = []
    if p.resp_max is not None and p.resp_max > bound:
        problems.append((f"a job took {p.resp_max} us > bound {bound} us", p.resp_max_seq))
    if p.open_age is not None and p.open_age > bound and p.open_seq is not None:
        problems.append((f"a job still open after {p.open_age} us > bound {bound} us", p.open_seq))
    if p.exec_max is not None and p.exec_max > m.wcet_us:
        problems.append((f"a job executed {p.exec_max} us > WCET {m.wcet_us} us", p.exec_max_seq))
    return problems


def _per_message(p: ProcTiming, m: TaskModel, bound: int, busy: int) -> list[tuple[str, int]]:
    """Arrivals and WCET count messages: a job of one message is bounded by R, a job that
    merged several is a busy period of the process, bounded by the busy window L."""
    problems: list[tuple[str, int]] = []
    if p.single_max is not None and p.single_max > bound:
        problems.append((f"a job took {p.single_max} us > bound {bound} us", p.single_seq))
    if p.busy_max is not None and p.busy_max > busy:
        problems.append(
            (f"a job of several messages took {p.busy_max} us > busy window {busy} us", p.busy_seq)
        )
    if p.open_age is not None and p.open_age > busy and p.open_seq is not None:
        problems.append(
            (f"a job still open after {p.open_age} us > busy window {busy} us", p.open_seq)
        )
    problems.extend(_arrivals(p, m))
    unit = p.exec_unit_max
    if unit is not None and unit > m.wcet_us:
        problems.append(
            (f"a job executed {unit} us a message > declared WCET {m.wcet_us} us", p.exec_unit_seq)
        )
    return problems


def _arrivals(p: ProcTiming, m: TaskModel) -> list[tuple[str, int]]:
    """Messages that came more often than the declared arrivals allow."""
    a = m.arrival
    if isinstance(a, MinimumSeparationVector):
        return []
    period = a.mit if isinstance(a, Sporadic) else a.period
    jitter = a.jitter if isinstance(a, PeriodicWithJitter) else 0
    for k, seen in enumerate(p.msg_dmin.vector()):
        allowed = (k + 1) * period - jitter
        if seen < allowed:
            text = f"{k + 2} messages came within {seen} us < {allowed} us its arrivals allow"
            return [(text, p.msg_dmin.where[k])]
    return []


def _deadline(r: ProcessResult, p: ProcTiming) -> None:
    d = r.deadline_us
    assert d is not None
    if p.resp_max is not None and p.resp_max > d:
        r.deadline_verdict, r.deadline_seq = MISSED, p.resp_max_seq
    elif p.open_age is not None and p.open_age > d:
        r.deadline_verdict, r.deadline_seq = MISSED, p.open_seq
    elif r.bound_us is None or r.bound_us > d:
        r.deadline_verdict = f"{MET} (not guaranteed: the bound exceeds it)"
    else:
        r.deadline_verdict = MET


def _chain_result(
    c: ChainTiming,
    found: dict[str, Bound],
    base: dict[str, TaskModel | None],
    label_of: dict[tuple[str, int], str],
) -> ChainResult:
    r = ChainResult(
        path=list(c.spec.path),
        instances=c.instances,
        lat_max_us=c.lat_max,
        lat_max_seq=c.lat_max_seq if c.lat_max is not None else None,
        lat_p99_us=c.lat_top.quantile(),
        hop_max_us=list(c.hop_max),
        model="",
        bound_us=None,
        verdict=OK,
        deadline_us=c.spec.deadline_us,
    )
    if any(e is None for e in c.ends):
        missing = [n for n, e in zip(c.spec.path, c.ends, strict=True) if e is None]
        r.verdict, r.why = NO_MODEL, f"no process {', '.join(missing)} in the log"
    else:
        labels = [label_of[e] for e in c.ends if e is not None]
        hops = _hops(c)
        rs = [b[0] if (b := found.get(label)) is not None else None for label in labels]
        observed = any(obs for _, obs in hops) or any(
            (m := base[label]) is None or m.source == "observed" for label in labels
        )
        r.model = "observed" if observed else "declared"
        if any(m is None for m in (base[label] for label in labels)):
            r.verdict, r.why = NO_MODEL, "a stage has no model"
        elif any(x is None for x in rs) or any(h is None for h, _ in hops):
            r.verdict, r.why = UNSCHEDULABLE, "a stage or a hop has no bound"
        else:
            r.bound_us = sum(x for x in rs if x is not None) + sum(h for h, _ in hops if h)
            over = [
                (f"hop {i + 1} took {seen} us > link_us {h} us", c.hop_seq[i])
                for i, ((h, obs), seen) in enumerate(zip(hops, c.hop_max, strict=True))
                if not obs and h is not None and seen is not None and seen > h
            ]
            if c.lat_max is not None and c.lat_max > r.bound_us:
                text = f"an instance took {c.lat_max} us > bound {r.bound_us} us"
                over.insert(0, (text, c.lat_max_seq))
            if over:
                r.verdict = VIOLATION
                r.why = "; ".join(text for text, _ in over)
                r.verdict_seq = over[0][1]
            elif observed:
                r.why = OBSERVED_NOTE
        if c.instances == 0 and r.verdict == OK:
            r.why = "no message went along it in the log"
    if r.deadline_us is not None:
        if c.lat_max is not None and c.lat_max > r.deadline_us:
            r.deadline_verdict = MISSED
        elif r.bound_us is None or r.bound_us > r.deadline_us:
            r.deadline_verdict = f"{MET} (not guaranteed: the bound exceeds it)"
        else:
            r.deadline_verdict = MET
    return r
