"""A checker's state copied by hand: what ``Checker.copy`` returns.

The explorer audits the runs of a dfs tree from their parent's verifier state at
their branch point (``yamabico/explore/audit.py``), so the state a checker has
reached after some events must be duplicated, the copy then fed on its own.

Discussion: ``copy.deepcopy`` does this generically, asking every object how to
copy itself and keeping a memo of each one; the state here is a known, small set
of classes (``yamabico.verify.state``, the progress rules' pools, the busy
periods, the used ids), so it is copied field by field, each shared record
(a process, a message, a sender/receiver pair) copied once and linked where the
original links it. What never changes once recorded is shared, not copied: the
events (frozen Structs), the violations (frozen), the address lists a process
was declared with, and the handler table's functions.
"""

from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING

from yamabico.verify.ids import UsedIds
from yamabico.verify.occupancy import Occupancy
from yamabico.verify.progress import PoolSeen, Progress
from yamabico.verify.state import BufState, MsgState, Pair, ProcState, PUState

if TYPE_CHECKING:
    from yamabico.verify.checker import Checker


def copy_checker(c: Checker, into: Checker) -> None:
    """Make ``into`` (a bare instance) a copy of ``c`` that shares no mutable state with it."""
    procs: dict[int, ProcState] = {}  # id(original) -> its copy
    msgs: dict[int, MsgState] = {}
    pairs: dict[int, Pair] = {}

    def proc(p: ProcState) -> ProcState:
        q = procs.get(id(p))
        if q is None:
            q = procs[id(p)] = _copy_proc(p)
            q.current = None if p.current is None else msg(p.current)
        return q

    def msg(m: MsgState) -> MsgState:
        n = msgs.get(id(m))
        if n is None:
            n = msgs[id(m)] = _copy_msg(m)
            pair = pairs.get(id(m.pair))
            if pair is None:
                pair = pairs[id(m.pair)] = _copy_pair(m.pair)
            n.pair = pair
        return n

    def maybe(p: ProcState | None) -> ProcState | None:
        return None if p is None else proc(p)

    d = into.__dict__
    d.update(c.__dict__)  # the scalars, the events, the table (replaced below if mutable)
    into.table = dict(c.table)
    into.pus = {}
    for name, unit in c.pus.items():
        u = PUState.__new__(PUState)
        u.name = unit.name
        u.procs = {pid: proc(p) for pid, p in unit.procs.items()}
        u.running = maybe(unit.running)
        u.others = [proc(p) for p in unit.others]
        u.active = {pid: proc(p) for pid, p in unit.active.items()}
        u.booted = unit.booted
        u.dirty = unit.dirty
        u.last_seq = unit.last_seq
        u.boundary_proc = maybe(unit.boundary_proc)
        u.boundary_since = unit.boundary_since
        u.occupancy = _copy_occupancy(unit.occupancy)
        into.pus[name] = u
    into.msgs = {i: msg(m) for i, m in c.msgs.items()}
    into.bufs = {}
    for i, b in c.bufs.items():
        nb = BufState(b.buf, b.pu, b.msg, b.seq, b.t)
        nb.message = None if b.message is None else msg(b.message)
        nb.is_src = b.is_src
        nb.is_dst = b.is_dst
        into.bufs[i] = nb
    into.pairs = {}
    for key, pair in c.pairs.items():
        q = pairs.get(id(pair))
        if q is None:
            q = pairs[id(pair)] = _copy_pair(pair)
        into.pairs[key] = q
    into.msg_ids = _copy_ids(c.msg_ids)
    into.buf_ids = _copy_ids(c.buf_ids)
    into.counts = list(c.counts)
    into.stored = [list(v) for v in c.stored]
    into.dirty = [into.pus[u.name] for u in c.dirty]
    into.suspects = [(proc(p), at) for p, at in c.suspects]
    into.progress = _copy_progress(c.progress)


def _copy_proc(p: ProcState) -> ProcState:
    q = ProcState.__new__(ProcState)
    q.pu = p.pu
    q.pid = p.pid
    q.name = p.name
    q.priority = p.priority
    q.seq = p.seq
    q.children = p.children  # (never changed once declared)
    q.servers = p.servers
    q.state = p.state
    q.left_running_t = p.left_running_t
    q.wait_svc_t = p.wait_svc_t
    q.queued = p.queued
    q.known = set(p.known)
    q.run_us = p.run_us
    return q  # (its current message is linked by the caller)


def _copy_msg(m: MsgState) -> MsgState:
    n = MsgState.__new__(MsgState)
    n.msg = m.msg
    n.src_pu = m.src_pu
    n.src_pid = m.src_pid
    n.dst_pu = m.dst_pu
    n.dst_pid = m.dst_pid
    n.rcv_pu = m.rcv_pu
    n.rcv_pid = m.rcv_pid
    n.remote = m.remote
    n.carried = m.carried
    n.src_buf = m.src_buf
    n.send_seq = m.send_seq
    n.send_t = m.send_t
    n.t = m.t
    n.phase = m.phase
    n.index = m.index
    return n  # (its pair is linked by the caller)


def _copy_pair(p: Pair) -> Pair:
    q = Pair()
    q.sent, q.delivered, q.received = p.sent, p.delivered, p.received
    return q


def _copy_ids(ids: UsedIds) -> UsedIds:
    out = UsedIds()
    out.starts = list(ids.starts)
    out.ends = list(ids.ends)
    return out


def _copy_occupancy(o: Occupancy) -> Occupancy:
    n = Occupancy.__new__(Occupancy)
    n.window = o.window
    n.t0 = o.t0
    n.since = o.since
    n.reported = o.reported
    n.busy = o.busy
    n.starts = list(o.starts)
    n.ends = list(o.ends)
    n.cum = list(o.cum)
    n.head = o.head
    n.pending = deque(o.pending)
    n.peak_busy = o.peak_busy
    n.peak_start = o.peak_start
    return n


def _copy_progress(pr: Progress) -> Progress:
    out = Progress()
    for pu, pool in pr.pools.items():
        p = PoolSeen()
        p.sizes = dict(pool.sizes)
        p.bytes = pool.bytes
        p.bufs = pool.bufs
        p.most_bytes = pool.most_bytes
        p.most_bufs = pool.most_bufs
        p.last_free_t = pool.last_free_t
        out.pools[pu] = p
    out.lens = dict(pr.lens)
    out.dirs = dict(pr.dirs)
    out.waiting = {d: dict(w) for d, w in pr.waiting.items()}
    out.wire = dict(pr.wire)
    out.dirty = set(pr.dirty)
    out.suspects = dict(pr.suspects)
    return out
