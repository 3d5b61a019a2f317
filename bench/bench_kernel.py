"""Kernel throughput against SimPy 4 on the same ping-pong workload, in one run.

Two processes on one PU bounce a 4-byte message N times; each computes 100 us of
virtual time per message. yamabico runs with a null sink (the events are still
built, the trace is simply dropped) and with an in-memory list; SimPy runs the
same exchange with two Stores and a timeout per message. Printed: messages per
second of wall time for each and the ratio (goal: yamabico >= 3x SimPy).

    python bench/bench_kernel.py [--messages N] [--repeat R]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Generator
from typing import Any

import simpy

from yamabico.kernel import SVC, Compute, Context, Machine, Send, Wait
from yamabico.trace import ListSink, NullSink
from yamabico.trace.sink import Sink


def yamabico_pingpong(n: int, sink: Sink) -> int:
    """Bounce a message n times between PING and PONG; returns messages sent."""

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

    m = Machine(seed=0, sink=sink)
    m.add_pu("brain", pool_bytes=4096)
    m.add_process("brain", 1, "PING", ping, priority=2)
    m.add_process("brain", 2, "PONG", pong, priority=1)
    m.run(10**15)
    return n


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
    return n


def best_rate(fn: Callable[[], int], repeat: int) -> float:
    """Best messages/s over ``repeat`` runs (the least disturbed by the shared machine)."""
    best = 0.0
    for _ in range(repeat):
        t0 = time.perf_counter()
        count = fn()
        best = max(best, count / (time.perf_counter() - t0))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=100_000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    n = args.messages
    rows = []
    # Interleave the contenders so that machine noise hits all of them alike.
    rates: dict[str, float] = {
        "yamabico (null sink)": 0.0,
        "yamabico (list sink)": 0.0,
        "simpy 4": 0.0,
    }
    for _ in range(args.repeat):
        rates["yamabico (null sink)"] = max(
            rates["yamabico (null sink)"], best_rate(lambda: yamabico_pingpong(n, NullSink()), 1)
        )
        rates["yamabico (list sink)"] = max(
            rates["yamabico (list sink)"], best_rate(lambda: yamabico_pingpong(n, ListSink()), 1)
        )
        rates["simpy 4"] = max(rates["simpy 4"], best_rate(lambda: simpy_pingpong(n), 1))
    for name, rate in rates.items():
        rows.append(
            f"{name:24s} {rate:12,.0f} msg/s  ratio vs simpy {rate / rates['simpy 4']:.2f}x"
        )
    print(f"ping-pong, {n:,} messages, best of {args.repeat}")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
