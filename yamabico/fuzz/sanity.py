"""Why a generated machine (a fuzz scenario file) cannot work, before it runs.

The twin of :mod:`yamabico.sim.sanity` for ``yamabico record counterexample-*.toml``
and ``yamabico scenarios --check``: a job aimed at a process the machine does not
have, and a PU whose pool of 0 bytes serves processes that send.
"""

from __future__ import annotations

from yamabico.fuzz.ops import OpSend
from yamabico.fuzz.scenario import FuzzScenario


def check_fuzz_scenario(sc: FuzzScenario) -> list[str]:
    """Every finding about ``sc``, one sentence each (empty when it can work)."""
    found: list[str] = []
    known = {p.address for p in sc.processes}
    for i, job in enumerate(sc.jobs):
        if job.to not in known:
            where, pid = job.to
            found.append(
                f"job {i} (t_us = {job.t_us}) is aimed at {where}/{pid}, "
                "a process the machine does not have"
            )
    for pu in sc.pus:
        senders = [
            p.name
            for p in sc.processes
            if p.pu == pu.name and any(isinstance(o, OpSend) for o in p.ops)
        ]
        if pu.pool_bytes == 0 and senders:
            verb = "sends" if len(senders) == 1 else "send"
            found.append(
                f"PU {pu.name} has a pool of 0 bytes, but {', '.join(senders)} {verb} "
                "from it: every send will fail with ENOBUF"
            )
    return found
