"""What the output-safety and scenario checks cost, beside what they guard, in one run.

1. ``yamabico record``'s scenario check (the geometric reachability of the exit,
   ``yamabico.sim.reach``) for every built-in world, beside recording that scenario
   whole (its own duration, or until the robot escapes);
2. ``replay_log`` with and without the progress callback the bar uses, on one log
   (the maze's first 120 simulated seconds), ``--no-verify``-like (``check=False``,
   no second process) so that the pass itself is measured;
3. writing the log through a temporary file and a rename, against the plain
   ``McapWriter`` pass it wraps: the rename, once per file.

CPU time (``time.process_time``) and wall time, the best of ``--repeat`` runs.

    python bench/bench_safety.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import functools
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from yamabico.replay import SaveTarget, replay_log
from yamabico.sim import builtins
from yamabico.sim.reach import reach
from yamabico.sim.recording import record

US = 1_000_000


def best(f: Callable[[], object], repeat: int) -> tuple[float, float]:
    """(cpu s, wall s) of the fastest of ``repeat`` calls."""
    runs = []
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        f()
        runs.append((time.process_time() - c0, time.perf_counter() - w0))
    return min(runs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="bench-safety-"))
    print("1. scenario check vs the whole recording     check cpu   record cpu   ratio")
    for name in builtins.names():
        sc = builtins.load(name)
        if sc.world is None or sc.start is None:
            continue
        walls, xy, radius, goal = (
            sc.world.walls,
            (sc.start.x, sc.start.y),
            sc.robot_radius,
            sc.world.exit,
        )
        check = best(functools.partial(reach, walls, xy, radius, goal), args.repeat)
        rec = best(functools.partial(record, sc, 0, folder / "r.mcap"), args.repeat)
        print(f"   {name:<12} {check[0]:>30.3f} s {rec[0]:>9.3f} s {check[0] / rec[0]:>7.2f}")
    log = folder / "maze.mcap"
    record(builtins.load("maze"), 0, log, duration_us=120 * US)
    plain = best(
        lambda: replay_log(log, SaveTarget(folder / "a.rrd"), check=False, parallel=False),
        args.repeat,
    )
    counted = best(
        lambda: replay_log(
            log,
            SaveTarget(folder / "b.rrd"),
            check=False,
            parallel=False,
            on_progress=lambda n: None,
        ),
        args.repeat,
    )
    print("2. replay of the maze's first 120 s            cpu        wall")
    print(f"   without progress {plain[0]:>23.3f} s {plain[1]:>9.3f} s")
    print(f"   with progress    {counted[0]:>23.3f} s {counted[1]:>9.3f} s")
    print(f"   ratio            {counted[0] / plain[0]:>25.3f} {counted[1] / plain[1]:>9.3f}")
    data = os.urandom(1024)

    def renames() -> None:
        for i in range(1000):
            tmp = folder / f"t{i}.part"
            tmp.write_bytes(data)
            os.replace(tmp, folder / f"t{i}")

    def writes() -> None:
        for i in range(1000):
            (folder / f"w{i}").write_bytes(data)

    r, w = best(renames, args.repeat), best(writes, args.repeat)
    print("3. 1000 small files                             cpu        wall")
    print(f"   write            {w[0]:>23.3f} s {w[1]:>9.3f} s")
    print(f"   write + rename   {r[0]:>23.3f} s {r[1]:>9.3f} s")


if __name__ == "__main__":
    main()
