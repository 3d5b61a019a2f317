"""Reading speed: yamabico's reader against the mcap reader, side by side on one file.

The file is recorded with McapWriter from a synthetic mix of events. Measured:

* ``mcap iter_messages``: ``make_reader(f).iter_messages()`` (its default, log-time
  order), only iterating, no decoding: the baseline of the verifier's goal;
* ``mcap iter_messages(log_time_order=False)``: the mcap reader's fastest mode;
* ``open_log(path).events()``: iterating *and* decoding and validating every event.

    python bench/bench_read.py [--events 1000000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Callable

from bench_record import record_ours, synthetic_events
from mcap.reader import make_reader

from yamabico.trace.reader import open_log


def mcap_iterate(path: str, *, log_time_order: bool) -> int:
    """Iterate every message with the mcap reader; return how many."""
    n = 0
    with open(path, "rb") as f:
        for _ in make_reader(f).iter_messages(log_time_order=log_time_order):
            n += 1
    return n


def ours_iterate(path: str) -> int:
    """Iterate and decode every event with our reader; return how many."""
    n = 0
    with open_log(path) as log:
        for _ in log.events():
            n += 1
    return n


def best_rate(fn: Callable[[], int], repeat: int) -> float:
    """The best messages per second of ``repeat`` runs of ``fn``."""
    best = float("inf")
    n = 0
    for _ in range(repeat):
        start = time.perf_counter()
        n = fn()
        best = min(best, time.perf_counter() - start)
    return n / best


def main() -> None:
    """Record one file, read it three ways, print events/s and the ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--events", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "bench.mcap")
        record_ours(path, list(synthetic_events(args.events)))
        print(f"{args.events} events, {os.path.getsize(path):,} bytes; best of {args.repeat}")
        ordered = best_rate(lambda: mcap_iterate(path, log_time_order=True), args.repeat)
        unordered = best_rate(lambda: mcap_iterate(path, log_time_order=False), args.repeat)
        ours = best_rate(lambda: ours_iterate(path), args.repeat)
    print(f"mcap iter_messages()                    {ordered:>12,.0f} msg/s")
    print(f"mcap iter_messages(log_time_order=False) {unordered:>11,.0f} msg/s")
    print(f"yamabico open_log().events() (decoded)  {ours:>12,.0f} events/s")
    print(f"ratio vs iter_messages()                {ours / ordered:.2f}x")
    print(f"ratio vs iter_messages(unordered)       {ours / unordered:.2f}x")


if __name__ == "__main__":
    main()
