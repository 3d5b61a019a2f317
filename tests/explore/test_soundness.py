"""Soundness of the reduction: sleep sets lose no final state and no failure.

On small generated machines (the fuzzer's), ``dfs`` with sleep sets finds the same
set of distinct final states, and of failing ones, as brute-force enumeration of
every schedule without them; under a deviation bound (0, 1, 2) the search finds
what brute force within that bound finds (there it uses no sleep sets: with them,
a state is lost, as the last test shows).
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from yamabico.explore.run import Target
from yamabico.explore.search import Limits, dfs
from yamabico.explore.units import DfsUnit, Node, explore_nodes
from yamabico.fuzz.scenario import FuzzScenario, build_machine
from yamabico.fuzz.strategies import GenConfig, machines
from yamabico.kernel import SVC, Chooser, Context, Machine, Send, Wait
from yamabico.trace.sink import ListSink

Gen = Generator[SVC, Any, None]

SMALL = GenConfig(max_pus=3, max_processes=4, max_ops=6, max_jobs=2)
UNTIL_US = 20_000  # a time bound: equivalent schedules agree on the state at a time


def _target(scenario: FuzzScenario) -> Target:
    def build(sink: ListSink, chooser: Chooser) -> tuple[Machine, int, int | None]:
        m = build_machine(scenario, seed=0, sink=sink)
        m.chooser = chooser
        return m, UNTIL_US, None

    return Target("generated", build)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(machines(SMALL))
def test_sleep_sets_keep_every_final_state_and_failure(scenario: FuzzScenario) -> None:
    limits = Limits(max_deviations=None, max_runs=400, keep_going=True)
    brute = dfs(_target(scenario), limits, reduce=False)
    assume(brute.complete)
    reduced = dfs(_target(scenario), limits, reduce=True)
    assert reduced.complete
    assert reduced.final_states == brute.final_states
    assert reduced.failing_states == brute.failing_states
    assert reduced.runs - reduced.pruned <= brute.runs


def _tied_target(plan: list[list[tuple[int, int]]], latency_max_us: int) -> Target:
    """One process per PU; process ``i`` sends ``(dst, key)`` messages, each after a
    wait for one message when ``key`` is odd. Equal costs and latencies make ties."""
    names = [f"p{i}" for i in range(len(plan))]

    def program(ctx: Context) -> Gen:
        for dst, key in plan[ctx.params["i"]]:
            if key % 2:
                yield Wait()
            yield Send((names[dst], 1), bytes([key]))
        while True:
            yield Wait()

    def build(sink: ListSink, chooser: Chooser) -> tuple[Machine, int, int | None]:
        m = Machine(sink=sink)
        m.chooser = chooser
        for name in names:
            m.add_pu(name, pool_bytes=96)
        for i, a in enumerate(names):
            for b in names[i + 1 :]:
                m.add_link(a, b, per_msg_us=300, per_byte_us=0)
        for _, ab, ba in m.links:
            ab.per_msg_max_us = ba.per_msg_max_us = latency_max_us
        for i, name in enumerate(names):
            servers = [(other, 1) for other in names if other != name]
            m.add_process(name, 1, f"P{i}", program, priority=1, servers=servers, params={"i": i})
        return m, UNTIL_US, None

    return Target("tied", build)


@st.composite
def _plans(draw: st.DrawFn) -> list[list[tuple[int, int]]]:
    n = 3
    plan = []
    for i in range(n):
        others = st.sampled_from([j for j in range(n) if j != i])
        plan.append(draw(st.lists(st.tuples(others, st.integers(0, 3)), max_size=3)))
    return plan


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_plans(), st.sampled_from([300, 301]))
def test_sleep_sets_on_machines_full_of_ties(plan: list[list[tuple[int, int]]], hi: int) -> None:
    limits = Limits(max_deviations=None, max_runs=300, keep_going=True)
    brute = dfs(_tied_target(plan, hi), limits, reduce=False)
    assume(brute.complete)
    reduced = dfs(_tied_target(plan, hi), limits, reduce=True)
    assert reduced.complete
    assert reduced.final_states == brute.final_states
    assert reduced.failing_states == brute.failing_states


def test_a_run_cut_by_sleep_sets_keeps_the_footprints_its_children_need() -> None:
    """A cut run's children are put to sleep with the footprints of the stretches
    before the cut; once they were dropped with the run's events (a KeyError)."""
    limits = Limits(max_deviations=None, max_runs=400, keep_going=True)
    reduced = dfs(_tied_target([[(1, 0)], [(2, 2)], [(0, 2)]], 301), limits, reduce=True)
    assert reduced.runs == 400
    assert reduced.pruned > 0


def test_the_reduction_prunes_on_a_machine_with_independent_ties() -> None:
    from tests.explore.races import two_senders

    limits = Limits(max_deviations=None, keep_going=True)
    brute = dfs(two_senders(700), limits, reduce=False)
    reduced = dfs(two_senders(700), limits, reduce=True)
    assert brute.complete and reduced.complete
    assert reduced.final_states == brute.final_states
    assert len(reduced.schedules) < len(brute.schedules)


def test_three_senders_reach_every_order_with_the_reduction() -> None:
    plan = [[(2, 0)], [(2, 2)], [(0, 0), (1, 2)]]  # p2 also sends: ties on every PU
    limits = Limits(max_deviations=None, keep_going=True)
    brute = dfs(_tied_target(plan, 300), limits, reduce=False)
    reduced = dfs(_tied_target(plan, 300), limits, reduce=True)
    assert brute.complete and reduced.complete
    assert len(brute.final_states) > 1
    assert reduced.final_states == brute.final_states
    assert reduced.runs < brute.runs


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(machines(SMALL), st.integers(0, 2))
def test_under_a_bound_the_search_finds_what_brute_force_finds(
    scenario: FuzzScenario, k: int
) -> None:
    limits = Limits(max_deviations=k, max_runs=400, keep_going=True)
    brute = dfs(_target(scenario), limits, reduce=False)
    assume(brute.complete)
    reduced = dfs(_target(scenario), limits, reduce=True)
    assert reduced.complete
    assert reduced.final_states == brute.final_states
    assert reduced.failing_states == brute.failing_states


LOST = [[(1, 0)], [(0, 0)], [(1, 0)]]  # p0 and p2 send to p1, p1 to p0: ties on p1


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_plans(), st.sampled_from([300, 301]), st.integers(0, 2))
@example(LOST, 300, 1)
def test_under_a_bound_on_machines_full_of_ties(
    plan: list[list[tuple[int, int]]], hi: int, k: int
) -> None:
    limits = Limits(max_deviations=k, max_runs=300, keep_going=True)
    brute = dfs(_tied_target(plan, hi), limits, reduce=False)
    assume(brute.complete)
    reduced = dfs(_tied_target(plan, hi), limits, reduce=True)
    assert reduced.final_states == brute.final_states
    assert reduced.failing_states == brute.failing_states


def test_sleep_sets_under_a_bound_lose_a_state() -> None:
    """Why the bounded search uses none: p2 first, then the default, reaches a state
    (p2's message lands on p1 before p0's); the sleep set cuts it as equivalent to
    p0 first then p2, which is one deviation too, but whose default continuation
    differs (what p0 scheduled is now earlier in the insertion order) and reaches
    that state only with a second deviation, past the bound of one."""
    target = _tied_target(LOST, 300)
    brute = dfs(target, Limits(max_deviations=1, keep_going=True), reduce=False)
    unit = DfsUnit(target, (Node([], {}),), None, 1, keep_going=True, reduce=True)
    ((runs, rest),) = explore_nodes(unit)
    assert rest == []
    with_sleep = {r.final_state for r in runs if not r.pruned}
    assert len(brute.final_states) == 2
    assert with_sleep < brute.final_states  # one state lost
    unbounded = dfs(target, Limits(max_deviations=None, keep_going=True))
    assert unbounded.final_states == brute.final_states  # without a bound, none is lost
