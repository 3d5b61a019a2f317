"""What the explorer reads off a run's flat records: footprints, findings, the final state.

Discussion: the kernel hands its events to the sink as batches of flat records
(``yamabico.trace.records``: a record code, then the event's fields in a fixed
order). Building an event Struct per event costs about as much as the kernel's own
work for it, and of every run the explorer needs only a few fields: the PU of each
event and whether a device was used (a stretch's footprint, at every choice point
of a reduced search), the faults a run met, its messages and its end (its final
state). So these are read off the records themselves; the Structs are built only
for what audits a run event by event (the verifier's invariants, the properties).
Every record's ``pu`` is its third field (after the code and ``t``).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Sequence
from typing import Any, Final

from yamabico.kernel import Machine
from yamabico.kernel.choice import WORLD
from yamabico.trace.records import R_FAULT, R_MSG_RECEIVE, R_MSG_SEND, R_RUN_END, R_SVC, WIDTH

#: A batch of records as a sink keeps it: (seq of its first record, flat fields).
Batch = tuple[int, list[Any]]

_PU: Final = 2  # offset of every record's pu
_END: Final = 1 << 62  # a seq after every event


def footprints(batches: Sequence[Batch], first: int, marks: Sequence[int]) -> list[set[str]]:
    """The footprint of each stretch of events, read off ``batches[first:]``.

    Stretch ``k`` holds the events from ``seq`` ``marks[k]`` to ``marks[k + 1]``, the
    last one every event after it; earlier events are skipped. A footprint is the
    PUs the events name, and ``world`` when a device was used (an ``io`` SVC).
    """
    out: list[set[str]] = [set() for _ in marks]
    if not marks:
        return out
    width = WIDTH
    k, last = 0, len(marks) - 1
    here = out[0]
    nxt = marks[1] if last else _END
    begin = marks[0]
    for seq, r in batches[first:]:
        i, end = 0, len(r)
        while i < end:
            code = r[i]
            if seq >= begin:
                while seq >= nxt:
                    k += 1
                    here = out[k]
                    nxt = marks[k + 1] if k < last else _END
                here.add(r[i + _PU])
                if code == R_SVC and r[i + 4] == "io":
                    here.add(WORLD)
            seq += 1
            i += width[code]
    return out


def final_state(
    machine: Machine, batches: Iterable[Batch], injected: str
) -> tuple[str, list[tuple[str, int, str]]]:
    """A digest of the end of a run that equivalent schedules share, and its findings.

    Message and buffer ids and ``seq`` depend on the interleaving, so they are left
    out: each process's state, whether it faulted, its queue and the messages it
    received and sent (sender or receiver and data, in its own order), each PU's
    pool use and how the run ended. The findings, read in the same pass, are the
    ``(pu, pid, error)`` of every ``fault`` whose error does not contain ``injected``
    (a fault the scenario injected is not a finding).
    """
    faults: list[tuple[str, int, str]] = []
    sends: dict[int, list[Any]] = {}  # msg -> [src_pu, src_pid, data hex]
    received: dict[str, list[object]] = {}
    sent: dict[str, list[object]] = {}
    end = ""
    width = WIDTH
    for _seq, r in batches:
        i, n = 0, len(r)
        while i < n:
            code = r[i]
            if code == R_MSG_SEND:  # t pu msg src_pid dst_pu dst_pid data buf
                pu, src_pid, data = r[i + 2], r[i + 4], r[i + 7].hex()
                sends[r[i + 3]] = [pu, src_pid, data]
                sent.setdefault(f"{pu}/{src_pid}", []).append([r[i + 5], r[i + 6], data])
            elif code == R_MSG_RECEIVE:  # t pu msg pid
                received.setdefault(f"{r[i + 2]}/{r[i + 4]}", []).append(sends[r[i + 3]])
            elif code == R_FAULT:  # t pu pid error
                if injected not in r[i + 4]:
                    faults.append((r[i + 2], r[i + 3], r[i + 4]))
            elif code == R_RUN_END:  # t pu reason t_end
                end = r[i + 3]
            i += width[code]
    procs = {}
    for name, pu in machine.pus.items():
        for pid, proc in pu.procs.items():
            queue = [[q[1][0], q[1][1], q[2].hex()] for q in proc.queue]
            procs[f"{name}/{pid}"] = [proc.state, proc.faulted, queue]
    pools = {name: pu.pool.used for name, pu in machine.pus.items()}
    blob = json.dumps([procs, pools, received, sent, end], sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16], faults
