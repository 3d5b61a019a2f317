"""One PU's kernel driven SVC by SVC against the reference model, asserting after every step.

Each rule adds one SVC to one process's program (or one job command); after each
step the machine is run again from power-on (a Machine runs once: the process
set and programs are fixed before boot) and the kernel's whole trace, kind by
kind, and its end state (process states, queues, messages in hand, pool bytes)
must equal the model's.
"""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import HealthCheck, Phase, settings
from hypothesis import strategies as st
from hypothesis.stateful import (
    RuleBasedStateMachine,
    initialize,
    invariant,
    rule,
    run_state_machine_as_test,
)

from yamabico.fuzz.model import Observed, OnePuModel, observe
from yamabico.fuzz.ops import Op
from yamabico.fuzz.scenario import FuzzScenario, JobSpec, ProcessSpec, PuSpec, build_machine
from yamabico.fuzz.strategies import POOLS, ArgBytes, Reach, decode_op
from yamabico.trace.events import Address, BufAlloc
from yamabico.trace.sink import ListSink

from .helpers import plant_fifo_reversed

PU = "pu0"


class OnePuKernelAgainstModel(RuleBasedStateMachine):
    """Grow one PU's programs SVC by SVC; the kernel must behave as the model does."""

    def __init__(self) -> None:
        super().__init__()
        self.pids: list[int] = []
        self.priorities: list[int] = []
        self.ops: dict[int, list[Op]] = {}
        self.jobs: list[JobSpec] = []
        self.pu = PuSpec(PU)

    @initialize(
        pids=st.lists(st.integers(1, 255), min_size=1, max_size=4, unique=True),
        priorities=st.lists(st.integers(0, 3), min_size=4, max_size=4),
        pool=st.sampled_from(POOLS),
        switch_us=st.sampled_from([30, 0]),
        echo=st.booleans(),
    )
    def power_on(
        self, pids: list[int], priorities: list[int], pool: int, switch_us: int, echo: bool
    ) -> None:
        self.pids = pids
        self.priorities = priorities[: len(pids)]
        self.ops = {pid: [] for pid in pids}
        costs = (("switch_us", switch_us),) if switch_us != 30 else ()
        self.pu = PuSpec(PU, pool, ("echo",) if echo else (), costs)

    def _reach(self, pid: int) -> Reach:
        others = tuple((PU, p) for p in self.pids if p != pid)
        free = next(p for p in range(1, 256) if p not in self.pids)
        return Reach((PU, pid), others, (PU, free), None)

    @rule(who=st.integers(0, 3), code=st.integers(0, 255), args=st.binary(max_size=3))
    def issue_svc(self, who: int, code: int, args: bytes) -> None:
        pid = self.pids[who % len(self.pids)]
        self.ops[pid].append(decode_op(code, ArgBytes(args), self._reach(pid), True))

    @rule(t_us=st.integers(0, 20_000), who=st.integers(0, 3), key=st.integers(0, 2))
    def job_command(self, t_us: int, who: int, key: int) -> None:
        to: Address = (PU, self.pids[who % len(self.pids)])
        self.jobs.append(JobSpec(t_us, to, bytes([key])))
        self.jobs.sort(key=lambda j: j.t_us)

    def scenario(self) -> FuzzScenario:
        return FuzzScenario(
            pus=(self.pu,),
            processes=tuple(
                ProcessSpec(
                    PU,
                    pid,
                    f"p{pid}",
                    prio,
                    servers=self._reach(pid).known,
                    ops=tuple(self.ops[pid]),
                )
                for pid, prio in zip(self.pids, self.priorities, strict=True)
            ),
            jobs=tuple(self.jobs),
        )

    @invariant()
    def kernel_behaves_as_the_model(self) -> None:
        if not self.pids:
            return
        scenario = self.scenario()
        sink = ListSink()
        machine = build_machine(scenario, sink=sink)
        machine.run(scenario.until_us)
        model = OnePuModel(scenario)
        want = model.run()
        got = observe(sink.events)
        for f in dataclasses.fields(Observed):
            assert getattr(got, f.name) == getattr(want, f.name), f.name
        unit = machine.pus[PU]
        msg_of = {e.buf: e.msg for e in sink.events if isinstance(e, BufAlloc)}
        kernel_end = {
            pid: (
                p.state,
                p.faulted,
                tuple(q[0] for q in p.queue),
                msg_of[p.current_buf] if p.current_buf is not None else None,
            )
            for pid, p in sorted(unit.procs.items())
        }
        assert kernel_end == model.final_state()
        assert unit.pool.used == model.used
        assert [pid for pid, _ in unit.backlog] == [pid for pid, _ in model.backlog]


OnePuKernelAgainstModel.TestCase.settings = settings(
    max_examples=40,
    stateful_step_count=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
TestOnePuKernelAgainstModel = OnePuKernelAgainstModel.TestCase


def test_the_stateful_test_fails_on_a_planted_bug(monkeypatch: pytest.MonkeyPatch) -> None:
    plant_fifo_reversed(monkeypatch)  # equal priorities newest first
    with pytest.raises(AssertionError):
        run_state_machine_as_test(
            OnePuKernelAgainstModel,
            settings=settings(
                max_examples=40,
                stateful_step_count=25,
                deadline=None,
                database=None,
                phases=(Phase.generate,),  # finding it is the point; shrinking is slow
                suppress_health_check=list(HealthCheck),
            ),
        )
