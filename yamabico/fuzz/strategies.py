"""Hypothesis strategies that generate whole machines as :class:`FuzzScenario` data.

A machine is drawn as a few byte strings and decoded by
:mod:`~yamabico.fuzz.blueprint` (which says what each byte means): 1..4 PUs,
linked most of the time; swarm testing (each machine enables a random subset of
features: sends, replies to register A, bursts, alarms, job commands, tight
pools, times on one grid, free SVCs, bad calls, ...); pools sized to what the
machine sends; processes with one-byte pids and few distinct priorities, a
parent to child hierarchy that is acyclic by construction (a child is declared
after its parent) and servers. Everything shrinks towards fewer PUs, processes,
ops, jobs and features, so a counterexample ends up small.

Generated programs respect the paper's rules for *programs* (they send only to
their children, servers and the sender of the last message: "a parent always
knows its children's process id"), so an invariant that fails on a generated run
points at the kernel.
"""

from __future__ import annotations

from dataclasses import dataclass

from hypothesis import strategies as st

from yamabico.fuzz.blueprint import (
    HEAD_BYTES,
    JOB_BYTES,
    OP_BYTES,
    PROCESS_HEAD_BYTES,
    WIRE_BYTES,
    decode,
)
from yamabico.fuzz.decode import NOWHERE, POOLS, ArgBytes, Reach, decode_op
from yamabico.fuzz.scenario import FuzzScenario

__all__ = [
    "NOWHERE",
    "POOLS",
    "ArgBytes",
    "GenConfig",
    "Reach",
    "decode_op",
    "machines",
    "one_pu_machines",
]


@dataclass(frozen=True, slots=True)
class GenConfig:
    """How big generated machines get."""

    max_pus: int = 4
    max_processes: int = 6
    min_ops: int = 0
    max_ops: int = 12
    max_jobs: int = 3
    bad_calls: bool = True  # over-long messages, unknown pids, send to self, faults


@st.composite
def machines(draw: st.DrawFn, config: GenConfig | None = None) -> FuzzScenario:
    """A whole machine: PUs, links, processes with programs, and job commands.

    Discussion: every Hypothesis draw costs about as much as running a dozen
    SVCs, so a machine is a handful of byte strings (one for the machine's
    shape and features, one for its links, one per process, one for its jobs),
    decoded by :func:`yamabico.fuzz.blueprint.decode`. (The shape, links and jobs
    as one string are cheaper to draw, but a campaign then ran bigger machines and
    fewer of them a second: docs/fuzzing.md.)
    """
    cfg = config or GenConfig()
    head = draw(st.binary(min_size=HEAD_BYTES, max_size=HEAD_BYTES))
    wires = draw(st.binary(min_size=WIRE_BYTES * 6, max_size=WIRE_BYTES * 6))
    size = PROCESS_HEAD_BYTES + OP_BYTES * cfg.max_ops
    bodies = draw(
        st.lists(
            st.binary(min_size=size, max_size=size),
            min_size=min(2, cfg.max_processes),
            max_size=cfg.max_processes,
        )
    )
    jobs = draw(st.binary(min_size=JOB_BYTES * cfg.max_jobs, max_size=JOB_BYTES * cfg.max_jobs))
    return decode(
        head,
        wires,
        bodies,
        jobs,
        max_pus=cfg.max_pus,
        min_ops=cfg.min_ops,
        max_ops=cfg.max_ops,
        max_jobs=cfg.max_jobs,
        bad_calls=cfg.bad_calls,
    )


@st.composite
def one_pu_machines(draw: st.DrawFn, config: GenConfig | None = None) -> FuzzScenario:
    """A machine of one PU (what the reference model covers)."""
    cfg = config or GenConfig()
    one = GenConfig(
        max_pus=1,
        max_processes=cfg.max_processes,
        min_ops=cfg.min_ops,
        max_ops=cfg.max_ops,
        max_jobs=cfg.max_jobs,
        bad_calls=cfg.bad_calls,
    )
    return draw(machines(one))
