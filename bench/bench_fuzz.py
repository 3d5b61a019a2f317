"""Fuzz throughput: examples per second and kernel events per second, side by side.

A fixed budget and seed; programs of about 70 instructions each (``--ops``;
about 45 SVCs of them run before a program blocks for good in a wait), up to
four processes on up to three PUs. Measured in one run:

1. the whole campaign on one core (generate, run, audit, compare with the model);
2. the same campaign's parts on the same machines: Hypothesis generation alone,
   the kernel alone (ListSink), the verifier alone, the reference model alone;
3. two campaigns at once on the two cores (seeds S and S+1), added up.

Goal (issue 6): >= 200 examples/s for programs of about 50 SVCs on 2 cores.

    python bench/bench_fuzz.py [--examples 1000] [--seed 0] [--ops 70]
"""

from __future__ import annotations

import argparse
import multiprocessing
import time

from hypothesis import HealthCheck, Phase, given, seed, settings

from yamabico.fuzz.campaign import CampaignConfig, run_campaign
from yamabico.fuzz.model import OnePuModel
from yamabico.fuzz.scenario import FuzzScenario, build_machine
from yamabico.fuzz.strategies import GenConfig, machines
from yamabico.trace.events import Event, Svc
from yamabico.trace.sink import ListSink
from yamabico.verify import verify

GOAL_EXAMPLES_PER_S = 200


def gen_config(ops: int) -> GenConfig:
    return GenConfig(max_processes=4, min_ops=ops * 4 // 5, max_ops=ops * 6 // 5)


def generate(config: GenConfig, examples: int, seed_: int) -> tuple[list[FuzzScenario], float]:
    """The machines the campaign generates, and the time Hypothesis takes for them."""
    out: list[FuzzScenario] = []

    @seed(seed_)
    @settings(
        max_examples=examples,
        database=None,
        deadline=None,
        phases=(Phase.generate,),
        suppress_health_check=list(HealthCheck),
    )
    @given(machines(config))
    def collect(scenario: FuzzScenario) -> None:
        out.append(scenario)

    t0 = time.perf_counter()
    collect()
    return out, time.perf_counter() - t0


def campaign(args: tuple[int, int, int]) -> tuple[int, int, float]:
    examples, seed_, ops = args
    r = run_campaign(CampaignConfig(examples=examples, seed=seed_, gen=gen_config(ops)))
    assert r.ok, r.failure and r.failure.reasons
    return r.examples, r.coverage.events, r.elapsed_s


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--examples", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--ops", type=int, default=70, help="instructions per program (about)")
    a = p.parse_args()

    n, events, elapsed = campaign((a.examples, a.seed, a.ops))
    one_core = n / elapsed

    scenarios, t_gen = generate(gen_config(a.ops), a.examples, a.seed)
    runs: list[list[Event]] = []
    t0 = time.perf_counter()
    for s in scenarios:
        sink = ListSink()
        build_machine(s, sink=sink).run(s.until_us, max_events=5000)
        runs.append(sink.events)
    t_kernel = time.perf_counter() - t0
    t0 = time.perf_counter()
    for evs in runs:
        verify(evs)
    t_verify = time.perf_counter() - t0
    t0 = time.perf_counter()
    for s in scenarios:
        if len(s.pus) == 1 and not s.links:
            OnePuModel(s).run()
    t_model = time.perf_counter() - t0
    n_events = sum(len(r) for r in runs)
    n_svcs = sum(1 for r in runs for e in r if isinstance(e, Svc))
    n_procs = sum(len(s.processes) for s in scenarios)
    n_ops = sum(len(pr.ops) for s in scenarios for pr in s.processes)

    with multiprocessing.get_context("fork").Pool(2) as pool:
        t0 = time.perf_counter()
        parts = pool.map(campaign, [(a.examples, a.seed, a.ops), (a.examples, a.seed + 1, a.ops)])
        t_two = time.perf_counter() - t0
    two_cores = sum(x[0] for x in parts) / t_two
    two_events = sum(x[1] for x in parts) / t_two

    print(f"fuzz campaign, {a.examples} examples, seed {a.seed}, ~{a.ops} instructions/program")
    print(
        f"  machines: {n_procs / len(scenarios):.1f} processes, {n_ops / n_procs:.0f} "
        f"instructions and {n_svcs / n_procs:.0f} SVCs run per program, "
        f"{n_events / len(runs):.0f} events per run"
    )
    print(f"  one core:   {one_core:8.0f} examples/s  {events / elapsed:10.0f} kernel events/s")
    print(f"  two cores:  {two_cores:8.0f} examples/s  {two_events:10.0f} kernel events/s")
    print(
        f"  goal {GOAL_EXAMPLES_PER_S} examples/s on 2 cores: "
        f"{two_cores / GOAL_EXAMPLES_PER_S:.2f}x (one core: {one_core / GOAL_EXAMPLES_PER_S:.2f}x)"
    )
    parts_total = t_gen + t_kernel + t_verify + t_model
    print("  where one core's time goes (the same machines, each part alone):")
    for name, t in (
        ("Hypothesis generation", t_gen),
        ("kernel (ListSink)", t_kernel),
        ("verifier", t_verify),
        ("reference model", t_model),
    ):
        print(f"    {name:22} {t:6.2f} s  {t / parts_total:5.0%}")
    print(
        f"  kernel alone: {n_events / t_kernel:.0f} events/s; in the campaign: "
        f"{events / elapsed:.0f} events/s ({events / elapsed / (n_events / t_kernel):.2f}x)"
    )


if __name__ == "__main__":
    main()
