"""Replay speed: ``yamabico replay`` against ``rerun mcap convert``, side by side on one file.

The log is a recorded robot run (kernel events *and* the simulator's channels):
WALW walking along the walls of a closed ring corridor, recorded long enough
for about ``--events`` events. Measured, each as a command run from the shell
(process start-up included), best of ``--repeat``:

* ``rerun mcap convert LOG -o X.rrd``: Rerun's own MCAP import, which only
  copies the raw messages into a recording (the baseline of the replay's goal);
* ``yamabico replay LOG --save X.rrd``: the whole replay, audit included;
* ``yamabico replay LOG --save X.rrd --no-verify``: the replay without the audit;
* reading alone: ``open_log(LOG).events()`` in this process;
* the replay's second process alone (``python -m yamabico.replay.worker audit``:
  the verifier's report and the graph, from its own read of the log).

Goal: the replay takes no more than 3x the conversion. Each line
also gives the processor time of the best run (user + system, every process of
the command): the replay runs the audit in a second process, so on two idle
cores its wall time is well under its processor time, and a wall time near the
processor time says that the machine was busy. The last line divides the
replay's processor time by the cores: no split of that much work between
processes finishes sooner, so it is the floor of the design on this machine.

    python bench/bench_replay.py [--events 1000000] [--repeat 3] [--log PATH]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from collections import deque
from pathlib import Path

from yamabico.replay.audit import AUDIT, WORKER
from yamabico.replay.viewer import rerun_executable
from yamabico.sim.recording import record
from yamabico.sim.scenario import load_text
from yamabico.trace.reader import open_log

#: A 2 m wide corridor around a 4 m block, no exit: WALW walks around it for ever.
RING = """
name = "ring"
description = "A closed ring corridor around a 4 m block (bench_replay)"
[run]
duration_s = 60
[world]
walls = [[0, 0, 8, 0], [8, 0, 8, 8], [8, 8, 0, 8], [0, 8, 0, 0],
         [2, 2, 6, 2], [6, 2, 6, 6], [6, 6, 2, 6], [2, 6, 2, 2]]
[robot]
start = [1.0, 4.0, 90]
"""


def record_ring(path: Path, events: int) -> int:
    """Record the ring for about ``events`` events; return how many there are."""
    scenario = load_text(RING, "<bench_replay>")
    probe = record(scenario, 0, path, duration_us=60_000_000)
    rate = probe.events / 60.0  # events per simulated second
    duration_s = max(60.0, 1.02 * events / rate)
    return record(scenario, 0, path, duration_us=round(duration_s * 1e6)).events


def best(argv: list[str], repeat: int, env: dict[str, str]) -> tuple[float, float, float]:
    """The best wall time [s] of ``repeat`` runs of a command, that run's processor time
    [s], and the largest peak RSS of any run [MiB]; fail loudly if it fails.

    Processor time and RSS are the command's and those of the processes it waited
    for (the replay's second process): ``wait4``'s accounting."""
    runs = []
    peak_kib = 0
    for _ in range(repeat):
        with tempfile.TemporaryFile() as err:
            start = time.perf_counter()
            process = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=err, env=env)
            _, status, usage = os.wait4(process.pid, 0)
            wall = time.perf_counter() - start
            process.returncode = os.waitstatus_to_exitcode(status)
            if process.returncode != 0:
                err.seek(0)
                sys.exit(f"{' '.join(argv)} failed:\n{err.read().decode(errors='replace')}")
        runs.append((wall, usage.ru_utime + usage.ru_stime))
        peak_kib = max(peak_kib, usage.ru_maxrss)  # (KiB on Linux)
    wall, cpu = min(runs)
    return wall, cpu, peak_kib / 1024


def read_only(path: Path, repeat: int) -> float:
    """The best time [s] to read and decode every event."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        with open_log(path) as log:
            deque(log.events(), maxlen=0)
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    """Record (or take) one log, convert and replay it, print the times and ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--events", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--log", type=Path, help="Replay this log instead of recording one.")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-replay-") as tmp:
        folder = Path(tmp)
        env = dict(os.environ, HOME=str(folder))
        log = args.log
        if log is None:
            log = folder / "ring.mcap"
            start = time.perf_counter()
            n = record_ring(log, args.events)
            print(f"recorded {n:,} events in {time.perf_counter() - start:.1f} s: {log}")
        with open_log(log) as reader:
            n = sum(1 for _ in reader.events())
            channels = reader.message_counts
        size = log.stat().st_size / 2**20
        print(f"log: {n:,} events, {size:.1f} MiB, messages per channel {channels}")
        rrd = str(folder / "out.rrd")
        replay = [sys.executable, "-m", "yamabico", "replay", str(log), "--save", rrd, "-q"]
        convert = [rerun_executable(), "mcap", "convert", str(log), "-o", rrd]
        t_convert, cpu_convert, rss_convert = best(convert, args.repeat, env)
        t_replay, cpu_replay, rss_replay = best(replay, args.repeat, env)
        t_fast, cpu_fast, rss_fast = best([*replay, "--no-verify"], args.repeat, env)
        t_read = read_only(log, args.repeat)
        worker = [sys.executable, "-m", WORKER, AUDIT, str(log), "1000"]
        t_audit, cpu_audit, rss_audit = best(worker, args.repeat, env)
        print(f"{'':28s}{'wall':>9s}  {'ratio':>6s}  {'cpu':>7s}  {'peak RSS':>9s}")
        print(
            f"rerun mcap convert          {t_convert:7.2f} s  {'':6s}  {cpu_convert:5.2f} s  "
            f"{rss_convert:5.0f} MiB"
        )
        for label, t, cpu, rss in (
            ("yamabico replay", t_replay, cpu_replay, rss_replay),
            ("yamabico replay --no-verify", t_fast, cpu_fast, rss_fast),
        ):
            print(f"{label:28s}{t:7.2f} s  {t / t_convert:5.2f}x  {cpu:5.2f} s  {rss:5.0f} MiB")
        print(f"reading the events only     {t_read:7.2f} s  {t_read / t_convert:5.2f}x")
        ratio = t_audit / t_convert
        print(
            f"the audit process alone     {t_audit:7.2f} s  {ratio:5.2f}x  {cpu_audit:5.2f} s  "
            f"{rss_audit:5.0f} MiB"
        )
        cores = os.cpu_count() or 1
        floor = cpu_replay / cores
        print(
            f"replay cpu over {cores} cores     {floor:7.2f} s  {floor / t_convert:5.2f}x  "
            "(no split of the replay's work finishes sooner)"
        )
        print(f"goal: replay <= 3x convert: {'met' if t_replay <= 3 * t_convert else 'NOT met'}")


if __name__ == "__main__":
    main()
