"""Exploration throughput: kernel events and schedules per second, beside SPIN.

``yamabico explore``'s dfs re-runs the machine for every schedule, so its cost is
the kernel's: printed are transitions (kernel events, over every run) per second
and schedules per second of CPU time (``time.process_time``) and wall time, on the
built-in ``relay`` scenario and on a generated 3-PU machine (each process sends to
the two others and waits for two messages, ``ROUNDS`` times: ties on every PU).
The anchor is SPIN (Debian's ``spin``) on an equivalent Promela model of that
3-PU machine, with its commands printed: its transitions per second from ``pan``'s
own report (its model run for more rounds, ``--spin-rounds``, default 200, so that
pan's search runs ~0.3 s and is long enough to time: at 40 rounds it took 0.07 s, of
which its start and its 128 MB hash table's page faults were a large share; the
rounds are a ``byte`` in Promela, so at most 255).
Goal: yamabico >= 10 % of SPIN's transitions per second. The two are measured in
turn, yamabico, SPIN, yamabico, SPIN, and each pair's ratio printed: of yamabico's
events per CPU second to pan's transitions per second of its own search (pan's
"elapsed time"), and beside it to pan's transitions per CPU second of its whole
process (``RUSAGE_CHILDREN``: its start and the hash table's allocation included). The
machine's speed for Python is printed first and last (the CPU time of
``sum(range(10**8))``, about 1.3 s on an unshared modern core): pan's C loop is not
slowed as the interpreter is when the machine is shared.

Workers: the same dfs (the 3-PU machine, every schedule within ``--workers-k``
deviations) on 1 and on 2 worker processes (``--workers``), CPU time (this process
and its workers) and wall time side by side, and schedules per second. On a
machine shared with others, the wall time of 2 workers tells only how much of the
second core was free: a control (the same pure-Python loop on 1 and on 2
processes) is printed beside it, so the speed-up can be read against what the
machine gave at that moment.

    python bench/bench_explore.py [--rounds R] [--max-runs N] [--workers-k K] [--no-workers]
"""

from __future__ import annotations

import argparse
import functools
import multiprocessing
import re
import resource
import shutil
import subprocess
import tempfile
import time
from collections.abc import Generator
from pathlib import Path
from typing import Any

import yamabico
from yamabico.explore import Limits, Target, dfs
from yamabico.explore.scenario import scenario_target
from yamabico.fleet import open_engine
from yamabico.kernel import SVC, Chooser, Context, Machine, Send, Wait
from yamabico.sim.builtins import load
from yamabico.trace.sink import ListSink

NAMES = ("p0", "p1", "p2")

PROMELA = """
/* The 3-PU machine of bench_explore.py: each process sends to the two others and
   receives two messages, ROUNDS times. Queues: one per receiver (its PU's). */
#define ROUNDS %d
chan q[3] = [6] of { byte, byte };
proctype P(byte me) {
  byte r = 0; byte src; byte key;
  do
  :: r < ROUNDS ->
       q[(me + 1) %% 3] ! me, r;
       q[(me + 2) %% 3] ! me, r;
       q[me] ? src, key;
       q[me] ? src, key;
       r++
  :: else -> break
  od
}
init { atomic { run P(0); run P(1); run P(2) } }
"""


def _program(ctx: Context) -> Generator[SVC, Any, None]:
    me = NAMES.index(ctx.pu)
    for r in range(ctx.params["rounds"]):
        yield Send((NAMES[(me + 1) % 3], 1), bytes([r]))
        yield Send((NAMES[(me + 2) % 3], 1), bytes([r]))
        yield Wait()
        yield Wait()
    while True:
        yield Wait()


def _build(rounds: int, sink: ListSink, chooser: Chooser) -> tuple[Machine, int, int | None]:
    m = Machine(sink=sink)
    m.chooser = chooser
    for name in NAMES:
        m.add_pu(name)
    for i, a in enumerate(NAMES):
        for b in NAMES[i + 1 :]:
            m.add_link(a, b, per_msg_us=300, per_byte_us=0)
    for name in NAMES:
        others = [(o, 1) for o in NAMES if o != name]
        m.add_process(
            name, 1, name.upper(), _program, priority=1, servers=others, params={"rounds": rounds}
        )
    return m, 10_000_000, None


def three_pu(rounds: int) -> Target:
    """The generated 3-PU machine, one process per PU, links between all (picklable)."""
    return Target("three-pu", functools.partial(_build, rounds))


def measure(target: Target, limits: Limits) -> tuple[int, int, int, float, float]:
    """(runs, schedules, transitions, CPU s, wall s) of one dfs exploration."""
    c0, w0 = time.process_time(), time.perf_counter()
    stats = dfs(target, limits)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    return stats.runs, len(stats.schedules), stats.transitions, cpu, wall


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def on_workers(target: Target, limits: Limits, workers: int) -> tuple[int, int, float, float]:
    """(runs, schedules, CPU s of this process and its workers, wall s) on ``workers``."""
    c0, k0, w0 = time.process_time(), _children_cpu(), time.perf_counter()
    with open_engine(workers) as engine:  # closed here: its workers' CPU is counted
        stats = dfs(target, limits, engine=engine)
    cpu = time.process_time() - c0 + _children_cpu() - k0
    return stats.runs, len(stats.schedules), cpu, time.perf_counter() - w0


def _loop(n: int) -> int:
    total = 0
    for i in range(n):
        total += i
    return total


def control(n: int = 10_000_000) -> tuple[float, float]:
    """Wall s of two pure-Python loops on 1 process, and on 2 at once."""
    w0 = time.perf_counter()
    _loop(n)
    _loop(n)
    one = time.perf_counter() - w0
    w0 = time.perf_counter()
    with multiprocessing.get_context("fork").Pool(2) as pool:
        pool.map(_loop, [n, n])
    return one, time.perf_counter() - w0


def calibration() -> float:
    """CPU s of ``sum(range(10**8))``: the brief's measure of this machine's Python."""
    c0 = time.process_time()
    sum(range(10**8))
    return time.process_time() - c0


def spin(rounds: int) -> tuple[float, float, float, str] | None:
    """SPIN's (transitions per CPU s, per elapsed s, states per elapsed s, commands)
    on the Promela model, or None when spin or gcc is missing."""
    if shutil.which("spin") is None or shutil.which("gcc") is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        model = Path(tmp) / "three_pu.pml"
        model.write_text(PROMELA % rounds, encoding="utf-8")
        commands = [
            ["spin", "-a", "three_pu.pml"],
            ["gcc", "-O2", "-DSAFETY", "-o", "pan", "pan.c"],
            ["./pan", "-m1000000"],
        ]
        out = ""
        cpu = 0.0
        for cmd in commands:
            k0 = _children_cpu()
            done = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True, check=True)
            cpu = _children_cpu() - k0  # the last command's: pan's
            out = done.stdout
        m_tr = re.search(r"([\d.e+]+) transitions", out)
        m_st = re.search(r"([\d.e+]+) states, stored", out)
        m_t = re.search(r"elapsed time ([\d.e+]+) seconds", out)
        if not (m_tr and m_st and m_t):
            return None
        secs = max(float(m_t.group(1)), 1e-3)
        shown = " && ".join(" ".join(c) for c in commands)
        transitions = float(m_tr.group(1))
        return transitions / max(cpu, 1e-3), transitions / secs, float(m_st.group(1)) / secs, shown


def explore_rows(rows: list[tuple[str, Target, Limits]]) -> list[float]:
    """Measure and print each row; each row's kernel events per CPU s."""
    print(f"{'target':22} {'runs':>6} {'schedules':>9} {'events':>10} "
          f"{'events/s cpu':>13} {'events/s wall':>13} {'sched/s cpu':>11}")  # fmt: skip
    rates = []
    for name, target, lim in rows:
        runs, scheds, events, cpu, wall = measure(target, lim)
        rates.append(events / cpu)
        print(f"{name:22} {runs:6} {scheds:9} {events:10,} {events / cpu:13,.0f} "
              f"{events / wall:13,.0f} {scheds / cpu:11,.1f}")  # fmt: skip
    return rates


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rounds", type=int, default=3, help="rounds of the 3-PU machine")
    ap.add_argument("--max-runs", type=int, default=400, help="runs per exploration")
    ap.add_argument("--workers-k", type=int, default=2, help="deviations of the workers' dfs")
    ap.add_argument("--no-workers", action="store_true", help="skip the workers' comparison")
    ap.add_argument(
        "--rows-only",
        action="store_true",
        help="only the rows, twice (to compare two trees: PYTHONPATH=TREE before one)",
    )
    ap.add_argument("--spin-rounds", type=int, default=200, help="rounds of SPIN's model (1..255)")
    args = ap.parse_args()
    if not 1 <= args.spin_rounds <= 255:
        ap.error("--spin-rounds must be 1..255 (a byte in the Promela model)")
    print(f"calibration: sum(range(10**8)) took {calibration():.2f} s of CPU "
          "(about 1.3 s on an unshared modern core)")  # fmt: skip
    limits = Limits(max_deviations=None, max_runs=args.max_runs, keep_going=True)
    rows = [
        ("relay (10 s)", scenario_target(load("relay"), 0), Limits(2, args.max_runs, None, True)),
        (f"3-PU, {args.rounds} rounds", three_pu(args.rounds), limits),
        (
            f"3-PU, K = {args.workers_k}",
            three_pu(args.rounds),
            Limits(args.workers_k, None, None, True),
        ),
    ]
    if args.rows_only:
        print(f"yamabico from {Path(yamabico.__file__).parent}")
        for _ in (1, 2):
            explore_rows(rows)
        return
    ratios: list[tuple[float, float, float, float]] = []
    for turn in (1, 2):  # yamabico, SPIN, yamabico, SPIN
        print(f"\nturn {turn}: yamabico")
        _, free, bounded = explore_rows(rows)
        got = spin(args.spin_rounds)
        if got is None:
            print("SPIN: not installed (apt-get install -y spin gcc); no ratio")
            continue
        tr_cpu, tr_s, st_s, shown = got
        print(f"turn {turn}: SPIN: {shown}")
        print(f"SPIN: {tr_cpu:,.0f} transitions per CPU s, {tr_s:,.0f} per elapsed s "
              f"(pan's own), {st_s:,.0f} states per elapsed s")  # fmt: skip
        ratios.append((free / tr_s, free / tr_cpu, bounded / tr_s, bounded / tr_cpu))
    for turn, (free_s, free_cpu, bounded_s, bounded_cpu) in enumerate(ratios, 1):
        print(f"ratio, turn {turn}: yamabico 3-PU events per CPU s / SPIN transitions per s of "
              f"its search = {free_s:.3f} no bound, {bounded_s:.3f} within K (per CPU s of "
              f"pan's process: {free_cpu:.3f}, {bounded_cpu:.3f}) (goal >= 0.10)")  # fmt: skip
    if not args.no_workers:
        workers(args.rounds, args.workers_k)
    print(f"calibration: sum(range(10**8)) took {calibration():.2f} s of CPU")


def workers(rounds: int, k: int) -> None:
    """The dfs of the 3-PU machine on 1 and on 2 workers, and the control beside it."""
    workers_lim = Limits(max_deviations=k, keep_going=True)
    print(f"\nworkers: dfs of the 3-PU machine, {rounds} rounds, K = {k}")
    print(f"{'workers':>7} {'runs':>6} {'schedules':>9} {'CPU s':>7} {'wall s':>7} "
          f"{'sched/s cpu':>11} {'sched/s wall':>12}")  # fmt: skip
    base: tuple[float, float] | None = None
    cpu = wall = 0.0
    for n in (1, 2):
        runs, scheds, cpu, wall = on_workers(three_pu(rounds), workers_lim, n)
        base = base or (cpu, wall)
        print(f"{n:7} {runs:6} {scheds:9} {cpu:7.2f} {wall:7.2f} {scheds / cpu:11,.1f} "
              f"{scheds / wall:12,.1f}")  # fmt: skip
    assert base is not None
    print(f"2 workers / 1: wall speed-up {base[1] / wall:.2f}x, CPU spent {cpu / base[0]:.2f}x")
    one, two = control()
    print(f"control (two pure-Python loops, 1 process vs 2): wall speed-up {one / two:.2f}x")


if __name__ == "__main__":
    main()
