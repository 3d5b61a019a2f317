"""The pass after shrinking: whole processes, then single ops, deleted while the run fails
the same way."""

from __future__ import annotations

from yamabico.fuzz.ops import OpSleep
from yamabico.fuzz.reduce import reduce_failure, without_process
from yamabico.fuzz.scenario import FuzzScenario

from .helpers import ping_pong


def _fails_while_the_child_sleeps(s: FuzzScenario) -> tuple[list[str], str]:
    """A stand-in run: it fails while pu1/7 exists and pu1/9 still sleeps."""
    procs = {p.address: p for p in s.processes}
    low = procs.get(("pu1", 9))
    bad = ("pu1", 7) in procs and low is not None and any(isinstance(o, OpSleep) for o in low.ops)
    return (["model-agreement"] if bad else []), s.name


def test_reduction_keeps_only_what_the_failure_needs() -> None:
    smallest, kept, runs = reduce_failure(
        ping_pong(), ["model-agreement"], _fails_while_the_child_sleeps
    )
    assert kept == "ping-pong"
    assert [p.address for p in smallest.processes] == [("pu1", 7), ("pu1", 9)]
    assert [p.ops for p in smallest.processes] == [(), (OpSleep(500),)]
    assert smallest.jobs == ()  # the job command to pu1/9 went with nothing: it was not needed
    assert 0 < runs <= 200


def test_reduction_keeps_the_machine_when_the_failure_changes() -> None:
    # A smaller machine that fails another way (or not at all) is not the same bug.
    s = ping_pong()
    smallest, kept, _ = reduce_failure(s, ["known-addressees"], _fails_while_the_child_sleeps)
    assert (smallest, kept) == (s, None)


def test_a_process_goes_with_every_reference_to_it() -> None:
    s = without_process(ping_pong(), 1)  # the child pu1/7
    assert [p.address for p in s.processes] == [("pu0", 1), ("pu1", 9)]
    assert s.processes[0].children == ()
    assert [j.to for j in s.jobs] == [("pu1", 9)]
    assert [j.to for j in without_process(ping_pong(), 2).jobs] == []
