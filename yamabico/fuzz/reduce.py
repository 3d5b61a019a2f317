"""A last, deterministic reduction of a shrunk counterexample: drop what it does not need.

Hypothesis shrinks the *choices* that generated a machine, and how small the
machine it ends on is depends on its shrinker, which changes between releases
(a process with no ops was left in one counterexample by one release and
removed by the one before). This pass works on the machine itself, the way
delta debugging does: it tries, in a fixed order, to remove one process (and
every reference to its address), one job, one link, one unused PU, one op;
keeps a removal when the run still fails the same checks; and repeats until a
whole pass removes nothing. The result is 1-minimal in those units, whatever
Hypothesis did before, and the same for the same input.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from typing import Final

from yamabico.errors import YamabicoError
from yamabico.fuzz.scenario import FuzzScenario, ProcessSpec, check_buildable

#: Runs the reduction may take at most: each is one in-memory run of a small machine.
MAX_RUNS: Final = 400


def _without_process(s: FuzzScenario, i: int) -> FuzzScenario:
    gone = s.processes[i].address
    rest = []
    for j, p in enumerate(s.processes):
        if j != i:
            rest.append(
                dataclasses.replace(
                    p,
                    children=tuple(a for a in p.children if a != gone),
                    servers=tuple(a for a in p.servers if a != gone),
                )
            )
    jobs = tuple(job for job in s.jobs if job.to != gone)
    return dataclasses.replace(s, processes=tuple(rest), jobs=jobs)


def _without_pu(s: FuzzScenario, name: str) -> FuzzScenario:
    return dataclasses.replace(
        s,
        pus=tuple(pu for pu in s.pus if pu.name != name),
        links=tuple(link for link in s.links if name not in (link.a, link.b)),
    )


def _without_op(s: FuzzScenario, i: int, k: int) -> FuzzScenario:
    p = s.processes[i]
    ops = p.ops[:k] + p.ops[k + 1 :]
    procs: list[ProcessSpec] = list(s.processes)
    procs[i] = dataclasses.replace(p, ops=ops)
    return dataclasses.replace(s, processes=tuple(procs))


def candidates(s: FuzzScenario) -> Iterator[FuzzScenario]:
    """Every machine with one thing less, the coarsest first."""
    for i in range(len(s.processes)):
        yield _without_process(s, i)
    for i in range(len(s.jobs)):
        yield dataclasses.replace(s, jobs=s.jobs[:i] + s.jobs[i + 1 :])
    for i in range(len(s.links)):
        yield dataclasses.replace(s, links=s.links[:i] + s.links[i + 1 :])
    used = {p.pu for p in s.processes}
    for pu in s.pus:
        if pu.name not in used and len(s.pus) > 1:
            yield _without_pu(s, pu.name)
    for i, p in enumerate(s.processes):
        for k in range(len(p.ops)):
            yield _without_op(s, i, k)


def builds(s: FuzzScenario) -> bool:
    """Whether ``s`` is a machine at all (a removal may leave a dangling reference)."""
    try:
        check_buildable(s)
    except YamabicoError:
        return False
    return True


def reduce(
    scenario: FuzzScenario,
    failed: list[str],
    fails: Callable[[FuzzScenario], list[str]],
    *,
    max_runs: int = MAX_RUNS,
) -> tuple[FuzzScenario, int]:
    """The smallest machine reached by single removals that still fails ``failed``.

    ``fails`` runs a machine and gives the ids of the checks it failed. Returns the
    machine and how many runs it took.
    """
    want = sorted(failed)
    runs = 0
    changed = True
    while changed and runs < max_runs:
        changed = False
        for candidate in candidates(scenario):
            if runs >= max_runs:
                break
            if not builds(candidate):
                continue
            runs += 1
            if sorted(fails(candidate)) == want:
                scenario, changed = candidate, True
                break  # start again from the smaller machine, coarsest removal first
    return scenario, runs
