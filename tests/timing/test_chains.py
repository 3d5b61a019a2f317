"""End-to-end chains across PUs: observed latency per message, the holistic bound."""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

from yamabico.kernel import SVC, Alarm, Compute, Context, Machine, Send, Wait
from yamabico.timing import ChainSpec, Declared, TimingReport, TimingSpec, timing
from yamabico.timing.report import OK, VIOLATION
from yamabico.trace import ListSink
from yamabico.trace.events import Event, MsgDeliver

PERIOD_US = 20_000


def src(ctx: Context) -> Generator[SVC, Any, None]:
    """The chain's head: every period, compute and pass a reading on."""
    while True:
        yield Alarm(PERIOD_US - 80, b"\x00")
        yield Compute(500)
        yield Send(("b", 1), b"\x00\x01")
        yield Wait()


def mid(ctx: Context) -> Generator[SVC, Any, None]:
    while True:
        yield Wait()
        yield Compute(300)
        yield Send(("b", 2), b"\x00\x02")


def dst(ctx: Context) -> Generator[SVC, Any, None]:
    while True:
        yield Wait()
        yield Compute(200)


def noise(ctx: Context) -> Generator[SVC, Any, None]:
    """A higher-priority process on the chain's PU."""
    while True:
        yield Alarm(7_000 - 80, b"\x00")
        yield Compute(400)
        yield Wait()


def record() -> list[Event]:
    sink = ListSink()
    m = Machine(seed=0, sink=sink)
    m.add_pu("a")
    m.add_pu("b")
    m.add_link("a", "b", per_msg_us=500, per_byte_us=100)
    m.add_process("a", 1, "SRC", src, priority=10)
    m.add_process("b", 1, "MID", mid, priority=10)
    m.add_process("b", 2, "DST", dst, priority=5)
    m.add_process("b", 3, "NOISE", noise, priority=50)
    m.run(until_us=400_000)
    return sink.events


EVENTS = record()


def analyse(link_us: int | None, deadline_us: int | None = None) -> TimingReport:
    spec = TimingSpec(
        {
            # WCETs: the compute and the RCS costs of each job (docs/kernel.md), with margin
            "SRC": Declared(wcet_us=800, period_us=PERIOD_US),
            "MID": Declared(wcet_us=550),
            "DST": Declared(wcet_us=350),
            "NOISE": Declared(wcet_us=600, min_interarrival_us=7_000),
        },
        (ChainSpec(("SRC", "MID", "DST"), deadline_us=deadline_us, link_us=link_us),),
    )
    return timing(EVENTS, spec)


def test_every_message_of_the_chain_is_timed_end_to_end() -> None:
    report = analyse(link_us=1_000)
    (chain,) = report.chains
    assert chain.instances >= 19  # one per period of the head, 400 ms / 20 ms
    assert chain.lat_max_us is not None and chain.bound_us is not None
    # the hop a -> b: 500 us + 100 us a byte, two bytes
    assert chain.hop_max_us == [700, 0]
    assert chain.lat_max_us <= chain.bound_us and chain.verdict == OK
    assert chain.model == "declared"


def test_the_holistic_analysis_propagates_jitter_to_a_fixed_point() -> None:
    report = analyse(link_us=1_000)
    assert report.iterations >= 2
    by = {p.name: p for p in report.processes}
    assert by["MID"].model == "declared" and " J " in by["MID"].arrival
    assert by["DST"].bound_us is not None and by["MID"].bound_us is not None
    src_r = by["SRC"].bound_us
    assert src_r is not None
    (chain,) = report.chains
    assert chain.bound_us == src_r + 1_000 + by["MID"].bound_us + by["DST"].bound_us


def test_a_link_bound_below_the_real_hop_is_a_chain_violation() -> None:
    (chain,) = analyse(link_us=50).chains
    assert chain.verdict == VIOLATION and "hop 1 took 700 us > link_us 50 us" in chain.why
    deliver = next(e for e in EVENTS if isinstance(e, MsgDeliver) and e.pu == "b" and e.pid == 1)
    assert chain.verdict_seq == deliver.seq  # every hop takes 700 us: the first is the worst


def test_an_undeclared_hop_uses_the_log_and_says_so() -> None:
    (chain,) = analyse(link_us=None).chains
    assert chain.model == "observed" and chain.why == "observed, not a guarantee"


def test_a_chain_deadline_is_judged() -> None:
    assert analyse(link_us=1_000, deadline_us=60_000).chains[0].deadline_verdict == "met"
    missed = analyse(link_us=1_000, deadline_us=1_000)
    assert missed.chains[0].deadline_verdict == "MISSED" and not missed.ok


def test_a_chain_slower_than_its_bound_is_a_violation() -> None:
    """Every stage declared with a WCET far below what it runs: the end-to-end bound is
    too short for what the log shows."""
    spec = TimingSpec(
        {
            "SRC": Declared(wcet_us=10, period_us=PERIOD_US),
            "MID": Declared(wcet_us=10),
            "DST": Declared(wcet_us=10),
            "NOISE": Declared(wcet_us=10, min_interarrival_us=7_000),
        },
        (ChainSpec(("SRC", "MID", "DST"), link_us=1_000),),
    )
    (chain,) = timing(EVENTS, spec).chains
    assert chain.verdict == VIOLATION and "an instance took" in chain.why
    assert analyse(link_us=1_000).chains[0].verdict == OK  # the honest WCETs
