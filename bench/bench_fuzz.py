"""Fuzz throughput: examples per second, and where a campaign's time goes.

A fixed budget and seed; programs of about 70 instructions each (``--ops``),
up to four processes on up to four PUs. Measured in one run, CPU time
(``time.process_time``) beside wall-clock time (the machine is shared):

1. the whole campaign on one core (generate, run, audit, compare with the model);
2. the same campaign's parts on the same machines: Hypothesis generation alone
   (drawing the compact descriptions and decoding them), the kernel alone (into
   the campaign's BudgetSink, which keeps the records), building the event Structs
   once (for the verifier), the audit alone (the verifier on the events, the
   reference model compared on the records), the survey of situations (records);
3. two campaigns at once on the two cores (seeds S and S+1), added up;
4. side by side on the same runs, interleaved: what the campaign reads from the
   kernel's records (the model's observations, the survey of situations) against
   the same read from the event Structs (as before the campaign read records).

Goal: >= 1,000 examples/s on 2 cores.

    python bench/bench_fuzz.py [--examples 1000] [--seed 0] [--ops 70]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import time

from hypothesis import HealthCheck, Phase, given, seed, settings
from hypothesis import strategies as st

from yamabico.fuzz.budget import BudgetSink
from yamabico.fuzz.campaign import CampaignConfig, audit, run_campaign
from yamabico.fuzz.observed import observe_machine, observe_records
from yamabico.fuzz.scenario import FuzzScenario, build_machine
from yamabico.fuzz.situations import survey
from yamabico.fuzz.situations_records import survey_records
from yamabico.fuzz.strategies import GenConfig, machines
from yamabico.trace.events import Event, Svc

GOAL_EXAMPLES_PER_S = 1000
MAX_EVENTS = 100_000  # a run's budget: programs of 70 instructions take a few thousand events


def gen_config(ops: int) -> GenConfig:
    return GenConfig(max_processes=4, min_ops=ops * 4 // 5, max_ops=ops * 6 // 5)


def generate(
    config: GenConfig, examples: int, seed_: int
) -> tuple[list[FuzzScenario], float, float]:
    """The machines the campaign generates (one per Hypothesis example), and the (wall,
    cpu) time Hypothesis takes."""
    out: list[FuzzScenario] = []
    strategy = machines(config)

    @seed(seed_)
    @settings(
        max_examples=examples,
        database=None,
        deadline=None,
        phases=(Phase.generate,),
        suppress_health_check=list(HealthCheck),
    )
    @given(st.data())
    def collect(data: st.DataObject) -> None:
        out.append(data.draw(strategy))

    t0, c0 = time.perf_counter(), time.process_time()
    collect()
    return out[:examples], time.perf_counter() - t0, time.process_time() - c0


def campaign(args: tuple[int, int, int]) -> tuple[int, int, float, float]:
    examples, seed_, ops = args
    c0 = time.process_time()
    config = CampaignConfig(
        examples=examples, seed=seed_, max_events=MAX_EVENTS, gen=gen_config(ops)
    )
    r = run_campaign(config)
    assert r.ok, r.failure and r.failure.reasons
    return r.examples, r.coverage.events, r.elapsed_s, time.process_time() - c0


def calibration() -> float:
    """CPU seconds of ``sum(range(10**8))``: how slow this machine's Python is today."""
    c0 = time.process_time()
    sum(range(10**8))
    return time.process_time() - c0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--examples", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--ops", type=int, default=70, help="instructions per program (about)")
    a = p.parse_args()

    calib = calibration()
    n, events, wall, cpu = campaign((a.examples, a.seed, a.ops))

    scenarios, g_wall, g_cpu = generate(gen_config(a.ops), a.examples, a.seed)
    sinks: list[BudgetSink] = []
    t0, c0 = time.perf_counter(), time.process_time()
    for s in scenarios:
        sink = BudgetSink(MAX_EVENTS)
        build_machine(s, sink=sink).run(s.until_us)
        sinks.append(sink)
    k_wall, k_cpu = time.perf_counter() - t0, time.process_time() - c0
    t0, c0 = time.perf_counter(), time.process_time()
    runs: list[list[Event]] = [sink.events for sink in sinks]
    e_wall, e_cpu = time.perf_counter() - t0, time.process_time() - c0
    t0, c0 = time.perf_counter(), time.process_time()
    for s, sink in zip(scenarios, sinks, strict=True):
        audit(s, sink.events, batches=sink.batches())
    a_wall, a_cpu = time.perf_counter() - t0, time.process_time() - c0
    t0, c0 = time.perf_counter(), time.process_time()
    for s, sink in zip(scenarios, sinks, strict=True):
        survey_records(s, sink.batches())
    s_wall, s_cpu = time.perf_counter() - t0, time.process_time() - c0
    n_events = sum(len(r) for r in runs)
    n_svcs = sum(1 for r in runs for e in r if isinstance(e, Svc))
    n_procs = sum(len(s.processes) for s in scenarios)
    n_ops = sum(len(pr.ops) for s in scenarios for pr in s.processes)
    n_pus = sum(len(s.pus) for s in scenarios)

    with multiprocessing.get_context("fork").Pool(2) as pool:
        t0 = time.perf_counter()
        parts = pool.map(campaign, [(a.examples, a.seed, a.ops), (a.examples, a.seed + 1, a.ops)])
        t_two = time.perf_counter() - t0
    two_cores = sum(x[0] for x in parts) / t_two
    two_cpu = sum(x[0] for x in parts) / max(x[3] for x in parts)

    print(f"fuzz campaign, {a.examples} examples, seed {a.seed}, ~{a.ops} instructions/program")
    print(
        f"  calibration: sum(range(10**8)) took {calib:.2f} s cpu "
        "(about 1.3 s on an unshared modern core)"
    )
    print(
        "  one machine per Hypothesis example; the parts' machines: "
        f"{n_pus / len(scenarios):.1f} PUs, {n_procs / len(scenarios):.1f} "
        f"processes, {n_ops / n_procs:.0f} instructions and {n_svcs / n_procs:.0f} SVCs "
        f"run per program, {n_events / len(runs):.0f} events per run"
    )
    print(
        f"  one core:  {n / wall:7.0f} examples/s wall, {n / cpu:7.0f} per cpu-second "
        f"({events / n:.0f} events per example, {events / cpu:.0f} kernel events per cpu-second)"
    )
    print(
        f"  two cores: {two_cores:7.0f} examples/s wall, {two_cpu:7.0f} if each core "
        "were ours alone (examples / the slower worker's cpu time)"
    )
    print(
        f"  goal {GOAL_EXAMPLES_PER_S} examples/s on 2 cores: "
        f"{two_cores / GOAL_EXAMPLES_PER_S:.2f}x wall, "
        f"{two_cpu / GOAL_EXAMPLES_PER_S:.2f}x by cpu time"
    )
    total = g_cpu + k_cpu + e_cpu + a_cpu + s_cpu
    print("  where one core's time goes (the same machines, each part alone; cpu, wall):")
    for name, c, w in (
        ("generation", g_cpu, g_wall),
        ("kernel (BudgetSink)", k_cpu, k_wall),
        ("event Structs, once", e_cpu, e_wall),
        ("audit (verify+model)", a_cpu, a_wall),
        ("survey (records)", s_cpu, s_wall),
    ):
        ms = 1000 * c / len(scenarios)
        print(f"    {name:22} {c:6.2f} s cpu {c / total:5.0%} {ms:5.2f} ms/example {w:6.2f} s wall")
    print(
        f"  parts added up: {total:.2f} s cpu; the campaign: {cpu:.2f} s cpu "
        f"(the rest is Hypothesis's bookkeeping, coverage, targets)"
    )
    side_by_side(scenarios, sinks)
    print(
        f"  machine load (1, 5, 15 min): {' '.join(f'{x:.1f}' for x in os.getloadavg())} "
        f"on {os.cpu_count()} cpus"
    )


def side_by_side(scenarios: list[FuzzScenario], sinks: list[BudgetSink]) -> None:
    """Records against events for the two reads the campaign makes of every run."""
    pairs = (
        ("model's observations", lambda s, k: observe_records(k.batches()),
         lambda s, k: observe_machine(k.events)),
        ("survey of situations", lambda s, k: survey_records(s, k.batches()),
         lambda s, k: survey(s, k.events)),
    )  # fmt: skip
    print("  records against events, the same runs (best of 3 interleaved rounds; cpu, wall):")
    for name, on_records, on_events in pairs:
        best: dict[str, tuple[float, float]] = {}
        for _ in range(3):
            for which, f in (("records", on_records), ("events", on_events)):
                t0, c0 = time.perf_counter(), time.process_time()
                for s, k in zip(scenarios, sinks, strict=True):
                    f(s, k)
                w, c = time.perf_counter() - t0, time.process_time() - c0
                old = best.get(which, (float("inf"), float("inf")))
                best[which] = (min(old[0], c), min(old[1], w))
        (rc, rw), (ec, ew) = best["records"], best["events"]
        print(
            f"    {name:22} records {1000 * rc / len(sinks):5.2f} ms, events "
            f"{1000 * ec / len(sinks):5.2f} ms a run by cpu: {ec / rc:.2f}x by cpu, "
            f"{ew / rw:.2f}x by wall"
        )


if __name__ == "__main__":
    main()
