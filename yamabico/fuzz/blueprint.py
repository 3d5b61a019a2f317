"""Compact machine descriptions: a few byte strings decoded into a whole machine.

Hypothesis draws a machine as a handful of byte strings (:mod:`strategies`),
and this module, which knows nothing of Hypothesis, builds the
:class:`FuzzScenario` from them. A byte string is one choice for Hypothesis,
far cheaper to generate than one draw per field, and its shrinker deletes bytes
(ops, processes) and lowers them; every field here is decoded so that a lower
byte means a simpler machine (fewer PUs, fewer features, roomier pools, plain
``sleep`` ops).

The description, byte by byte:

* ``head`` (:data:`HEAD_BYTES`): the number of PUs; the *swarm* of features
  this machine may use (:class:`Feature`; each example enables a random subset,
  so rare combinations are not drowned by common ones); the message length all
  messages share when :attr:`Feature.UNIFORM` is on; the time quantum when
  :attr:`Feature.ALIGNED` is on; how many messages a tight pool holds, and by how
  much it misses (exactly full, one byte short, one byte spare), and which
  PUs keep a roomy pool.
* ``wires``: two bytes per pair of PUs (latencies, and whether it is linked).
* one string per process: its PU and pid, priority, children and servers
  (bit masks), how many ops it runs, then its ops, three bytes each (kind, two
  arguments; three zero bytes are no op).
* ``jobs``: three bytes per job command (time, addressee, key); ``head`` says
  how many are used.

Strings have a fixed size (a byte says how much of them is used): Hypothesis
draws a string of varying size one byte and one stop-or-go decision at a
time, so fixed sizes are cheaper, and its shrinker lowers the count bytes
instead of deleting bytes.

Corners the decoding aims at: machines of 2..4 PUs, linked most of the time;
pools sized to the messages the machine sends (``k`` messages exactly, or one
byte short); bursts of sends to one remote process (all at one instant when
SVCs cost 1 us); times on a grid (alarms, jobs, link latencies, cycle
times, SVC costs), so that alarms and job commands collide with deliveries;
replies to register A across links.
"""

from __future__ import annotations

import enum
import functools
from collections.abc import Sequence
from typing import Final

from yamabico.fuzz.decode import ArgBytes, Reach, decode_op
from yamabico.fuzz.ops import (
    ECHO_DEVICE,
    Op,
    OpAlarm,
    OpCompute,
    OpIo,
    OpSend,
    OpSleep,
    OpWait,
)
from yamabico.fuzz.scenario import FuzzScenario, JobSpec, LinkSpec, ProcessSpec, PuSpec
from yamabico.kernel.pool import BUF_HEADER_BYTES
from yamabico.trace.events import Address

HEAD_BYTES: Final = 7
PROCESS_HEAD_BYTES: Final = 5
OP_BYTES: Final = 3
JOB_BYTES: Final = 3
WIRE_BYTES: Final = 2
ROOMY_POOL: Final = 2048  # [bytes] the kernel's default
N_PUS: Final = (1, 2, 2, 3, 3, 4, 2, 4)  # by head[0] % 8: mostly several PUs; 0 shrinks to one
# The cheapest SVCs the kernel allows (every SVC costs >= 1 us): a burst leaves 1 us apart.
CHEAP_COSTS: Final = (
    ("alarm_us", 1),
    ("send_per_byte_us", 0),
    ("send_us", 1),
    ("switch_us", 0),
    ("wait_us", 1),
)


class Feature(enum.IntFlag):
    """What a machine may use; a bit set in ``head[1..2]`` enables it (swarm testing)."""

    SEND = 1 << 0  # sends to children and servers
    REPLY = 1 << 1  # answers to register A (the sender of the last message)
    TIGHT = 1 << 2  # pools sized to what the machine sends (exactly full, one byte short)
    BURST = 1 << 3  # several sends in a row to one process, preferably on another PU
    ALARM = 1 << 4  # alarms with data
    JOBS = 1 << 5  # job commands from RCS
    ALIGNED = 1 << 6  # every time on one grid: collisions of alarms, jobs and arrivals
    CHEAP_SVC = 1 << 7  # SVCs cost 1 us: a burst leaves within a few us
    COMPUTE = 1 << 8
    UNIFORM = 1 << 9  # every message of one length (so "exactly full" is exact)
    WAIT = 1 << 10  # plain waits (may wait for ever)
    IO = 1 << 11  # the echo device
    BAD = 1 << 12  # bad calls: each must come back as an error status or a fault
    UNLINKED = 1 << 13  # a pair of PUs may stay unlinked (ENOLINK)
    EQUAL = 1 << 14  # two priorities only: equal priorities meet often


def _grid_costs(quantum: int) -> tuple[tuple[str, int], ...]:
    """Every SVC costs one quantum, nothing per byte, no switch cost."""
    costs = dict.fromkeys(("alarm_us", "compute_us", "io_us", "send_us", "wait_us"), quantum)
    costs.update(send_per_byte_us=0, switch_us=0)
    return tuple(sorted(costs.items()))


def _bits(mask: int, items: Sequence[Address]) -> tuple[Address, ...]:
    return tuple(sorted(a for k, a in enumerate(items) if mask >> k & 1))


def decode(
    head: bytes,
    wires: bytes,
    processes: Sequence[bytes],
    jobs: bytes,
    *,
    max_pus: int = 4,
    min_ops: int = 0,
    max_ops: int = 12,
    max_jobs: int = 3,
    bad_calls: bool = True,
) -> FuzzScenario:
    """The machine a compact description stands for (see the module docstring)."""
    head = head.ljust(HEAD_BYTES, b"\0")
    n_pus = min(N_PUS[head[0] % 8], max_pus)
    features = Feature(head[1] | head[2] << 8)
    if not bad_calls:
        features &= ~Feature.BAD
    uniform_len = head[3] % 7  # [bytes]
    quantum = 100 * (1 + head[4] % 10)  # [us]
    per_pool = 1 + head[5] % 4  # messages a tight pool holds
    miss = (0, -1, 1, 0)[head[5] >> 2 & 3]  # exactly full, one byte short, one spare
    # PU i's pool is roomy when bit i of both head[6] and head[5] >> 4 is set: 3 in 4 tight.
    roomy_pus = head[6] & head[5] >> 4 & 15
    n_jobs = (head[6] >> 4) % (max_jobs + 1)
    names = [f"pu{i}" for i in range(n_pus)]
    aligned = Feature.ALIGNED in features

    if Feature.TIGHT in features:
        features |= Feature.UNIFORM  # so that "exactly full" is exact
        if head[3] >= 128:
            uniform_len = 0  # as long as a sleep's alarm: every buffer the same size
    length = uniform_len if Feature.UNIFORM in features else 3
    tight = BUF_HEADER_BYTES * per_pool + length * per_pool + miss
    pus = []
    for i, name in enumerate(names):
        pool = tight if Feature.TIGHT in features and not roomy_pus >> i & 1 else ROOMY_POOL
        devices = (ECHO_DEVICE,) if Feature.IO in features else ()
        if aligned:  # every event on the grid: arrivals, alarms and jobs collide
            costs = _grid_costs(quantum)
        elif Feature.CHEAP_SVC in features:
            costs = CHEAP_COSTS
        else:
            costs = ()
        pus.append(PuSpec(name, max(pool, 0), devices, costs))

    links = []
    k = 0
    for i in range(n_pus):
        for j in range(i + 1, n_pus):
            w = wires[k : k + WIRE_BYTES].ljust(WIRE_BYTES, b"\0")
            k += WIRE_BYTES
            if Feature.UNLINKED in features and w[0] >= 192:
                continue
            if aligned:
                per_msg, per_byte = quantum * (w[0] % 4), 0
            else:
                per_msg, per_byte = 4 * w[0], w[1] % 51  # [us], [us/byte]
            links.append(LinkSpec(names[i], names[j], per_msg, per_byte))
    linked = {(lk.a, lk.b) for lk in links} | {(lk.b, lk.a) for lk in links}

    # Headers first: every address must be known before programs name them.
    addrs: list[Address] = []
    used: dict[str, set[int]] = {}
    bodies = [p.ljust(PROCESS_HEAD_BYTES, b"\0") for p in processes]
    for body in bodies:
        pu = names[body[0] % n_pus]
        taken = used.setdefault(pu, set())
        pid = 1 + (body[0] // 4) % 250
        while pid in taken:
            pid = pid % 255 + 1
        taken.add(pid)
        addrs.append((pu, pid))

    out = []
    for i, body in enumerate(bodies):
        me = addrs[i]
        later, others = addrs[i + 1 :], addrs[:i] + addrs[i + 1 :]
        children = _bits(body[2], later)
        servers = tuple(a for a in _bits(body[3], others) if a not in children)
        reachable = [a for a in children + servers if a[0] == me[0] or (me[0], a[0]) in linked]
        unlinked = next((a for a in addrs if a[0] != me[0] and (me[0], a[0]) not in linked), None)
        free_pid = next(p for p in range(1, 256) if p not in used[me[0]])
        reach = Reach(me, tuple(reachable), (me[0], free_pid), unlinked)
        priority = body[1] % 2 if Feature.EQUAL in features else body[1] % 8
        n_ops = min_ops + body[4] % (max_ops - min_ops + 1)
        code = body[PROCESS_HEAD_BYTES : PROCESS_HEAD_BYTES + OP_BYTES * n_ops]
        ops = _ops(code, reach, features, uniform_len, quantum)
        out.append(ProcessSpec(me[0], me[1], f"p{me[1]}", priority, children, servers, ops))

    job_specs = []
    if Feature.JOBS in features:
        n = len(addrs)
        for k in range(0, min(len(jobs), JOB_BYTES * n_jobs) - JOB_BYTES + 1, JOB_BYTES):
            t0, t1, who = jobs[k], jobs[k + 1], jobs[k + 2]
            t_us = quantum * (t0 % 16) if aligned else (t0 << 8 | t1) * 50_000 // 65_536
            job_specs.append(JobSpec(t_us, addrs[who % n], bytes([who // n % 3])))
        job_specs.sort(key=lambda j: j.t_us)
    return FuzzScenario(
        pus=tuple(pus), processes=tuple(out), links=tuple(links), jobs=tuple(job_specs)
    )


_KINDS: Final = (
    ("wait", Feature.WAIT),
    ("send", Feature.SEND),
    ("reply", Feature.REPLY),
    ("compute", Feature.COMPUTE),
    ("alarm", Feature.ALARM),
    ("burst", Feature.BURST),
    ("io", Feature.IO),
    ("bad", Feature.BAD),
)


# Ops are frozen values: one instance per distinct op serves every machine (building
# them was a good part of decoding a machine).
_sleep: Final = functools.lru_cache(maxsize=4096)(OpSleep)
_send: Final = functools.lru_cache(maxsize=4096)(OpSend)
_compute: Final = functools.lru_cache(maxsize=4096)(OpCompute)
_alarm: Final = functools.lru_cache(maxsize=4096)(OpAlarm)
_WAIT_OP: Final = OpWait()


def _ops(
    body: bytes, reach: Reach, features: Feature, uniform_len: int, quantum: int
) -> tuple[Op, ...]:
    kinds = ["sleep"] + [name for name, f in _KINDS if f in features]
    aligned = Feature.ALIGNED in features
    uniform = Feature.UNIFORM in features
    known = reach.known
    remote = tuple(a for a in known if a[0] != reach.me[0]) or known  # (known: none remote)
    ops: list[Op] = []
    add = ops.append
    n = len(kinds)
    for k in range(0, len(body) - OP_BYTES + 1, OP_BYTES):
        code, a, b = body[k], body[k + 1], body[k + 2]
        if not (code or a or b):
            continue  # an all-zero op is no op: the shrinker deletes an op by zeroing it
        kind = kinds[code * n >> 8]
        length = uniform_len if uniform else a % 7
        key = (a >> 3) % 4  # the paper's keys: 0 start, 1 stop, 2 change parameter
        if kind == "sleep":
            add(_sleep(quantum * (a % 16) if aligned else 80 * a))
        elif kind == "wait":
            add(_WAIT_OP)
        elif kind == "send" and known:
            # Three sends in four go to another PU when the process knows one there.
            pick = remote if b & 3 and remote is not known else known
            add(_send(pick[(b >> 2) % len(pick)], length, key))
        elif kind == "reply" or kind == "send":
            add(_send("sender", length, key))
        elif kind == "compute":
            add(_compute(quantum * (a % 4) if aligned else 12 * a))
        elif kind == "alarm":
            us = quantum * (b % 16) if aligned else 80 * b
            add(_alarm(us, length % 4 if not uniform else length, key))
        elif kind == "burst" and remote:
            ops += [_send(remote[b % len(remote)], length, key)] * (2 + b // 64)
        elif kind == "burst":
            ops += [_send("sender", length, key)] * (2 + b // 64)
        elif kind == "io":
            ops.append(OpIo(ECHO_DEVICE, length))
        else:  # bad calls, decoded as the classic generator does (codes 200..255)
            ops.append(decode_op(200 + b % 56, ArgBytes(bytes((a, b))), reach, True))
    return tuple(ops)
