"""Scale-out: a fuzz campaign and an audit of many logs on 1 worker, 2 local
processes and a 2-worker Dask cluster (127.0.0.1), side by side in one run.

The same units on each engine (:mod:`yamabico.fleet`), the same merged result
(checked here). Each engine is measured in wall-clock time and in CPU time: the
CPU time of the units, measured inside them on their workers
(``time.process_time``), plus this process's own; the machine is shared, so the
wall-clock speed-up depends on what else runs, and the CPU ratio says how much
work the engine adds. A cluster is started once and kept (as it would be), so its
start-up is reported apart, and each engine runs one small unit per worker first.

Goals: 2 workers >= 1.7x one (wall) for fuzz and for auditing 200 logs; the
cluster >= 0.8x the local processes.

    python bench/bench_fleet.py [--examples 800] [--logs 200] [--duration 20]
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fleet_units import Timed, timed_audit, timed_slice

from yamabico.cli import main as cli_main
from yamabico.fleet import Engine, ProcessEngine, SerialEngine
from yamabico.fleet.cluster import DaskEngine
from yamabico.fuzz.campaign import CampaignConfig
from yamabico.fuzz.slices import SliceResult, cut, merge

GOAL_SPEEDUP = 1.7
GOAL_CLUSTER = 0.8
SERIAL, PROCESSES, CLUSTER = "1 worker (serial)", "2 local processes", "Dask cluster, 2"


@dataclass
class Measure:
    """One engine's run of the units."""

    wall: float  # s
    cpu: float  # s: the units' CPU on their workers, plus this process's
    busiest: float  # s: CPU of the busiest worker plus this process's (the critical path)
    own: float  # s: this process's CPU (serial: all of it; a local cluster: its scheduler too)


def warm(n: int) -> int:
    """A unit that loads the campaign's and the verifier's modules on a worker."""
    import yamabico.fuzz.campaign
    import yamabico.verify  # noqa: F401

    return n


def measure(
    engine: Engine, fn: Callable[[Any], Timed], units: Iterable[Any]
) -> tuple[list[Any], Measure]:
    """The units' results, and what running them cost."""
    list(engine.map(warm, range(2 * engine.workers)))
    here = os.getpid()
    t0, c0 = time.perf_counter(), time.process_time()
    out = list(engine.map(fn, units))
    wall = time.perf_counter() - t0
    own = time.process_time() - c0  # includes the units run in this process
    per: dict[int, float] = {}
    for t in out:
        if t.worker != here:
            per[t.worker] = per.get(t.worker, 0.0) + t.cpu_s
    cpu = own + sum(per.values())
    busiest = own + max(per.values(), default=0.0)
    return [t.value for t in out], Measure(wall, cpu, busiest, own)


def make_logs(folder: Path, count: int, duration: int) -> list[Path]:
    """``count`` copies of one recorded corridor run (the audit's cost is the log's)."""
    first = folder / "log-000.mcap"
    try:
        cli_main(["record", "corridor", "--duration", str(duration), "-q", "-o", str(first)])
    except SystemExit as done:
        assert done.code in (0, None), done.code
    logs = [first]
    for i in range(1, count):
        logs.append(folder / f"log-{i:03}.mcap")
        shutil.copyfile(first, logs[-1])
    return logs


def row(name: str, m: Measure, base: Measure) -> str:
    return (
        f"  {name:18} {m.wall:7.2f} s wall {m.cpu:7.2f} s CPU {m.busiest:7.2f} s busiest "
        f"{m.own:6.2f} s here | "
        f"speed-up {base.wall / m.wall:4.2f}x wall {base.cpu / m.busiest:4.2f}x CPU | "
        f"CPU spent {m.cpu / base.cpu:4.2f}x"
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--examples", type=int, default=800)
    p.add_argument("--logs", type=int, default=200)
    p.add_argument("--duration", type=int, default=20, help="virtual seconds per log")
    a = p.parse_args()

    t0 = time.perf_counter()
    cluster = DaskEngine("local:2")
    started = time.perf_counter() - t0
    engines: list[tuple[str, Engine]] = [
        (SERIAL, SerialEngine()),
        (PROCESSES, ProcessEngine(2)),
        (CLUSTER, cluster),
    ]
    config = CampaignConfig(examples=a.examples, seed=0)
    pieces = cut(config)
    print(f"cluster start-up {started:.1f} s (once; not in the figures below)")
    print(
        "speed-up: wall, and CPU = serial CPU / (busiest worker's CPU + this process's), "
        "what the engine gives when the cores are not shared"
    )
    print(f"fuzz: {a.examples} examples in {len(pieces)} slices")
    fuzz: dict[str, Measure] = {}
    reference = None
    for name, engine in engines:
        results, m = measure(engine, timed_slice, pieces)
        merged = merge(config, [r for r in results if isinstance(r, SliceResult)])
        shape = (merged.examples, merged.found_at, merged.coverage)
        assert reference is None or shape == reference, f"{name} merged another campaign"
        reference = shape
        fuzz[name] = m
        print(row(name, m, fuzz[SERIAL]))
    with tempfile.TemporaryDirectory() as tmp:
        logs = make_logs(Path(tmp), a.logs, a.duration)
        print(f"verify: {a.logs} logs of {logs[0].stat().st_size:,} bytes")
        audits: dict[str, Measure] = {}
        verdicts = None
        for name, engine in engines:
            oks, m = measure(engine, timed_audit, logs)
            assert verdicts is None or oks == verdicts, f"{name} gave other verdicts"
            verdicts = oks
            audits[name] = m
            print(row(name, m, audits[SERIAL]))
    for _, engine in engines:
        engine.close()
    for what, got in (("fuzz", fuzz), ("verify", audits)):
        one, two, dask = got[SERIAL], got[PROCESSES], got[CLUSTER]
        print(
            f"{what}: 2 workers {one.wall / two.wall:.2f}x one wall, "
            f"{one.cpu / two.busiest:.2f}x CPU (goal {GOAL_SPEEDUP}x); cluster "
            f"{two.wall / dask.wall:.2f}x local processes wall, "
            f"{two.busiest / dask.busiest:.2f}x CPU (goal {GOAL_CLUSTER}x)"
        )


if __name__ == "__main__":
    main()
