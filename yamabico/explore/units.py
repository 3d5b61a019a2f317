"""Units of exploration: what one worker runs, as plain data, and the runs it gives back.

Discussion: the ``dfs`` tree is a pure function of the target. A node is a prefix
of choices with the sleep set at its last point; its children come from its own
run only (the options not taken at each later point, the sleep set of each
computed from that run), never from a sibling's. So the subtree under a node can
be explored anywhere, and the preorder of the whole tree (what one worker runs,
one run after another) is the concatenation, node by node, of the preorders of
the subtrees. A :class:`DfsUnit` explores the subtrees of a few consecutive nodes
in preorder for at most ``budget`` runs and hands back, per node, its runs and
the nodes it did not reach, in the order one worker would have reached them:
the explorer splices them in place and gives the rest to later units.

``random`` and ``pct`` runs draw from a generator of their own, seeded by the
exploration's seed and the run's index, so any worker can run any of them.
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from yamabico.explore.audit import MAX_COPIES, MIN_SHARED, Snapshot
from yamabico.explore.run import Outcome, Run, Target, run_once
from yamabico.kernel import Choice
from yamabico.kernel.choice import FAULT, ORDER


@dataclass(slots=True)
class Node:
    """A node of the ``dfs`` tree: a prefix of choices, and who sleeps at its last point."""

    prefix: list[int]
    sleep: dict[str, frozenset[str]]  # asleep at the prefix's last point: key -> footprint
    #: the parent's verifier state at the branch point (this process only; see audit.py)
    audit: Snapshot | None = field(default=None, compare=False, repr=False)

    @property
    def deviations(self) -> int:
        """How many of the prefix's choices are not the default."""
        return sum(1 for p in self.prefix if p)


@dataclass(frozen=True, slots=True)
class DfsUnit:
    """Explore the subtrees of ``nodes`` in preorder, at most ``budget`` runs in all."""

    target: Target
    nodes: tuple[Node, ...]
    budget: int | None  # None: every run of the subtrees
    max_deviations: int | None  # None: no bound
    keep_going: bool
    reduce: bool
    time_limit_s: float | None = None
    #: hand the nodes not reached back after this long, so that the explorer can save
    #: its progress (``yamabico.explore.checkpoint``); the exploration goes on
    pause_s: float | None = None


#: Per node of a unit: its runs in preorder, then the nodes not reached (in order).
Part = tuple[list[Run], list[Node]]


def _default(choice: Choice, i: int) -> int:
    return 0


class Sleeper:
    """Follows one run and keeps its sleep set up to date at every choice point.

    Nothing sleeps before the node's own points, nor once every sleeper woke (a run
    puts no one to sleep): there the recorder need not ask (:meth:`live`), and the
    sleep set is empty wherever it was not noted.
    """

    def __init__(self, node: Node) -> None:
        self.start = len(node.prefix)
        self.sleeping = dict(node.sleep)
        self.at: dict[int, dict[str, frozenset[str]]] = {}  # point -> sleep set there

    def live(self, i: int) -> bool:
        """Whether someone may still sleep at point ``i``."""
        return i >= self.start and bool(self.sleeping)

    def stop(self, i: int, choice: Choice, footprints: dict[int, frozenset[str]]) -> bool:
        """Called by the recorder at point ``i`` (already recorded): cut it or go on."""
        if i >= 1:  # wake what the stretch since point i-1 touched
            here = footprints[i - 1]
            self.sleeping = {k: f for k, f in self.sleeping.items() if not f & here}
        self.at[i] = dict(self.sleeping)
        return choice.kind == ORDER and choice.options[0] in self.sleeping


def branches(
    out: Outcome,
    i: int,
    sleeping: dict[str, frozenset[str]],
    reduce: bool,
    picks: Sequence[int] | None = None,
) -> list[Node]:
    """The alternatives at point ``i`` of a run that took option 0 there (``picks``:
    the run's, if the caller has them)."""
    point = out.points[i]
    base = list((out.picks if picks is None else picks)[:i])
    if point.kind != ORDER or not reduce:
        return [Node([*base, j], dict(sleeping)) for j in range(1, len(point.options))]
    done = dict(sleeping)
    if not out.pruned or i < len(out.points) - 1:  # option 0 ran here: it sleeps in the others
        done[point.options[0]] = out.footprint(i)
    return [
        Node([*base, j], {k: f for k, f in done.items() if k != point.options[j]})
        for j in range(1, len(point.options))
        if point.options[j] not in sleeping
    ]


def expand(
    target: Target, node: Node, max_deviations: int | None, reduce: bool
) -> tuple[Run, list[Node]]:
    """Run ``node`` and give its children, in the order they are explored.

    Where at least ``audit.MIN_SHARED`` events come before a child's branch point
    (at the run's last ``audit.MAX_COPIES`` such points), the child gets the
    verifier's state there (:class:`audit.Snapshot`).
    """
    sleeper = Sleeper(node) if reduce else None
    grows = max_deviations is None or node.deviations < max_deviations
    kids: list[tuple[int, list[Node]]] = []
    asked: list[bool] = []

    def children_of(out: Outcome) -> list[int]:
        """The children, per branch point; the marks where the verifier is copied."""
        asked.append(True)
        at = {} if sleeper is None else sleeper.at
        picks = out.picks
        for i in range(len(node.prefix), len(out.points)):
            got = branches(out, i, at.get(i, {}), reduce, picks)
            if got:
                kids.append((i, got))
        first = 0 if node.audit is None else node.audit.mark
        marks = sorted({out.points[i].mark for i, _ in kids})
        return [m for m in marks if m >= MIN_SHARED and m >= first][-MAX_COPIES:]

    out = run_once(
        target,
        node.prefix,
        _default,
        sleeper,
        start=node.audit,
        copies_at=children_of if grows else None,
    )
    if not grows:
        return Run.of(out), []
    if not asked:  # a cut run is not audited: its children all the same
        children_of(out)
    snapshots: dict[int, Snapshot] = {}
    for i, got in kids:
        mark = out.points[i].mark
        if mark in out.copies:
            snap = snapshots.get(mark)
            if snap is None:
                snap = snapshots[mark] = Snapshot(mark, out.copies[mark], 0)
            snap.uses += len(got)
            for child in got:
                child.audit = snap
    return Run.of(out), [child for _, got in kids for child in got]


def explore_nodes(unit: DfsUnit) -> list[Part]:
    """The worker's function: the subtrees of the unit's nodes, depth first, within budget.

    Stops after the first failing run unless ``keep_going`` (nothing after it in
    preorder is needed), at the budget, at the time limit, or at the pause (after at
    least one run, so that every round makes progress).
    """
    t0 = time.monotonic()
    parts: list[Part] = []
    spent = 0
    stopped = False
    for first in unit.nodes:
        if stopped:
            parts.append(([], [first]))
            continue
        runs: list[Run] = []
        stack = [first]
        while stack:
            over_budget = unit.budget is not None and spent >= unit.budget
            spent_s = time.monotonic() - t0
            over_time = unit.time_limit_s is not None and spent_s >= unit.time_limit_s
            pause = unit.pause_s is not None and spent_s >= unit.pause_s and spent > 0
            failed = bool(runs) and bool(runs[-1].failed) and not unit.keep_going
            if over_budget or over_time or pause or failed:
                stopped = True
                break
            run, children = expand(unit.target, stack.pop(), unit.max_deviations, unit.reduce)
            runs.append(run)
            spent += 1
            stack.extend(reversed(children))
        if runs and runs[-1].failed and not unit.keep_going:
            stopped = True
        for rest in stack:
            rest.audit = None  # a verifier's state stays in this process
        parts.append((runs, stack[::-1]))
    return parts


@dataclass(frozen=True, slots=True)
class SampleUnit:
    """``count`` sampled runs from index ``first`` (``random`` or ``pct``)."""

    target: Target
    strategy: str
    seed: int
    first: int
    count: int
    depth: int  # pct's change points
    keep_going: bool
    time_limit_s: float | None = None


def run_rng(seed: int, index: int) -> random.Random:
    """The generator of sampled run ``index`` of an exploration under ``seed``."""
    return random.Random(f"yamabico explore {seed} {index}")  # str seeds: SHA-512, stable


def sample_runs(unit: SampleUnit) -> list[Run]:
    """The worker's function: the unit's sampled runs, in index order."""
    t0 = time.monotonic()
    runs: list[Run] = []
    for index in range(unit.first, unit.first + unit.count):
        if unit.time_limit_s is not None and time.monotonic() - t0 >= unit.time_limit_s:
            break
        rng = run_rng(unit.seed, index)
        if unit.strategy == "random":
            fallback = random_fallback(rng)
        else:
            fallback = pct_fallback(rng, unit.depth)
        runs.append(Run.of(run_once(unit.target, [], fallback)))
        if runs[-1].failed and not unit.keep_going:
            break
    return runs


def random_fallback(rng: random.Random) -> Callable[[Choice, int], int]:
    """Every choice drawn; a fault with its declared probability."""

    def pick(choice: Choice, i: int) -> int:
        if choice.kind == FAULT:
            return 1 if rng.random() < choice.prob else 0
        return rng.randrange(len(choice.options))

    return pick


def pct_fallback(rng: random.Random, depth: int) -> Callable[[Choice, int], int]:
    """PCT: random PU priorities, the highest first, ``depth`` change points."""
    prio: dict[str, float] = {}
    changes = {rng.randrange(200) for _ in range(max(0, depth))}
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
