"""The strategies: depth-first over choice sequences with sleep sets, random, PCT.

``dfs`` is stateless model checking bounded by *deviations* (delay bounding): the
default schedule first, then every schedule that departs from the default at most
``K`` times, depth first. At an ``order`` choice, *sleep sets* prune schedules that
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
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from yamabico.explore.run import Outcome, Target, footprint_of, run_once
from yamabico.kernel import Choice
from yamabico.kernel.choice import FAULT, ORDER

STRATEGIES = ("dfs", "random", "pct")


@dataclass(slots=True)
class Stats:
    """What an exploration found."""

    runs: int = 0
    pruned: int = 0
    transitions: int = 0  # kernel events over every run
    schedules: set[tuple[int, ...]] = field(default_factory=set)
    final_states: set[str] = field(default_factory=set)
    failures: list[Outcome] = field(default_factory=list)
    failing_states: set[str] = field(default_factory=set)
    points: dict[str, int] = field(default_factory=dict)  # label -> times met
    deviated: dict[str, int] = field(default_factory=dict)  # label -> times not default
    reasons: dict[str, int] = field(default_factory=dict)  # run_end reason -> runs
    complete: bool = False  # every schedule within the bound was run
    elapsed_s: float = 0.0

    def note(self, out: Outcome) -> None:
        """Count one run."""
        self.runs += 1
        self.transitions += len(out.events)
        if out.pruned:
            self.pruned += 1
            return
        self.reasons[out.reason] = self.reasons.get(out.reason, 0) + 1
        self.schedules.add(out.picks)
        self.final_states.add(out.final_state)
        for p in out.points:
            self.points[p.label] = self.points.get(p.label, 0) + 1
            if p.pick:
                self.deviated[p.label] = self.deviated.get(p.label, 0) + 1
        if out.failed:
            self.failures.append(out)
            self.failing_states.add(out.final_state)


@dataclass(frozen=True, slots=True)
class Limits:
    """When to stop."""

    max_deviations: int = 2
    max_runs: int | None = None
    time_limit_s: float | None = None
    keep_going: bool = False


def _default(choice: Choice, i: int) -> int:
    return 0


def _over(stats: Stats, limits: Limits, t0: float) -> bool:
    if limits.max_runs is not None and stats.runs >= limits.max_runs:
        return True
    if limits.time_limit_s is not None and time.monotonic() - t0 >= limits.time_limit_s:
        return True
    return bool(stats.failures) and not limits.keep_going


@dataclass(slots=True)
class _Node:
    prefix: list[int]
    sleep: dict[str, frozenset[str]]  # asleep at the prefix's last point: key -> footprint


class _Sleeper:
    """Follows one run and keeps its sleep set up to date at every choice point."""

    def __init__(self, node: _Node, reduce: bool) -> None:
        self.start = len(node.prefix)
        self.sleeping = dict(node.sleep)
        self.at: dict[int, dict[str, frozenset[str]]] = {}  # point -> sleep set there
        self.reduce = reduce
        self.out_points: list[Any] = []
        self.sink: Any = None  # the run's ListSink (its events so far)

    def stop(self, i: int, choice: Choice) -> bool:
        """Called by the recorder at point ``i`` (already recorded): cut it or go on."""
        if not self.reduce or i < self.start - 1:
            return False
        if i >= self.start and i >= 1:  # wake what the stretch since point i-1 touched
            prev = self.out_points[i - 1]
            here = footprint_of(self.sink.events[prev.mark : self.out_points[i].mark])
            if prev.kind == ORDER:
                here.add(prev.options[prev.pick])
            self.sleeping = {k: f for k, f in self.sleeping.items() if not f & here}
        self.at[i] = dict(self.sleeping)
        return i >= self.start and choice.kind == ORDER and choice.options[0] in self.sleeping


def dfs(target: Target, limits: Limits, *, reduce: bool = True) -> Stats:
    """Every schedule within ``limits.max_deviations`` of the default, depth first.

    ``reduce=False`` is brute force (no sleep sets): the reference of the soundness test.
    """
    stats = Stats()
    t0 = time.monotonic()
    stack = [_Node([], {})]
    while stack:
        if _over(stats, limits, t0):
            stats.elapsed_s = time.monotonic() - t0
            return stats
        node = stack.pop()
        sleeper = _Sleeper(node, reduce)
        out = run_once(target, node.prefix, _default, sleeper.stop, sleeper)
        stats.note(out)
        if sum(1 for p in node.prefix if p) >= limits.max_deviations:
            continue
        children: list[_Node] = []
        for i in range(len(node.prefix), len(out.points)):
            children.extend(_branches(out, i, sleeper.at.get(i, {}), reduce))
        stack.extend(reversed(children))
    stats.complete = True
    stats.elapsed_s = time.monotonic() - t0
    return stats


def _branches(
    out: Outcome, i: int, sleeping: dict[str, frozenset[str]], reduce: bool
) -> list[_Node]:
    """The alternatives at point ``i`` of a run that took option 0 there."""
    point = out.points[i]
    base = [p.pick for p in out.points[:i]]
    if point.kind != ORDER or not reduce:
        return [_Node([*base, j], dict(sleeping)) for j in range(1, len(point.options))]
    done = dict(sleeping)
    if not out.pruned or i < len(out.points) - 1:  # option 0 ran here: it sleeps in the others
        done[point.options[0]] = out.footprint(i)
    return [
        _Node([*base, j], {k: f for k, f in done.items() if k != point.options[j]})
        for j in range(1, len(point.options))
        if point.options[j] not in sleeping
    ]


def sample(target: Target, limits: Limits, *, seed: int, strategy: str) -> Stats:
    """``random`` or ``pct`` runs under ``seed`` until a limit (``max_runs`` default 100)."""
    stats = Stats()
    t0 = time.monotonic()
    rng = random.Random(seed)
    runs = limits.max_runs if limits.max_runs is not None else 100
    while stats.runs < runs and not _over(stats, limits, t0):
        fallback = _random_fallback(rng) if strategy == "random" else _pct_fallback(rng, limits)
        stats.note(run_once(target, [], fallback))
    stats.elapsed_s = time.monotonic() - t0
    return stats


def _random_fallback(rng: random.Random) -> Callable[[Choice, int], int]:
    def pick(choice: Choice, i: int) -> int:
        if choice.kind == FAULT:
            return 1 if rng.random() < choice.prob else 0
        return rng.randrange(len(choice.options))

    return pick


def _pct_fallback(rng: random.Random, limits: Limits) -> Callable[[Choice, int], int]:
    prio: dict[str, float] = {}
    changes = {rng.randrange(200) for _ in range(max(0, limits.max_deviations))}
    low = [0.0]

    def pick(choice: Choice, i: int) -> int:
        if choice.kind == FAULT:
            return 1 if rng.random() < choice.prob else 0
        if choice.kind != ORDER:
            return rng.randrange(len(choice.options))
        for key in choice.options:
            prio.setdefault(key, 1.0 + rng.random())
        best = max(range(len(choice.options)), key=lambda j: prio[choice.options[j]])
        if i in changes:
            low[0] -= 1.0
            prio[choice.options[best]] = low[0]
        return best

    return pick
