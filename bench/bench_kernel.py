"""Kernel throughput against SimPy 4 on the same workloads, side by side in one run.

``pingpong``: two processes on one PU bounce a 4-byte message N times, each
computing 100 us of virtual time per message; SimPy runs the same exchange with
two Stores and a timeout per message.

``relay``: the shape of the ``relay`` scenario, busy. A parent on PU ``brain``
(priority 3) drives a child on its own PU and one across a link to PU ``io``
(priority 2): each request makes the child set an alarm; on the alarm it computes
100 us and answers; the parent computes 50 us per answer and sends the next
request. The local child's computing is preempted whenever an answer from across
the link reaches the parent. SimPy runs the same: one ``PreemptiveResource`` per
PU, a FIFO link process with the same latency, alarms as timeouts.

SimPy keeps no trace. yamabico runs with tracing off (``Machine(trace=False)``),
with a null sink (every record built, then dropped), with a list sink (every event
kept in memory as records), the same with the event Structs built afterwards
(``ListSink.events``), and with the MCAP writer (to a temporary file). Printed: the
messages per second of CPU time (``time.process_time``) and of wall time, best of
R runs interleaved, and each ratio to SimPy's (goals: in memory >= 1.0x, tracing
off >= 2.5x, MCAP >= 0.7x). The calibration printed first is the CPU time of
``sum(range(10**8))`` (about 5.2 s on this VM on a usual day). ``--where`` also
prints, per message, the CPU time of each stage of the MCAP path.

    python bench/bench_kernel.py [--messages N] [--repeat R] [--workload pingpong|relay|both]
                                 [--where]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Callable, Generator
from typing import Any

import msgspec
import simpy

from yamabico.kernel import SVC, Alarm, Compute, Context, Machine, Send, Wait
from yamabico.trace import ListSink, NullSink, records
from yamabico.trace.events import Address
from yamabico.trace.sink import Sink
from yamabico.trace.writer import McapWriter

#: A contender: given N, run the workload and return the messages it exchanged.
Runner = Callable[[int], int]


# -- ping-pong ---------------------------------------------------------------------------


def yamabico_pingpong(n: int, sink: Sink | None) -> Machine:
    """Bounce a message n times between PING and PONG."""

    def ping(ctx: Context) -> Generator[SVC, Any, None]:
        yield Send(2, b"\x00abc")
        for _ in range(n // 2):
            msg = yield Wait()
            yield Compute(100)
            yield Send(msg.sender, msg.data)
        while True:
            yield Wait()

    def pong(ctx: Context) -> Generator[SVC, Any, None]:
        while True:
            msg = yield Wait()
            yield Compute(100)
            yield Send(msg.sender, msg.data)

    m = Machine(seed=0, sink=sink, trace=sink is not None)
    m.add_pu("brain", pool_bytes=4096)
    m.add_process("brain", 1, "PING", ping, priority=2)
    m.add_process("brain", 2, "PONG", pong, priority=1)
    m.run(10**15)
    return m


def simpy_pingpong(n: int) -> int:
    """The same exchange in SimPy 4: two mailboxes, a timeout per message."""
    env = simpy.Environment()
    box = {1: simpy.Store(env), 2: simpy.Store(env)}

    def ping() -> Generator[Any, Any, None]:
        box[2].put((1, b"\x00abc"))
        for _ in range(n // 2):
            sender, data = yield box[1].get()
            yield env.timeout(100)
            box[sender].put((1, data))

    def pong() -> Generator[Any, Any, None]:
        while True:
            sender, data = yield box[2].get()
            yield env.timeout(100)
            box[sender].put((2, data))

    env.process(ping())
    env.process(pong())
    env.run()
    return n + 2


# -- relay -------------------------------------------------------------------------------

PARENT: Address = ("brain", 1)
LOCAL: Address = ("brain", 2)
REMOTE: Address = ("io", 1)
LINK_MSG_US, LINK_BYTE_US = 500, 100


def yamabico_relay(n: int, sink: Sink | None) -> Machine:
    """The parent gets n answers from its two children (n requests, n alarms)."""

    def parent(ctx: Context) -> Generator[SVC, Any, None]:
        for kid in ctx.children:
            yield Send(kid, b"\x00")
        for _ in range(n - 2):
            msg = yield Wait()
            yield Compute(50)
            yield Send(msg.sender, b"\x00")
        while True:
            yield Wait()

    def child(ctx: Context) -> Generator[SVC, Any, None]:
        boss: Address = PARENT
        while True:
            msg = yield Wait()
            if msg.from_rcs:
                yield Compute(100)
                yield Send(boss, b"\x01")
            else:
                boss = msg.sender  # register A
                yield Alarm(200, b"\xa0")

    m = Machine(seed=0, sink=sink, trace=sink is not None)
    m.add_pu("brain", pool_bytes=4096)
    m.add_pu("io", pool_bytes=4096)
    m.add_link("brain", "io", per_msg_us=LINK_MSG_US, per_byte_us=LINK_BYTE_US)
    m.add_process("brain", 1, "PARENT", parent, priority=3, children=[REMOTE, LOCAL])
    m.add_process("brain", 2, "LOCAL", child, priority=2)
    m.add_process("io", 1, "REMOTE", child, priority=2)
    m.run(10**15)
    return m


def simpy_relay(n: int) -> int:
    """The same exchange in SimPy 4, with preemptive CPUs, a FIFO link and alarms."""
    env = simpy.Environment()
    cpu = {"brain": simpy.PreemptiveResource(env), "io": simpy.PreemptiveResource(env)}
    box = {a: simpy.Store(env) for a in (PARENT, LOCAL, REMOTE)}
    wire = {"brain": simpy.Store(env), "io": simpy.Store(env)}  # by source PU
    sent = 0

    def send(src: tuple[str, int], dst: tuple[str, int], data: bytes) -> None:
        nonlocal sent
        sent += 1
        if src[0] == dst[0]:
            box[dst].put((src, data))
        else:
            wire[src[0]].put((src, dst, data))

    def link(pu: str) -> Generator[Any, Any, None]:
        while True:
            src, dst, data = yield wire[pu].get()
            yield env.timeout(LINK_MSG_US + LINK_BYTE_US * len(data))
            box[dst].put((src, data))

    def compute(pu: str, priority: int, us: int) -> Generator[Any, Any, None]:
        left: float = us
        while left > 0:
            with cpu[pu].request(priority=-priority) as req:
                yield req
                start = env.now
                try:
                    yield env.timeout(left)
                    left = 0
                except simpy.Interrupt:
                    left -= env.now - start

    def alarm(dst: tuple[str, int], us: int) -> Generator[Any, Any, None]:
        nonlocal sent
        yield env.timeout(us)
        sent += 1
        box[dst].put(((dst[0], 0), b"\xa0"))

    def parent() -> Generator[Any, Any, None]:
        for kid in (REMOTE, LOCAL):
            send(PARENT, kid, b"\x00")
        for _ in range(n - 2):
            sender, _ = yield box[PARENT].get()
            yield from compute("brain", 3, 50)
            send(PARENT, sender, b"\x00")

    def child(me: tuple[str, int]) -> Generator[Any, Any, None]:
        boss = PARENT
        while True:
            sender, _ = yield box[me].get()
            if sender[1] == 0:
                yield from compute(me[0], 2, 100)
                send(me, boss, b"\x01")
            else:
                boss = sender
                env.process(alarm(me, 200))

    for pu in wire:
        env.process(link(pu))
    env.process(parent())
    env.process(child(LOCAL))
    env.process(child(REMOTE))
    env.run()
    return sent


# -- the contenders ------------------------------------------------------------------------


def _mcap(build: Callable[[int, Sink | None], Machine], n: int) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "bench.mcap")
        with McapWriter(path, scenario_name="bench", seed=0) as writer:
            m = build(n, writer)
    return m.messages_sent


def _structs(build: Callable[[int, Sink | None], Machine], n: int) -> int:
    sink = ListSink()
    m = build(n, sink)
    assert len(sink.events) == m.events_emitted
    return m.messages_sent


def contenders(workload: str) -> dict[str, Runner]:
    """Each contender of one workload, SimPy first."""
    build = yamabico_pingpong if workload == "pingpong" else yamabico_relay
    peer = simpy_pingpong if workload == "pingpong" else simpy_relay
    return {
        "simpy 4 (no trace)": peer,
        "yamabico, tracing off": lambda n: build(n, None).messages_sent,
        "yamabico, null sink": lambda n: build(n, NullSink()).messages_sent,
        "yamabico, in memory": lambda n: build(n, ListSink()).messages_sent,
        "yamabico, + Structs": lambda n: _structs(build, n),
        "yamabico, MCAP writer": lambda n: _mcap(build, n),
    }


def measure(runners: dict[str, Runner], n: int, repeat: int) -> dict[str, tuple[float, float]]:
    """Best (cpu, wall) messages/s of each runner, the runners interleaved."""
    best = {name: (0.0, 0.0) for name in runners}
    for _ in range(repeat):
        for name, run in runners.items():
            c0, w0 = time.process_time(), time.perf_counter()
            count = run(n)
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            old = best[name]
            best[name] = (max(old[0], count / cpu), max(old[1], count / wall))
    return best


def calibration() -> float:
    """CPU seconds of ``sum(range(10**8))``: how fast this interpreter runs today."""
    c0 = time.process_time()
    sum(range(10**8))
    return time.process_time() - c0


def where_mcap_time_goes(workload: str, n: int, repeat: int) -> None:
    """Print the CPU time per message of each stage of the MCAP path, best of ``repeat``."""
    build = yamabico_pingpong if workload == "pingpong" else yamabico_relay
    peer = simpy_pingpong if workload == "pingpong" else simpy_relay
    sink = ListSink()
    m = build(n, sink)
    batches = list(sink.batches())
    encoder = msgspec.json.Encoder()

    def events() -> list[list[Any]]:
        return [records.events(seq, batch) for seq, batch in batches]

    built = events()

    def write() -> None:
        with (
            tempfile.TemporaryDirectory() as tmp,
            McapWriter(os.path.join(tmp, "x.mcap"), scenario_name="bench", seed=0) as w,
        ):
            for batch in built:
                w.emit_events(batch)

    stages: dict[str, Callable[[], object]] = {
        "simpy 4 (no trace)": lambda: peer(n),
        "kernel, tracing off": lambda: build(n, None),
        "kernel, records in memory": lambda: build(n, ListSink()),
        "event Structs from records": events,
        "JSON lines (encode_lines)": lambda: [encoder.encode_lines(b) for b in built],
        "writer from Structs (all)": write,
        "MCAP writer, whole run": lambda: _mcap(build, n),
    }
    best = dict.fromkeys(stages, float("inf"))
    for _ in range(repeat):
        for name, run in stages.items():
            c0 = time.process_time()
            run()
            best[name] = min(best[name], time.process_time() - c0)
    msgs = m.messages_sent
    print(f"{workload}: where the MCAP path's CPU time goes, {msgs:,} messages, "
          f"{m.events_emitted / msgs:.1f} events a message, best of {repeat}")  # fmt: skip
    for name, cpu in best.items():
        print(f"{name:28s} {cpu / msgs * 1e6:8.2f} us/message")
    goal = best["simpy 4 (no trace)"] / 0.7
    print(f"{'0.7x SimPy allows':28s} {goal / msgs * 1e6:8.2f} us/message")
    print()


def main() -> None:
    """Run each workload's contenders and print rates and ratios to SimPy."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=100_000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--workload", choices=("pingpong", "relay", "both"), default="both")
    parser.add_argument(
        "--where", action="store_true", help="also split the MCAP path's time by stage"
    )
    args = parser.parse_args()
    workloads = ("pingpong", "relay") if args.workload == "both" else (args.workload,)
    print(f"calibration: sum(range(10**8)) took {calibration():.2f} s of CPU")
    print()
    for workload in workloads:
        if args.where:
            where_mcap_time_goes(workload, args.messages, args.repeat)
        best = measure(contenders(workload), args.messages, args.repeat)
        peer_cpu, peer_wall = best["simpy 4 (no trace)"]
        print(f"{workload}, {args.messages:,} messages, best of {args.repeat}")
        print(f"{'':24s} {'cpu msg/s':>12s} {'ratio':>7s} {'wall msg/s':>12s} {'ratio':>7s}")
        for name, (cpu, wall) in best.items():
            print(
                f"{name:24s} {cpu:12,.0f} {cpu / peer_cpu:6.2f}x "
                f"{wall:12,.0f} {wall / peer_wall:6.2f}x"
            )
        print()


if __name__ == "__main__":
    main()
