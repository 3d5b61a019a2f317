"""The strategies: depth-first over choice sequences with sleep sets, random, PCT.

``dfs`` is stateless model checking bounded by *deviations* (delay bounding): the
default schedule first, then every schedule that departs from the default at most
``K`` times, depth first (or every schedule, with no bound). Without a bound, at an
``order`` choice, *sleep sets* prune schedules that
only swap independent actions: once the branch that runs PU ``a`` first at a point
is explored, the branches that run another PU first keep ``a`` asleep for as long
as what they run touches nothing ``a`` touched (its footprint: PUs and the world);
a branch that would run a sleeping action next is equivalent to one already
explored and is cut. Two actions are independent when their footprints are
disjoint: different PUs means different processes, queues and pools.

``random`` draws every choice (a fault with its declared probability) under a
seed; ``pct`` (probabilistic concurrency testing) gives each PU a random priority,
always runs the highest-priority PU first at an ``order`` choice and lowers the
top priority at ``depth - 1`` random change points.

Each strategy splits its work into units (``yamabico.explore.units``) that an
engine (``yamabico.fleet``) runs on one worker or several; the results come back
in the units' order and are counted in that order, so what is found (runs,
schedules, final states, choice points, the first failure) does not depend on
the number of workers.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, TypeVar

from yamabico.explore.run import Run, Target
from yamabico.explore.units import DfsUnit, Node, Part, SampleUnit, explore_nodes, sample_runs

if TYPE_CHECKING:
    from yamabico.fleet import Engine

STRATEGIES = ("dfs", "random", "pct")

U = TypeVar("U")
R = TypeVar("R")

#: Units per worker in a round of ``dfs``: enough that one long unit leaves the
#: other workers busy, few enough that each carries many runs.
UNITS_PER_WORKER = 6
#: The most runs a ``dfs`` unit makes before it hands its unexplored nodes back.
MAX_BUDGET = 64
#: Sampled runs per unit (at most): runs wasted after a first failure stay few.
SAMPLE_CHUNK = 16


@dataclass(slots=True)
class Stats:
    """What an exploration found."""

    runs: int = 0
    pruned: int = 0
    transitions: int = 0  # kernel events over every run
    schedules: set[tuple[int, ...]] = field(default_factory=set)
    final_states: set[str] = field(default_factory=set)
    failures: list[Run] = field(default_factory=list)
    failing_states: set[str] = field(default_factory=set)
    points: dict[str, int] = field(default_factory=dict)  # label -> times met
    deviated: dict[str, int] = field(default_factory=dict)  # label -> times not default
    reasons: dict[str, int] = field(default_factory=dict)  # run_end reason -> runs
    complete: bool = False  # every schedule within the bound was run
    elapsed_s: float = 0.0
    units: int = 0  # units of work the engine ran

    def note(self, run: Run) -> None:
        """Count one run."""
        self.runs += 1
        self.transitions += run.transitions
        if run.pruned:
            self.pruned += 1
            return
        self.reasons[run.reason] = self.reasons.get(run.reason, 0) + 1
        self.schedules.add(run.picks)
        self.final_states.add(run.final_state)
        for label, pick in zip(run.labels, run.picks, strict=True):
            self.points[label] = self.points.get(label, 0) + 1
            if pick:
                self.deviated[label] = self.deviated.get(label, 0) + 1
        if run.failed:
            self.failures.append(run)
            self.failing_states.add(run.final_state)

    def found(self) -> tuple[object, ...]:
        """Everything found, without the clock: equal for any number of workers."""
        return (
            self.runs, self.pruned, self.transitions, self.schedules, self.final_states,
            self.failures, self.failing_states, self.points, self.deviated, self.reasons,
            self.complete,
        )  # fmt: skip


@dataclass(frozen=True, slots=True)
class Limits:
    """When to stop."""

    max_deviations: int | None = 2  # None: no bound (and sleep sets, see dfs)
    max_runs: int | None = None
    time_limit_s: float | None = None
    keep_going: bool = False


def _stops(stats: Stats, limits: Limits) -> bool:
    """Whether one worker would stop before its next run (the time aside)."""
    if limits.max_runs is not None and stats.runs >= limits.max_runs:
        return True
    return bool(stats.failures) and not limits.keep_going


def _left(limits: Limits, t0: float) -> float | None:
    if limits.time_limit_s is None:
        return None
    return max(0.0, limits.time_limit_s - (time.monotonic() - t0))


def _map(engine: Engine | None, fn: Callable[[U], R], units: Iterable[U]) -> Iterator[R]:
    return map(fn, units) if engine is None else engine.map(fn, units)


# A slot of the preorder: a node not explored yet, or runs already made, in order.
Slot = Node | list[Run]


@dataclass(slots=True)
class Progress:
    """Where an exploration stands between two rounds: all that resuming it needs.

    ``dfs``: the preorder's slots (the runs made and the nodes not explored yet, in
    the order one worker takes them). ``random``/``pct``: the runs of the units done,
    one list per unit, in index order (run ``i`` depends on its index only, so the
    next unit starts at the number of runs kept).
    """

    slots: list[Slot]
    units: int  # units of work run so far
    elapsed_s: float  # the exploration's time so far, every stretch of it

    @property
    def runs(self) -> int:
        """The runs made so far."""
        return _runs_in(self.slots)


#: Called at the end of each round with the exploration's progress.
OnProgress = Callable[[Progress], None]


def _runs_in(slots: list[Slot]) -> int:
    return sum(len(s) for s in slots if not isinstance(s, Node))


def _resume(start: Progress | None, first: list[Slot]) -> tuple[list[Slot], Stats, float]:
    """The slots, the stats (its units counted) and the time so far of an exploration
    resumed from ``start``, or of a new one whose slots are ``first``."""
    if start is None:
        return first, Stats(), 0.0
    return list(start.slots), Stats(units=start.units), start.elapsed_s


def dfs(
    target: Target,
    limits: Limits,
    *,
    reduce: bool = True,
    engine: Engine | None = None,
    budget: int | None = None,
    start: Progress | None = None,
    on_progress: OnProgress | None = None,
    pause_s: float | None = None,
) -> Stats:
    """Every schedule within ``limits.max_deviations`` of the default, depth first.

    ``reduce=False`` is brute force (no sleep sets): the reference of the soundness
    test. Sleep sets are used only without a bound (``max_deviations=None``): under
    a bound they lose states (a schedule cut as equivalent to one already explored
    may need more deviations there than the bound allows, since the order of what
    follows, by insertion, differs), as Coons, Musuvathi and McKinley show for
    bounded partial-order reduction ("Bounded partial-order reduction", OOPSLA
    2013); their fix rests on DPOR's backtracking sets, which this search lacks.

    With an ``engine`` of several workers (or a ``budget``) the tree is cut
    into units of at most ``budget`` runs each (default: doubling per round up to
    ``MAX_BUDGET``), explored in rounds; on one worker it is one unit. Either way
    the runs are counted in the preorder one worker takes, and the result is the
    same.

    ``start`` resumes a saved exploration (its slots, as ``on_progress`` was given
    them); ``on_progress`` is called after each round; ``pause_s`` ends a round once
    its units have run that long, so that one worker's exploration has rounds too.
    Neither changes what is found: the preorder is the same, only cut elsewhere.
    """
    t0 = time.monotonic()
    reduce = reduce and limits.max_deviations is None  # sleep sets lose states under a bound
    workers = 1 if engine is None else engine.workers
    slots, stats, before_s = _resume(start, [Node([], {})])
    size = budget if budget is not None else (None if workers == 1 else 1)
    while True:
        wanted = _wanted(slots, limits)
        left = _left(limits, t0)
        if not wanted or left == 0.0:
            break
        groups = _groups(wanted, workers * UNITS_PER_WORKER, size)
        caps = _caps(groups, size, limits)
        groups = groups[: len(caps)]
        units = [
            DfsUnit(target, tuple(n for i, _ in g if isinstance(n := slots[i], Node)), cap,
                    limits.max_deviations, limits.keep_going, reduce, left, pause_s)
            for g, cap in zip(groups, caps, strict=True)
        ]  # fmt: skip
        stats.units += len(units)
        placed: dict[int, Part] = {}
        for g, parts in zip(groups, _map(engine, explore_nodes, units), strict=True):
            placed.update(zip((i for i, _ in g), parts, strict=True))
        slots = _splice(slots, placed)
        if budget is None and size is not None:
            size = min(MAX_BUDGET, size * 2)
        if on_progress is not None:
            on_progress(Progress(slots, stats.units, before_s + time.monotonic() - t0))
    _count(stats, slots, limits)
    stats.elapsed_s = before_s + time.monotonic() - t0
    return stats


def _caps(
    groups: list[list[tuple[int, int]]], size: int | None, limits: Limits
) -> list[int | None]:
    """The runs each unit of a round may make.

    With ``max_runs`` a round makes no more runs in all than one worker still
    would: a unit past that is not sent (its nodes wait), so the runs made beyond
    where one worker stops (later subtrees explored while an earlier one turned out
    to fill the rest) stay below one round's worth.
    """
    if limits.max_runs is None:
        return [size for _ in groups]
    room = limits.max_runs - groups[0][0][1]
    caps: list[int | None] = []
    for g in groups:
        cap = min(room, limits.max_runs - g[0][1], size if size is not None else room)
        if cap <= 0:
            break
        caps.append(cap)
        room -= cap
    return caps


def _wanted(slots: list[Slot], limits: Limits) -> list[tuple[int, int]]:
    """The nodes one worker would still explore before it stops: (slot, runs before it).

    The runs before a node are a lower bound: a node not explored yet counts one.
    """
    wanted: list[tuple[int, int]] = []
    runs = 0
    for i, slot in enumerate(slots):
        if limits.max_runs is not None and runs >= limits.max_runs:
            break
        if isinstance(slot, Node):
            wanted.append((i, runs))
            runs += 1
            continue
        if not limits.keep_going and any(r.failed for r in slot):
            break  # the first failure: one worker stops there
        runs += len(slot)
    return wanted


def _groups(wanted: list[tuple[int, int]], n: int, size: int | None) -> list[list[tuple[int, int]]]:
    """The first of ``wanted`` cut into at most ``n`` runs of consecutive entries.

    A unit of ``size`` runs explores at most ``size`` nodes: it gets no more (the
    rest wait for a later round), and the nodes are spread evenly over the units.
    """
    if size is None:
        return [wanted]
    take = wanted[: n * size]
    n = max(1, min(n, len(take)))
    q, r = divmod(len(take), n)
    out, at = [], 0
    for k in range(n):
        step = q + (1 if k < r else 0)
        out.append(take[at : at + step])
        at += step
    return out


def _splice(slots: list[Slot], placed: dict[int, Part]) -> list[Slot]:
    out: list[Slot] = []
    for i, slot in enumerate(slots):
        if i not in placed:
            out.append(slot)
            continue
        runs, rest = placed[i]
        if runs:
            out.append(runs)
        out.extend(rest)
    return out


def _count(stats: Stats, slots: list[Slot], limits: Limits) -> None:
    """Count the runs in preorder up to where one worker stops; complete if nothing is left.

    A node is left unexplored before that point only when the time ran out.
    """
    left = any(isinstance(slot, Node) for slot in slots)
    for slot in slots:
        if isinstance(slot, Node):
            continue
        for run in slot:
            if _stops(stats, limits):
                return
            stats.note(run)
    stats.complete = not left


def _note(stats: Stats, runs: list[Run], limits: Limits) -> None:
    """Count ``runs`` in order, up to where one worker stops."""
    for run in runs:
        if _stops(stats, limits):
            return
        stats.note(run)


def sample(
    target: Target,
    limits: Limits,
    *,
    seed: int,
    strategy: str,
    engine: Engine | None = None,
    start: Progress | None = None,
    on_progress: OnProgress | None = None,
) -> Stats:
    """``random`` or ``pct`` runs under ``seed`` until a limit (``max_runs`` default 100).

    Run ``i`` draws from its own generator (``units.run_rng``): the runs are the same
    whichever worker makes them. ``start`` and ``on_progress`` are as in :func:`dfs`
    (``on_progress`` is called after each unit).
    """
    t0 = time.monotonic()
    done, stats, before_s = _resume(start, [])
    for slot in done:  # a sample's slots are runs only
        if not isinstance(slot, Node):
            _note(stats, slot, limits)
    total = limits.max_runs if limits.max_runs is not None else 100
    workers = 1 if engine is None else engine.workers
    per = MAX_BUDGET if workers == 1 else min(SAMPLE_CHUNK, -(-total // (workers * 4)))
    chunk = max(1, min(per, total))
    first_index = _runs_in(done)

    def units() -> Iterator[SampleUnit]:
        """The units left, each told the time left when the engine takes it."""
        for first in range(first_index, total, chunk):
            yield SampleUnit(target, strategy, seed, first, min(chunk, total - first),
                             2 if limits.max_deviations is None else limits.max_deviations,
                             limits.keep_going, _left(limits, t0))  # fmt: skip

    for runs in _map(engine, sample_runs, units()):
        stats.units += 1
        _note(stats, runs, limits)
        done.append(runs)
        if on_progress is not None:  # (the list itself: it only grows)
            on_progress(Progress(done, stats.units, before_s + time.monotonic() - t0))
        if _stops(stats, limits) or (limits.time_limit_s is not None and _left(limits, t0) == 0):
            break
    stats.elapsed_s = before_s + time.monotonic() - t0
    return stats
