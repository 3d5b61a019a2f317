"""The fast loop with a chooser asks the same choices and gives the same run.

``kernel/choicefast.py`` runs a machine with a chooser on the fast path (bursts,
run-ahead) wherever no choice is possible; ``Machine(fast=False)`` runs the general
``choice_loop``. On generated machines (the fuzzer's, with links given latency
ranges and stalls at random) and with random and scripted choosers, both must hand
their sinks the same records in the same batches, ask the same sequence of
``Choice`` objects at the same event counts, take the same options and end in the
same state. Planted faults (run-ahead across a tie, a link's wire time not asked)
must make them differ.
"""

from __future__ import annotations

import functools
import inspect
import random
from collections.abc import Callable, Generator
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from yamabico.fuzz.scenario import FuzzScenario, build_machine
from yamabico.fuzz.strategies import machines as fuzz_machines
from yamabico.kernel import SVC, Choice, Context, Machine, Send, Wait, burst, choicefast
from yamabico.kernel.choice import ScheduleChooser, choose
from yamabico.sim.build import build
from yamabico.sim.builtins import load
from yamabico.sim.faults import faulting_at
from yamabico.sim.scenario import load_text

from .test_fast_path import _Batches, final_state


class _Recording:
    """Asks an inner chooser and records each choice, its pick and the event count."""

    def __init__(self, inner: Callable[[Choice], int]) -> None:
        self.inner = inner
        self.asked: list[tuple[Choice, int, int, int]] = []
        self.machine: Machine | None = None

    def choose(self, choice: Choice) -> int:
        pick = self.inner(choice)
        m = self.machine
        at = (-1, -1) if m is None else (m.events_emitted, m.now_us)
        self.asked.append((choice, pick, *at))
        return pick


def _random(seed: int) -> Callable[[Choice], int]:
    rng = random.Random(seed)
    return lambda choice: rng.randrange(len(choice.options))


def _scripted(deviations: tuple[tuple[int, int], ...]) -> Callable[[Choice], int]:
    return ScheduleChooser(deviations).choose


def _declare(m: Machine, seed: int) -> None:
    """Latency ranges and stalls on some of the machine's link directions."""
    rng = random.Random(seed)
    for _, *directions in m.links:
        for d in directions:
            if rng.random() < 0.5:
                d.per_msg_max_us = d.per_msg_us + rng.choice([1, 2, 150])
            if rng.random() < 0.3:
                d.stall_us = rng.choice([1, 700])


def _run(
    scenario: FuzzScenario, inner: Callable[[Choice], int], declare: int | None, *, fast: bool
) -> tuple[Any, ...]:
    sink = _Batches()
    m = build_machine(scenario, sink=sink)
    m.fast = fast
    if declare is not None:
        _declare(m, declare)
    chooser = _Recording(inner)
    chooser.machine = m
    m.chooser = chooser
    reason = m.run(scenario.until_us, max_events=scenario.max_events or 3_000)
    return reason, final_state(m), chooser.asked, sink.batches


def _same(
    scenario: FuzzScenario, make: Callable[[], Callable[[Choice], int]], declare: int | None
) -> None:
    fast = _run(scenario, make(), declare, fast=True)
    general = _run(scenario, make(), declare, fast=False)
    assert fast[0] == general[0]
    assert fast[1] == general[1]
    assert fast[2] == general[2]  # the same choices, in the same order, at the same points
    assert fast[3] == general[3]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(fuzz_machines(), st.integers(0, 2**32), st.one_of(st.none(), st.integers(0, 2**16)))
def test_random_choosers_see_the_same_run_fast_or_general(
    scenario: FuzzScenario, seed: int, declare: int | None
) -> None:
    _same(scenario, lambda: _random(seed), declare)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    fuzz_machines(),
    st.lists(st.tuples(st.integers(0, 40), st.integers(1, 3)), max_size=4),
    st.one_of(st.none(), st.integers(0, 2**16)),
)
def test_scripted_schedules_replay_the_same_fast_or_general(
    scenario: FuzzScenario, deviations: list[tuple[int, int]], declare: int | None
) -> None:
    _same(scenario, lambda: _scripted(tuple(deviations)), declare)


Gen = Generator[SVC, Any, None]
NAMES = ("p0", "p1", "p2")


def _rounds(ctx: Context) -> Gen:
    """Send to the two others, wait for two messages, a few times: ties on every PU."""
    for r in range(4):
        for dst in ctx.servers:
            yield Send(dst, bytes([r]))
        yield Wait()
        yield Wait()
    while True:
        yield Wait()


def _three_pu(chooser: _Recording, *, fast: bool, latency_max_us: int = 0) -> tuple[Any, ...]:
    sink = _Batches()
    m = Machine(sink=sink)
    m.fast = fast
    for name in NAMES:
        m.add_pu(name)
    for i, a in enumerate(NAMES):
        for b in NAMES[i + 1 :]:
            m.add_link(a, b, per_msg_us=300, per_byte_us=0)
    for _, ab, ba in m.links:
        ab.per_msg_max_us = ba.per_msg_max_us = latency_max_us
    for name in NAMES:
        others = [(o, 1) for o in NAMES if o != name]
        m.add_process(name, 1, name.upper(), _rounds, priority=1, servers=others)
    chooser.machine = m
    m.chooser = chooser
    reason = m.run(1_000_000)
    return reason, final_state(m), chooser.asked, sink.batches


def _three_pu_both(latency_max_us: int = 0) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
    return (
        _three_pu(_Recording(_random(7)), fast=True, latency_max_us=latency_max_us),
        _three_pu(_Recording(_random(7)), fast=False, latency_max_us=latency_max_us),
    )


def test_the_tied_machine_asks_the_same_choices() -> None:
    for hi in (0, 450):
        fast, general = _three_pu_both(hi)
        assert fast == general
        assert any(c.kind == "order" for c, *_ in fast[2])
        assert any(c.kind == "latency" for c, *_ in fast[2]) == (hi > 0)


def test_a_scenario_explored_asks_the_same_choices() -> None:
    """The relay with a random chooser, fast and general: the same events and choices."""
    runs = []
    for fast in (True, False):
        sink = _Batches()
        run = build(load("relay"), 0, sink=sink)
        m = run.machine
        m.fast = fast
        chooser = _Recording(_random(3))
        chooser.machine = m
        m.chooser = chooser
        m.run(3_000_000)
        runs.append((final_state(m), chooser.asked, sink.batches))
    assert runs[0] == runs[1]
    assert runs[0][1]


FAULTY = """
[links.brain-sonar]
per_msg_us = [400, 600]

[faults.sonar]
no_echo = 0.3

[faults.links.brain-sonar]
stall_us = 900
p = 0.2

[faults.processes.FLW]
svc = 40
p = 0.5
"""


@pytest.mark.parametrize("seed", [1, 2])
def test_the_maze_with_declared_faults_asks_the_same_choices(seed: int) -> None:
    """Latency ranges, stalls, lost echoes and a crash: every kind of choice point."""
    text = load("maze").text.replace("duration_s = 900", "duration_s = 2")
    scenario = load_text(text + FAULTY, "faulty.toml")
    runs = []
    for fast in (True, False):
        chooser = _Recording(_random(seed))
        sink = _Batches()
        m = build(scenario, 0, sink=sink, chooser=chooser).machine
        m.fast = fast
        chooser.machine = m
        m.run(2_000_000)
        runs.append((final_state(m), chooser.asked, sink.batches))
    assert runs[0] == runs[1]
    kinds = {c.kind for c, *_ in runs[0][1]}
    assert {"latency", "fault"} <= kinds


@pytest.mark.parametrize(
    ("test", "copies"),
    [
        ("end < horizon\n", 1),  # the held step's test
        ("end < horizon and count < budget", 7),  # at each SVC and switch (and the docstring)
    ],
)
def test_run_ahead_across_a_tie_is_caught(
    monkeypatch: pytest.MonkeyPatch, test: str, copies: int
) -> None:
    """A planted fault: a burst that runs ahead to a busy end tied with the heap's head."""
    source = inspect.getsource(burst)
    mutant = source.replace(test, test.replace("<", "<=", 1))
    assert mutant.count("end <= horizon") == copies
    space: dict[str, Any] = {"__name__": "yamabico.kernel.burst_mutant"}
    exec(compile(mutant, burst.__file__, "exec"), space)
    monkeypatch.setattr(choicefast, "run_burst", space["run_burst"])
    fast, general = _three_pu_both()
    assert fast[2] != general[2]


def test_a_wire_time_not_asked_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """A planted fault: the burst's remote Send takes the lower bound without asking."""
    monkeypatch.setattr(burst, "wire_us", lambda m, d, size: d.latency_us(size))
    fast, general = _three_pu_both(450)
    assert fast[2] != general[2]


def test_the_order_choice_is_built_once_per_set_of_keys() -> None:
    """The same key set gives an equal Choice object each time, as ``_pick`` built it."""
    fast, _ = _three_pu_both()
    orders = [c for c, *_ in fast[2] if c.kind == "order"]
    by_options: dict[tuple[str, ...], Choice] = {}
    for c in orders:
        assert by_options.setdefault(c.options, c) is c
        assert c.label == "order " + "|".join(sorted(c.options))


class _Pruning(_Recording):
    """Stops the machine at the ``at``-th choice it is asked, as the explorer prunes,
    after reading the event count and flushing the sink as its follower does."""

    def __init__(self, at: int) -> None:
        super().__init__(lambda choice: 0)
        self.at = at

    def choose(self, choice: Choice) -> int:
        pick = super().choose(choice)
        m = self.machine
        if m is not None and len(self.asked) == self.at:
            m.flush()
            m.stop("pruned")
        return pick


@pytest.mark.parametrize("at", [1, 2])
@pytest.mark.parametrize("svc", [4, 5, 6, 7])  # the SVCs stepped to in the chain or at a switch
def test_a_choice_asked_inside_a_program_step_stops_the_run_where_it_did(at: int, svc: int) -> None:
    """A fault choice asked while a program is stepped (``faults.processes``, the
    program wrapper ``faulting_at``) reads the event count, flushes and may stop the
    run: the burst has written its state back by then and stops at its next test."""
    runs = []
    for fast in (True, False):
        sink = _Batches()
        m = Machine(sink=sink)
        m.fast = fast
        chooser = _Pruning(at)
        chooser.machine = m
        m.chooser = chooser
        m.add_pu("a", pool_bytes=4096)
        fault = Choice("fault", "ping svc", ("none", "fault"))
        ask = functools.partial(choose, m, fault)
        m.add_process("a", 1, "ping", faulting_at(_pinger, svc, ask), priority=2)
        m.add_process("a", 2, "pong", faulting_at(_ponger, svc + 1, ask), priority=1)
        reason = m.run(10**9)
        runs.append((reason, final_state(m), chooser.asked, sink.batches))
    assert runs[0] == runs[1]
    assert runs[0][0] == "pruned"


def _pinger(ctx: Context) -> Gen:
    yield Send(2, b"\x00abc")
    while True:
        msg = yield Wait()
        yield Send(msg.sender, msg.data)


def _ponger(ctx: Context) -> Gen:
    while True:
        msg = yield Wait()
        yield Send(msg.sender, msg.data)
