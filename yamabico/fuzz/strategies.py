"""Hypothesis strategies that generate whole machines as :class:`FuzzScenario` data.

A machine has 1..``max_pus`` PUs joined by links of random latencies (a pair of
PUs may stay unlinked, so ENOLINK is reachable), processes with random one-byte
pids and priorities (few distinct values, so equal priorities meet), a parent to
child hierarchy that is acyclic by construction (a child is declared after its
parent) and servers, and one instruction list per process drawn from the SVC
set, including bad calls: over-long messages, unknown pids and PUs, a send to
oneself, negative times, a missing device, a fault. Job commands come at random
times. Everything shrinks towards fewer PUs, processes, ops and jobs, and towards
``wait`` as the simplest op, so a counterexample ends up small.

Generated programs respect the paper's rules for *programs* (they send only to
their children, servers and the sender of the last message: "a parent always
knows its children's process id"), so an invariant that fails on a generated run
points at the kernel.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from hypothesis import strategies as st

from yamabico.fuzz.ops import (
    ECHO_DEVICE,
    Op,
    OpAlarm,
    OpCompute,
    OpFault,
    OpIo,
    OpSend,
    OpSleep,
    OpWait,
    Target,
)
from yamabico.fuzz.scenario import FuzzScenario, JobSpec, LinkSpec, ProcessSpec, PuSpec
from yamabico.trace.events import Address

POOLS: Final = (2048, 256, 64, 24)  # [bytes]: from roomy to a few small buffers (ENOBUF)
NOWHERE: Final = ("nowhere", 1)  # an address on no PU: ENOPROC


@dataclass(frozen=True, slots=True)
class GenConfig:
    """How big generated machines get."""

    max_pus: int = 3
    max_processes: int = 6
    min_ops: int = 0
    max_ops: int = 12
    max_jobs: int = 3
    bad_calls: bool = True  # over-long messages, unknown pids, send to self, faults


@dataclass(frozen=True, slots=True)
class Reach:
    """The addresses a process's ops may name."""

    me: Address
    known: tuple[Address, ...]  # children and servers
    unknown_pid: Address  # a pid nobody has on the process's PU: ENOPROC
    unlinked: Address | None  # a process on a PU no link reaches: ENOLINK


def _free_pid(used: set[int]) -> int:
    return next(pid for pid in range(1, 256) if pid not in used)


class ArgBytes:
    """The argument bytes of a program, consumed in order (0 once they run out)."""

    __slots__ = ("data", "i")

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.i = 0

    def next(self) -> int:
        i = self.i
        self.i = i + 1
        return self.data[i] if i < len(self.data) else 0


def decode_op(code: int, args: ArgBytes, reach: Reach, bad_calls: bool) -> Op:
    """One instruction from its code byte; low codes are the simple, well-behaved ones.

    Discussion: Hypothesis draws a program as two byte strings (codes and
    arguments) rather than as one draw per field: a byte string is one choice,
    ten times cheaper to generate, and its shrinker deletes bytes (ops) and
    lowers them (towards ``wait``, short messages, small times).
    """
    if not bad_calls:
        code = code * 200 // 256  # the codes of bad calls (200..255) never come
    if code < 12:
        return OpWait()  # rare: a plain wait may wait for ever, and the program stops there
    if code < 72:
        return OpSleep(80 * args.next())  # 0..20 ms: a cycle time
    length = args.next() % 7
    key = args.next() % 4  # the paper's keys: 0 start, 1 stop, 2 change parameter
    if code < 128 and reach.known:
        return OpSend(reach.known[args.next() % len(reach.known)], length, key)
    if code < 148:
        return OpSend("sender", length, key)  # answer register A
    if code < 172:
        return OpCompute(12 * args.next())  # 0..3 ms
    if code < 192:
        return OpAlarm(80 * args.next(), length % 4, key)
    if code < 200:
        return OpIo(ECHO_DEVICE, length)
    # Bad calls: each must come back as an error status or a fault, never a crash.
    if code < 210:
        return OpSend("self", length, key)  # ESELF
    if code < 220:
        return OpSend(reach.unknown_pid, length, key)  # ENOPROC
    if code < 228:
        return OpSend(reach.unlinked or NOWHERE, length, key)  # ENOLINK, or ENOPROC
    if code < 238:
        dst: Target = reach.known[0] if reach.known else "sender"
        return OpSend(dst, 256 + args.next() % 45, key)  # EINVAL: "from 0 to 255"
    if code < 246:
        return (OpCompute(-1), OpAlarm(-1, 0, 0), OpAlarm(0, 256, 0))[args.next() % 3]
    if code < 252 or args.next() >= 64:
        return OpIo("nodev", length)  # ENODEV
    return OpFault()  # one op in ~256: a fault ends the program


def _bits(mask: int, items: list[Address]) -> tuple[Address, ...]:
    return tuple(sorted(a for k, a in enumerate(items) if mask >> k & 1))


@st.composite
def machines(draw: st.DrawFn, config: GenConfig | None = None) -> FuzzScenario:
    """A whole machine: PUs, links, processes with programs, and job commands.

    Discussion: every Hypothesis draw costs about as much as running a dozen SVCs,
    so related fields share one integer draw (decoded in mixed radix, so that
    shrinking the integer shrinks the fields) and sets are bit masks.
    """
    cfg = config or GenConfig()
    n_pus = draw(st.integers(1, cfg.max_pus))
    pus = []
    for i in range(n_pus):
        x = draw(st.integers(0, 15))  # pool (2 bits), echo device, no switch cost
        devices = (ECHO_DEVICE,) if x & 4 else ()
        costs = (("switch_us", 0),) if x & 8 else ()
        pus.append(PuSpec(f"pu{i}", POOLS[x & 3], devices, costs))
    links = []
    for i in range(n_pus):
        for j in range(i + 1, n_pus):
            x = draw(st.integers(0, 5 * 1001 * 51 - 1))
            if x % 5 < 4:  # most pairs are linked; shrinks to linked
                per_msg, per_byte = x // 5 % 1001, x // 5005  # [us], [us/byte]
                links.append(LinkSpec(f"pu{i}", f"pu{j}", per_msg, per_byte))
    linked = {(lk.a, lk.b) for lk in links} | {(lk.b, lk.a) for lk in links}

    # (PU and priority, pid): few distinct priorities, so that equal ones meet.
    headers = draw(
        st.lists(
            st.tuples(st.integers(0, 8 * n_pus - 1), st.integers(1, 255)),
            min_size=1,
            max_size=cfg.max_processes,
            unique_by=lambda h: (h[0] // 8, h[1]),
        )
    )
    addrs: list[Address] = [(f"pu{x // 8}", pid) for x, pid in headers]
    n = len(addrs)
    used: dict[str, set[int]] = {}
    for pu_name, pid in addrs:
        used.setdefault(pu_name, set()).add(pid)

    processes = []
    for i, (x, pid) in enumerate(headers):
        me = addrs[i]
        later, others = addrs[i + 1 :], addrs[:i] + addrs[i + 1 :]
        # A child is declared after its parent: the hierarchy is acyclic by construction.
        children = _bits(draw(st.integers(0, 2 ** len(later) - 1)), later) if later else ()
        servers: tuple[Address, ...] = ()
        if others:
            known = set(children)
            mask = draw(st.integers(0, 2 ** len(others) - 1))
            servers = tuple(a for a in _bits(mask, others) if a not in known)
        reachable = [a for a in children + servers if a[0] == me[0] or (me[0], a[0]) in linked]
        unlinked = next((a for a in addrs if a[0] != me[0] and (me[0], a[0]) not in linked), None)
        reach = Reach(me, tuple(reachable), (me[0], _free_pid(used[me[0]])), unlinked)
        codes = draw(st.binary(min_size=cfg.min_ops, max_size=cfg.max_ops))
        args = ArgBytes(draw(st.binary(max_size=3 * cfg.max_ops)))
        ops = tuple(decode_op(code, args, reach, cfg.bad_calls) for code in codes)
        processes.append(ProcessSpec(me[0], pid, f"p{pid}", x % 8, children, servers, ops))

    jobs = []
    for x in draw(st.lists(st.integers(0, 50_001 * n * 3 - 1), max_size=cfg.max_jobs)):
        t_us, rest = x % 50_001, x // 50_001
        jobs.append(JobSpec(t_us, addrs[rest % n], bytes([rest // n])))  # keys 0..2
    jobs.sort(key=lambda j: j.t_us)
    return FuzzScenario(
        pus=tuple(pus), processes=tuple(processes), links=tuple(links), jobs=tuple(jobs)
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
