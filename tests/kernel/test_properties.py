"""Property tests: random programs on random machines obey the kernel's rules.

The checks here replay the trace independently of the verifier package, so a bug
shared by the two cannot hide.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Generator
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from yamabico.kernel import SVC, Alarm, Compute, Context, Machine, Send, Wait
from yamabico.kernel.pool import BufferPool
from yamabico.trace import ListSink
from yamabico.trace.events import (
    BufAlloc,
    BufFree,
    Event,
    Fault,
    MsgDeliver,
    MsgReceive,
    MsgSend,
    Proc,
    State,
)

op = st.one_of(
    st.tuples(st.just("send"), st.integers(0, 11), st.integers(0, 40)),
    st.tuples(st.just("wait")),
    st.tuples(st.just("compute"), st.integers(0, 3_000)),
    st.tuples(st.just("alarm"), st.integers(0, 5_000), st.integers(0, 3)),
    st.tuples(st.just("bad"), st.sampled_from(["long", "self", "nobody"])),
)


def interpreter(ctx: Context) -> Generator[SVC, Any, None]:
    """Run the op list forever; every address in ``servers`` is a send target."""
    ops = ctx.params["ops"]
    targets = ctx.servers
    while True:
        for item in ops:
            name = item[0]
            if name == "send" and targets:
                yield Send(targets[item[1] % len(targets)], bytes([item[2] % 256]) * (item[2] % 7))
            elif name == "wait":
                yield Wait()
            elif name == "compute":
                yield Compute(item[1])
            elif name == "alarm":
                yield Alarm(item[1], bytes(item[2]))
            elif name == "bad":
                kind = item[1]
                dst = ctx.address if kind == "self" else (ctx.pu, 250)
                yield Send(dst, bytes(300) if kind == "long" else b"\x01")
        yield Wait()


@st.composite
def machines(draw: st.DrawFn) -> Machine:
    sink = ListSink()
    m = Machine(seed=draw(st.integers(0, 2**32)), sink=sink)
    n_pus = draw(st.integers(1, 3))
    pus = [f"pu{i}" for i in range(n_pus)]
    for name in pus:
        m.add_pu(name, pool_bytes=draw(st.sampled_from([24, 64, 512])))
    for i in range(1, n_pus):
        m.add_link(
            pus[i - 1],
            pus[i],
            per_msg_us=draw(st.integers(0, 800)),
            per_byte_us=draw(st.integers(0, 50)),
        )
    addresses: list[tuple[str, int]] = []
    for name in pus:
        for pid in draw(st.lists(st.integers(1, 255), min_size=1, max_size=3, unique=True)):
            addresses.append((name, pid))
    for pu, pid in addresses:
        m.add_process(
            pu,
            pid,
            f"{pu}.{pid}",
            interpreter,
            priority=draw(st.integers(0, 4)),
            servers=[a for a in addresses if a != (pu, pid)],
            params={"ops": draw(st.lists(op, min_size=1, max_size=8))},
        )
    for _ in range(draw(st.integers(0, 3))):
        m.job(draw(st.integers(0, 50_000)), draw(st.sampled_from(addresses)), b"\x00")
    return m


def replay_states(events: list[Event]) -> list[str]:
    """Check single-running and priority dispatch at every advance of time."""
    problems: list[str] = []
    prio: dict[tuple[str, int], int] = {}
    state: dict[tuple[str, int], str] = {}
    dead: set[tuple[str, int]] = set()

    def check(t: int) -> None:
        by_pu: dict[str, list[tuple[int, str]]] = {}
        for addr, s in state.items():
            if addr not in dead:
                by_pu.setdefault(addr[0], []).append((prio[addr], s))
        for pu, procs in by_pu.items():
            running = [p for p, s in procs if s == "running"]
            active = [p for p, s in procs if s == "active"]
            if len(running) > 1:
                problems.append(f"t={t}: {len(running)} running on {pu}")
            if active and not running:
                problems.append(f"t={t}: {pu} idle while a process is active")
            if active and running and max(active) > running[0]:
                problems.append(f"t={t}: priority {max(active)} active under {running[0]} on {pu}")

    last_t = 0
    for e in events:
        if e.t > last_t:
            check(last_t)
            last_t = e.t
        if isinstance(e, Proc):
            prio[(e.pu, e.pid)] = e.priority
        elif isinstance(e, State):
            state[(e.pu, e.pid)] = e.to
        elif isinstance(e, Fault):
            dead.add((e.pu, e.pid))
    return problems


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(machines())
def test_random_machines_obey_the_dispatch_rules(m: Machine) -> None:
    m.run(80_000, max_events=4_000)
    events = m.sink.events  # type: ignore[union-attr]
    assert replay_states(events) == []


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(machines())
def test_random_machines_never_lose_or_duplicate_a_message_and_return_every_buffer(
    m: Machine,
) -> None:
    m.run(80_000, max_events=4_000)
    events: list[Event] = m.sink.events  # type: ignore[union-attr]
    sent = [e.msg for e in events if isinstance(e, MsgSend)]
    delivered = Counter(e.msg for e in events if isinstance(e, MsgDeliver))
    received = Counter(e.msg for e in events if isinstance(e, MsgReceive))
    assert len(sent) == len(set(sent))
    assert all(n == 1 for n in delivered.values()) and all(n == 1 for n in received.values())
    assert set(received) <= set(delivered) <= set(sent)
    # Whatever was sent and not delivered is still in a link, holding its source buffer.
    in_links = {
        item.msg
        for _, ab, ba in m.links
        for d in (ab, ba)
        for item in [*d.queue, *([d.on_wire] if d.on_wire else [])]
    }
    assert set(sent) - set(delivered) == in_links
    # Every buffer is freed at most once, and the ones still held are exactly those of
    # queued, in-transit or currently-processed messages.
    freed = Counter(e.buf for e in events if isinstance(e, BufFree))
    assert all(n == 1 for n in freed.values())
    held = {e.buf for e in events if isinstance(e, BufAlloc)} - set(freed)
    expected: set[int] = set()
    for pu in m.pus.values():
        for proc in pu.procs.values():
            expected |= {buf for *_, buf in proc.queue}
            if proc.current_buf is not None:
                expected.add(proc.current_buf)
    for _, ab, ba in m.links:
        for d in (ab, ba):
            expected |= {item.src_buf for item in d.queue}
            if d.on_wire is not None:
                expected.add(d.on_wire.src_buf)
    assert held == expected
    # And each pool's bytes in use are exactly those held buffers' footprints.
    footprint = {
        e.buf: (e.pu, BufferPool.footprint(e.size)) for e in events if isinstance(e, BufAlloc)
    }
    for name, pu in m.pus.items():
        assert pu.pool.used == sum(
            size for buf, (p, size) in footprint.items() if p == name and buf in held
        )
