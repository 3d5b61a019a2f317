"""Findings about a generated machine: a job to nobody, a pool of 0 bytes with senders."""

from __future__ import annotations

import dataclasses

from yamabico.fuzz.ops import OpSend
from yamabico.fuzz.sanity import check_fuzz_scenario
from yamabico.fuzz.scenario import FuzzScenario, JobSpec, ProcessSpec, PuSpec


def machine(pool: int = 64, to: tuple[str, int] = ("a", 1)) -> FuzzScenario:
    sender = ProcessSpec("a", 1, "P", 10, ops=(OpSend(("a", 2), 4, 0),))
    receiver = ProcessSpec("a", 2, "Q", 10)
    return FuzzScenario(
        pus=(PuSpec("a", pool_bytes=pool),),
        processes=(sender, receiver),
        jobs=(JobSpec(0, to),),
    )


def test_a_machine_that_can_work_has_no_finding() -> None:
    assert check_fuzz_scenario(machine()) == []


def test_a_job_aimed_at_a_process_that_does_not_exist() -> None:
    (finding,) = check_fuzz_scenario(machine(to=("a", 9)))
    assert "job 0 (t_us = 0) is aimed at a/9" in finding


def test_a_pool_of_0_bytes_with_senders() -> None:
    (finding,) = check_fuzz_scenario(machine(pool=0))
    assert "PU a has a pool of 0 bytes, but P sends from it" in finding
    quiet = dataclasses.replace(machine(pool=0), processes=(ProcessSpec("a", 1, "P", 10),))
    assert check_fuzz_scenario(dataclasses.replace(quiet, jobs=())) == []
