"""After Hypothesis has shrunk a counterexample: delete whole processes, jobs, single ops.

Discussion: Hypothesis shrinks the byte strings a machine is drawn from, and a
process's place in them also decides its pid and what the others address, so
the shrinker can stop at a local minimum with a process too many (one that only
sleeps, or runs nothing at all). This pass works on the machine itself: it tries
the machine without one process (and without every reference to it: children,
servers, job commands), then without one job command, then without one op, and
keeps a smaller machine when it fails *the same way* (the same failure ids). It
is greedy and deterministic (the same counterexample gives the same result) and
bounded by ``max_runs`` re-runs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from typing import Final, TypeVar

from yamabico.fuzz.scenario import FuzzScenario, ProcessSpec

MAX_RUNS: Final = 200  # re-runs one reduction may spend

T = TypeVar("T")


def without_process(scenario: FuzzScenario, i: int) -> FuzzScenario:
    """``scenario`` without its ``i``-th process, nor any reference to it."""
    gone = scenario.processes[i].address
    kept = tuple(
        dataclasses.replace(
            p,
            children=tuple(a for a in p.children if a != gone),
            servers=tuple(a for a in p.servers if a != gone),
        )
        for j, p in enumerate(scenario.processes)
        if j != i
    )
    jobs = tuple(j for j in scenario.jobs if j.to != gone)
    return dataclasses.replace(scenario, processes=kept, jobs=jobs)


def without_op(scenario: FuzzScenario, i: int, k: int) -> FuzzScenario:
    """``scenario`` with the ``k``-th op of its ``i``-th process deleted."""
    p: ProcessSpec = scenario.processes[i]
    q = dataclasses.replace(p, ops=p.ops[:k] + p.ops[k + 1 :])
    procs = (*scenario.processes[:i], q, *scenario.processes[i + 1 :])
    return dataclasses.replace(scenario, processes=procs)


def _smaller(scenario: FuzzScenario) -> Iterator[FuzzScenario]:
    """The candidates one step smaller: a process, a job command, an op; last ones first."""
    n = len(scenario.processes)
    if n > 1:
        for i in reversed(range(n)):
            yield without_process(scenario, i)
    jobs = scenario.jobs
    for j in reversed(range(len(jobs))):
        yield dataclasses.replace(scenario, jobs=jobs[:j] + jobs[j + 1 :])
    for i in reversed(range(n)):
        for k in reversed(range(len(scenario.processes[i].ops))):
            yield without_op(scenario, i, k)


def reduce_failure(
    scenario: FuzzScenario,
    failed: list[str],
    run: Callable[[FuzzScenario], tuple[list[str], T]],
    *,
    max_runs: int = MAX_RUNS,
) -> tuple[FuzzScenario, T | None, int]:
    """The smallest machine found that still fails with ``failed``, its run, and the runs spent.

    ``run(candidate)`` gives the candidate's failure ids and whatever the caller keeps
    of its run; the run is None when nothing smaller failed the same way.
    """
    best: tuple[FuzzScenario, T | None] = (scenario, None)
    runs = 0
    progress = True
    while progress and runs < max_runs:
        progress = False
        for candidate in _smaller(best[0]):
            if runs >= max_runs:
                break
            runs += 1
            got, kept = run(candidate)
            if got == failed:
                best = (candidate, kept)
                progress = True
                break
    return best[0], best[1], runs
