"""Export speed: ``yamabico export --perfetto`` against ``yamabico replay --save``, one log.

The log is ``bench_replay.py``'s: a robot walking round a closed ring corridor for about
``--events`` events. Measured, each as a command run from the shell (start-up included),
best of ``--repeat``, with the processor time (user + system, every process of the
command) and the peak RSS of that command:

* ``yamabico replay LOG --save X.rrd``: the Rerun recording (its audit included);
* ``yamabico export LOG --perfetto X.pftrace``: the Perfetto trace (the verifier's pass
  for the violation instants included);
* ``yamabico export ... --no-verify``: the Perfetto trace alone.

Goal: the export takes no longer than the replay.

    python bench/bench_export.py [--events 1000000] [--repeat 3] [--log PATH]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from bench_replay import best, record_ring

from yamabico.trace.reader import open_log


def main() -> None:
    """Record (or take) one log, replay and export it, print the times and ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--events", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--log", type=Path, help="Use this log instead of recording one.")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-export-") as tmp:
        folder = Path(tmp)
        env = dict(os.environ, HOME=str(folder))
        log = args.log
        if log is None:
            log = folder / "ring.mcap"
            start = time.perf_counter()
            n = record_ring(log, args.events)
            print(f"recorded {n:,} events in {time.perf_counter() - start:.1f} s: {log}")
        with open_log(log) as reader:
            n = sum(len(b) for b in reader.event_batches())
        print(f"log: {n:,} events, {log.stat().st_size / 2**20:.1f} MiB")
        yamabico = [sys.executable, "-m", "yamabico"]
        rrd, trace = str(folder / "out.rrd"), str(folder / "out.pftrace")
        replay = [*yamabico, "replay", str(log), "--save", rrd, "-q"]
        export = [*yamabico, "export", str(log), "--perfetto", trace, "--force"]
        results = [
            ("yamabico replay --save", *best(replay, args.repeat, env)),
            ("yamabico export --perfetto", *best(export, args.repeat, env)),
            ("  ... --no-verify", *best([*export, "--no-verify"], args.repeat, env)),
        ]
        size = Path(trace).stat().st_size / 2**20
        t_replay = results[0][1]
        print(f"{'':28s}{'wall':>9s}  {'ratio':>6s}  {'cpu':>7s}  {'peak RSS':>9s}")
        for label, t, cpu, rss in results:
            print(f"{label:28s}{t:7.2f} s  {t / t_replay:5.2f}x  {cpu:5.2f} s  {rss:5.0f} MiB")
        print(f"the Perfetto trace: {size:.1f} MiB")
        met = results[1][1] <= t_replay
        print(f"goal: export no slower than replay --save: {'met' if met else 'NOT met'}")


if __name__ == "__main__":
    main()
