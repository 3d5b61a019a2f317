"""Deriving jobs from a log against verifying it, side by side on the same file.

The synthetic trace of ``bench_verify`` (an alarm cycle, local and inter-PU messages,
preemptions, waits) is written once per size. Then, on the same file, in one run:

* ``verify``: ``yamabico.verify.verify_log`` (the reader, then every invariant);
* ``timing jobs``: the reader, then ``JobDeriver`` (the job derivation alone);
* ``timing``: ``yamabico.timing.timing_log`` (jobs, models, the analysis, verdicts).

Printed: wall and CPU seconds (``time.process_time``) of each, best of R, and the
ratio ``verify time / jobs time`` (goal: >= 1, the derivation at least as fast as the
audit). Peak RSS of a fresh interpreter running ``timing`` on each size (goal: flat
from 1M to 5M events).

    python bench/bench_timing.py [--sizes 1000000,5000000] [--repeat 3] [--dir DIR]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from bench_verify import write_log

from yamabico.timing import JobDeriver, timing_log
from yamabico.trace.reader import open_log
from yamabico.verify import verify_log


def derive(path: Path) -> int:
    """The job derivation alone; returns the number of jobs."""
    d = JobDeriver()
    with open_log(path) as log:
        for batch in log.event_batches():
            d.feed(batch)
    return sum(p.jobs for p in d.processes())


def verify(path: Path) -> int:
    report = verify_log(path)
    assert report.ok, report.failed
    return report.events


def analyse(path: Path) -> int:
    report = timing_log(path)
    assert report.ok, report.violations
    return report.events


def best(fn: Callable[[Path], int], path: Path, repeat: int) -> tuple[float, float]:
    """Best wall and CPU seconds of ``fn(path)`` over ``repeat`` runs."""
    wall = cpu = float("inf")
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        fn(path)
        wall = min(wall, time.perf_counter() - w0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu


def peak_rss_mib(path: Path, what: str) -> float:
    """Peak RSS [MiB] of a fresh interpreter that runs ``what`` on ``path``."""
    out = subprocess.run(
        [sys.executable, __file__, "--child", what, str(path)],
        check=True,
        capture_output=True,
        text=True,
    )
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--sizes", default="1000000,5000000", help="events per log, comma-sep")
    parser.add_argument("--repeat", type=int, default=3, help="best of R timings (first size)")
    parser.add_argument("--dir", type=Path, default=None, help="where to write the logs")
    parser.add_argument("--child", nargs=2, metavar=("WHAT", "PATH"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        {"timing": analyse, "jobs": derive, "verify": verify}[args.child[0]](Path(args.child[1]))
        print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)  # Linux: KiB
        return
    sizes = [int(s) for s in args.sizes.split(",")]
    with tempfile.TemporaryDirectory(dir=args.dir) as tmp:
        for i, size in enumerate(sizes):
            path = Path(tmp) / f"bench-{size}.mcap"
            t0 = time.perf_counter()
            n = write_log(path, size)
            mib = path.stat().st_size / 2**20
            print(f"{n:,} events written in {time.perf_counter() - t0:.1f} s ({mib:.1f} MiB)")
            if i == 0:
                rows = [
                    ("yamabico verify", best(verify, path, args.repeat)),
                    ("timing: jobs only", best(derive, path, args.repeat)),
                    ("timing: whole", best(analyse, path, args.repeat)),
                ]
                for name, (wall, cpu) in rows:
                    print(
                        f"  {name:18} wall {wall:6.2f} s  cpu {cpu:6.2f} s  "
                        f"{n / wall / 1e3:6.0f} k events/s"
                    )
                (vw, vc), (jw, jc), (aw, ac) = (r for _, r in rows)
                print(f"  ratio verify / jobs: wall {vw / jw:.2f}x, cpu {vc / jc:.2f}x (goal >= 1)")
                print(f"  ratio verify / whole timing: wall {vw / aw:.2f}x, cpu {vc / ac:.2f}x")
            rss_t = peak_rss_mib(path, "timing")
            rss_v = peak_rss_mib(path, "verify")
            print(f"  peak RSS: timing {rss_t:.0f} MiB, verify {rss_v:.0f} MiB")
            os.unlink(path)


if __name__ == "__main__":
    main()
