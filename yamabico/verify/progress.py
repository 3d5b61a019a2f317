"""Progress: what RCS must get done, not only what it must never do.

The other invariants are safety rules: a run that does nothing at all passes
them. These three say that a message RCS holds keeps moving:

* ``link-carries``: "communication between pu's has to be supported": a
  message waiting for its link is put on the wire as soon as the wire is free;
  a message that has crossed is taken in by its destination unless the
  destination's pool is full.
* ``held-message-moves``: "it is freed after the message is processed by the
  receiver": the buffer freed is what a message held for a full pool waits
  for; once there is room it must move.
* ``receiver-woken``: "a process ... can't 'wake up' by itself from wait
  state": so RCS must wake it; the run does not end with a process in wait
  while a message is queued for it (between two instants, ``wait-by-svc``
  judges that; the instant a run ends in has no next one).

Discussion: the trace carries neither link latencies nor pool sizes, so this
module never judges *when* a message should arrive, only what cannot be. A run
that ended ``idle`` had nothing left to do (no arrival, no timer pending): a
message still on a wire then is one that found its destination pool full, and
that is allowed only if it still does not fit. A pool's capacity is at least
what it was once seen to hold: if at the end the pool holds ``S`` bytes in
``n`` buffers and it once held ``S'`` bytes in ``n'`` buffers with ``S + len <=
S'`` and ``n + 1 <= n'``, a buffer for the message fits, whatever the size of a
buffer's descriptor. When several messages are held for one PU, the kernel may
land them in an order the trace cannot show (the order they arrived), so only
a PU all of whose held messages fit is judged.

A free wire with a message waiting is *suspected* at the end of the instant and
*judged* at the next link event on that line (a ``link_tx`` or ``link_rx`` of the
same direction, at a later instant) or at the end of the log. If that event is the
``link_rx`` of the suspected message itself, the message was carried after all (its
``link_tx`` is missing, which ``exactly-once-delivery`` reports): the suspicion is
dropped, so one fault is reported once. Any other link event on the line, or none
before the end, confirms it: the violation keeps the seq and time of the instant
that left the link idle.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Final

from yamabico.trace.events import WAIT, BufAlloc, BufFree, LinkRx, LinkTx, MsgSend
from yamabico.verify import invariants as inv
from yamabico.verify.procs import who
from yamabico.verify.state import ON_WIRE

if TYPE_CHECKING:
    from collections.abc import Callable

    from yamabico.verify.checker import Checker

_NEVER: Final = -1

Direction = tuple[str, str]  # (source PU, destination PU)


class PoolSeen:
    """One PU's pool as the log shows it: what it holds now and what it once held."""

    __slots__ = ("bufs", "bytes", "last_free_t", "most_bufs", "most_bytes", "sizes")

    def __init__(self) -> None:
        self.sizes: dict[int, int] = {}  # held buffer -> its message's length [bytes]
        self.bytes = 0  # held now [bytes of messages]
        self.bufs = 0  # held now
        # Two moments of the run: the most bytes held (and how many buffers then), the
        # most buffers held (and how many bytes then). Each bounds the capacity below.
        self.most_bytes = (0, 0)
        self.most_bufs = (0, 0)
        self.last_free_t = _NEVER  # [us]

    def fits(self, size: int) -> bool:
        """True when the pool has provably room for one more buffer of ``size`` bytes."""
        need = (self.bytes + size, self.bufs + 1)
        return any(need[0] <= s and need[1] <= n for s, n in (self.most_bytes, self.most_bufs))


class Progress:
    """The progress module's own bookkeeping, beside the checker's."""

    __slots__ = ("dirs", "dirty", "lens", "pools", "suspects", "waiting", "wire")

    def __init__(self) -> None:
        self.pools: dict[str, PoolSeen] = {}
        self.lens: dict[int, int] = {}  # remote message -> its length, until it is carried
        # remote message -> the line it was sent on: a link event naming another PU still
        # moves it on its own line (docs/invariants.md, "believe the log")
        self.dirs: dict[int, Direction] = {}
        self.waiting: dict[Direction, dict[int, int]] = {}  # sent, not on the wire: msg -> seq
        self.wire: dict[Direction, int] = {}  # messages on the wire (crossing, or held)
        self.dirty: set[Direction] = set()  # directions changed at the current instant
        # directions left idle with a message waiting, judged at the line's next link
        # event: direction -> (the waiting message, its msg_send seq, the instant [us])
        self.suspects: dict[Direction, tuple[int, int, int]] = {}

    def pool(self, pu: str) -> PoolSeen:
        """The record of ``pu``'s pool, made on first sight."""
        p = self.pools.get(pu)
        if p is None:
            p = self.pools[pu] = PoolSeen()
        return p


# -- the events (each after the checker's own handler) -------------------------------------


def _on_buf_alloc(c: Checker, ev: BufAlloc) -> None:
    pr = c.progress
    p = pr.pools.get(ev.pu) or pr.pool(ev.pu)
    sizes, buf, size = p.sizes, ev.buf, ev.size
    if buf in sizes:
        return  # allocated twice: buffers-freed reports it
    sizes[buf] = size
    held = p.bytes = p.bytes + size
    n = p.bufs = p.bufs + 1
    most = p.most_bytes
    if held > most[0] or (held == most[0] and n > most[1]):
        p.most_bytes = (held, n)
    most = p.most_bufs
    if n > most[1] or (n == most[1] and held > most[0]):
        p.most_bufs = (held, n)


def _on_buf_free(c: Checker, ev: BufFree) -> None:
    pr = c.progress
    p = pr.pools.get(ev.pu) or pr.pool(ev.pu)
    size = p.sizes.pop(ev.buf, None)
    if size is not None:
        p.bytes -= size
        p.bufs -= 1
    p.last_free_t = ev.t


def _on_msg_send(c: Checker, ev: MsgSend) -> None:
    if ev.src_pu == ev.dst_pu:
        return
    pr = c.progress
    d = (ev.src_pu, ev.dst_pu)
    pr.lens[ev.msg] = ev.len
    pr.dirs[ev.msg] = d
    pr.waiting.setdefault(d, {})[ev.msg] = ev.seq
    pr.dirty.add(d)


def _on_link_tx(c: Checker, ev: LinkTx) -> None:
    pr = c.progress
    d = pr.dirs.get(ev.msg, (ev.pu, ev.to_pu))
    if d in pr.suspects:
        _judge(c, d)
    waiting = pr.waiting.get(d)
    if waiting is not None and waiting.pop(ev.msg, None) is not None:
        pr.wire[d] = pr.wire.get(d, 0) + 1
        pr.dirty.add(d)


def _on_link_rx(c: Checker, ev: LinkRx) -> None:
    pr = c.progress
    d = pr.dirs.pop(ev.msg, (ev.from_pu, ev.pu))
    suspect = pr.suspects.get(d)
    if suspect is not None:
        if suspect[0] == ev.msg and ev.msg in pr.waiting.get(d, {}):
            del pr.suspects[d]  # carried after all, with no link_tx: reported elsewhere
        else:
            _judge(c, d)
    if pr.lens.pop(ev.msg, None) is None:
        return
    waiting = pr.waiting.get(d)
    if waiting is not None and waiting.pop(ev.msg, None) is not None:
        pr.dirty.add(d)  # carried with no link_tx: it no longer waits for its line
    elif pr.wire.get(d, 0) > 0:
        pr.wire[d] -= 1
        pr.dirty.add(d)


_EXTRA: Final[dict[type, Callable[[Checker, object], None]]] = {
    BufAlloc: _on_buf_alloc,  # type: ignore[dict-item]
    BufFree: _on_buf_free,  # type: ignore[dict-item]
    MsgSend: _on_msg_send,  # type: ignore[dict-item]
    LinkTx: _on_link_tx,  # type: ignore[dict-item]
    LinkRx: _on_link_rx,  # type: ignore[dict-item]
}


def register(c: Checker) -> None:
    """Hook this module's handlers into the checker's table, after the checker's own."""
    for kind, extra in _EXTRA.items():
        first = c.table[kind]

        def both(
            checker: Checker,
            ev: object,
            first: Callable[[Checker, object], None] = first,
            extra: Callable[[Checker, object], None] = extra,
        ) -> None:
            first(checker, ev)
            extra(checker, ev)

        c.table[kind] = both


# -- the checks ------------------------------------------------------------------------------


def close_instant(c: Checker, t0: int) -> None:
    """After instant ``t0``: suspect every link left idle with a message waiting."""
    pr = c.progress
    for d in sorted(pr.dirty):
        waiting = pr.waiting.get(d)
        if waiting and pr.wire.get(d, 0) == 0 and d not in pr.suspects:
            msg, seq = next(iter(waiting.items()))
            pr.suspects[d] = (msg, seq, t0)
    pr.dirty.clear()


def _judge(c: Checker, d: Direction) -> None:
    """The line ``d`` moved on, or the log ended, without carrying its suspect: report it."""
    msg, seq, t0 = c.progress.suspects.pop(d)
    c.fail(
        inv.LINK_CARRIES,
        seq,
        t0,
        d[0],
        None,
        f"message {msg} waits for the link from {d[0]} to {d[1]}, whose wire carries "
        f"nothing after t={t0} us: a free link must take the head of its line",
    )


def judge_suspects(c: Checker) -> None:
    """At the end of any log: every link still suspected did not carry its message."""
    for d in sorted(c.progress.suspects):
        _judge(c, d)


def check_end(c: Checker, idle: bool) -> None:
    """At the end of a complete log (``idle``: it ended with nothing left to do)."""
    last = c.last
    if last is None:
        return
    if c.progress.dirty:
        close_instant(c, c.now)
    judge_suspects(c)
    # Between two instants wait-by-svc judges a waiting process given a message; the
    # instant the run ends in has no next one, so it is judged here.
    for p, at in c.suspects:
        if p.state == WAIT and p.queued > 0:
            c.fail(
                inv.RECEIVER_WOKEN,
                at,
                last.t,
                p.pu,
                p.pid,
                f"{who(p)} is in wait at the end with {p.queued} message(s) queued for it: "
                "RCS must wake a waiting receiver",
            )
    if idle:
        _check_held(c)


def _check_held(c: Checker) -> None:
    pr = c.progress
    held: dict[str, list[tuple[int, int]]] = {}  # destination PU -> (msg, tx time)
    for m in c.msgs.values():
        if m.remote and m.phase == ON_WIRE:
            held.setdefault(m.dst_pu, []).append((m.msg, m.t))
    last = c.last
    assert last is not None
    for pu in sorted(held):
        pool = pr.pool(pu)
        msgs = sorted(held[pu])
        if not all(pool.fits(pr.lens.get(msg, 255)) for msg, _ in msgs):
            continue  # one does not fit, and the kernel may have tried it first
        msg, t_tx = msgs[0]
        size = pr.lens.get(msg, 255)
        room = (
            f"{pu}'s pool holds {pool.bytes} bytes in {pool.bufs} buffer(s) and once held "
            f"{pool.most_bytes[0]} bytes in {pool.most_bytes[1]}"
        )
        if pool.last_free_t >= t_tx:
            c.fail(
                inv.HELD_MESSAGE_MOVES,
                last.seq,
                last.t,
                pu,
                None,
                f"message {msg} ({size} bytes) is still held for {pu} at the end of an idle "
                f"run, though a buffer was freed there at t={pool.last_free_t} us and {room}",
            )
        else:
            c.fail(
                inv.LINK_CARRIES,
                last.seq,
                last.t,
                pu,
                None,
                f"message {msg} ({size} bytes) went on the wire to {pu} at t={t_tx} us and "
                f"never arrived, though the run ended idle and {room}",
            )
