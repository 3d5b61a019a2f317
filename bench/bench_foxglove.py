"""What Foxglove's channels cost a recording: ``record`` with and without them, one run.

Records a built-in scenario (default: the maze, to its exit) in this process, with the
Foxglove channels and with ``foxglove=False``, alternating, best of ``--repeat``; prints
wall and processor time (``time.process_time``) and the size of each log.

    python bench/bench_foxglove.py [--scenario maze] [--repeat 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from yamabico.sim import builtins
from yamabico.sim.recording import record


def main() -> None:
    """Record the scenario both ways and print the times, sizes and ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="maze")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    scenario = builtins.load(args.scenario)
    best: dict[bool, tuple[float, float]] = {}
    sizes: dict[bool, int] = {}
    events = 0
    with tempfile.TemporaryDirectory(prefix="bench-foxglove-") as tmp:
        for _ in range(args.repeat):
            for foxglove in (True, False):
                path = Path(tmp) / f"{foxglove}.mcap"
                wall0, cpu0 = time.perf_counter(), time.process_time()
                events = record(scenario, 0, path, foxglove=foxglove).events
                run = (time.perf_counter() - wall0, time.process_time() - cpu0)
                best[foxglove] = min(best.get(foxglove, run), run)
                sizes[foxglove] = path.stat().st_size
    print(f"{args.scenario}: {events:,} events")
    print(f"{'':22s}{'wall':>8s}  {'cpu':>8s}  {'size':>10s}")
    for foxglove, label in ((False, "--no-foxglove"), (True, "with Foxglove")):
        wall, cpu = best[foxglove]
        print(f"{label:22s}{wall:6.2f} s  {cpu:6.2f} s  {sizes[foxglove] / 2**20:6.2f} MiB")
    ratio = best[True][1] / best[False][1]
    print(f"Foxglove channels cost {ratio:.2f}x the processor time of a recording without them")


if __name__ == "__main__":
    main()
