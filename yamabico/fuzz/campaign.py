"""A fuzz campaign: generate machines, run them, audit every run, shrink a failure.

Each example is a whole machine (:func:`yamabico.fuzz.strategies.machines`),
run on the kernel into a :class:`~yamabico.fuzz.budget.BudgetSink` (which keeps
the kernel's compact records and builds the event Structs once, when read) and
audited in memory (:func:`audit`) by :func:`yamabico.verify.verify` (no MCAP on
the hot path), then compared, PU by PU and event kind by event kind, with the
reference model of the whole machine (:mod:`yamabico.fuzz.machine_model`), the
observations read from the records; the survey of situations reads them too. A kernel
exception is a failure too, and so is a run that does not end within its event
budget (:mod:`yamabico.fuzz.budget`).

Determinism (``--seed``): the campaign is one Hypothesis ``@given`` test run
outside pytest with ``@seed(seed)``, no example database (unless ``--examples-db``
shares one between workers, see docs/fleet.md) and only the
``generate``, ``target`` and ``shrink`` phases, no deadline and no health checks, so no
wall-clock time and no state from earlier runs reaches the choice of examples.
The same seed gives the same examples, the same first failure and the same
shrunk counterexample. (``derandomize=True`` would also be deterministic, but
it derives its seed from the test function, so ``--seed`` would change
nothing; ``.example()`` does not shrink.) Two more things would make a campaign
depend on its surroundings, and are switched off while it runs: the settings
profile a test suite may have loaded (the campaign's settings derive from the
built-in ``default`` profile), and Hypothesis's habit of mixing literals found
in the *loaded* local modules into examples (a private mechanism, see
:func:`_no_local_constants`), which would make ``yamabico fuzz`` and the same
campaign under pytest, or after an unrelated edit, generate different machines.

One machine per Hypothesis example: ``--examples`` counts machines, ``found_at``
is the failing machine's rank, a slice of the ledger is the same 50 machines.
Four per example were tried and cut Hypothesis's cost per machine by half
(bench_fuzz), but ``target()``'s hill climbing then changes one machine and shifts
the choices of the ones after it, which are read as zeros: half a campaign's
machines became trivial runs; with fixed-size draws they did not, but a planted bug
was then missed at its seed (docs/fuzzing.md). While a failure shrinks, the
machines that passed are remembered (a run is a pure function of its machine) and
not run again.

What is checked: the user's properties, if any (``--props``), and every invariant of
the verifier except the rules about
*programs* rather than the kernel (:data:`PROGRAM_RULES`): a generated program
may well keep its PU busy for the whole of a short run, which the paper asks
programmers to avoid ("the total of each process's occupation rate should be
less than 100 %"), not RCS.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Final

from hypothesis import HealthCheck, Phase, Verbosity, given, seed, settings, target
from hypothesis import strategies as st
from hypothesis.database import ExampleDatabase

from yamabico.fuzz.budget import BudgetSink, RunDidNotEnd, watchdog
from yamabico.fuzz.coverage import Coverage
from yamabico.fuzz.machine_model import (
    MachineModel,
    first_difference,
    observe_machine,
    occupancy_difference,
)
from yamabico.fuzz.observed import observe_records
from yamabico.fuzz.reduce import reduce
from yamabico.fuzz.scenario import FuzzScenario, build_machine
from yamabico.fuzz.situations import survey
from yamabico.fuzz.situations_records import survey_records
from yamabico.fuzz.strategies import GenConfig, machines
from yamabico.kernel import Machine
from yamabico.trace.events import Event
from yamabico.verify import IDS, verify

if TYPE_CHECKING:
    from yamabico.props import Property

#: Invariants about how programs are written, not about the kernel: not failures here.
PROGRAM_RULES: Final = ("occupancy-under-100",)
#: What a campaign checks by default.
KERNEL_INVARIANTS: Final = tuple(i for i in IDS if i not in PROGRAM_RULES)
#: Extra failure ids, besides invariant ids.
KERNEL_ERROR: Final = "kernel-error"  # the kernel raised: "a kernel bug stops the run loudly"
MODEL_AGREEMENT: Final = "model-agreement"  # a run differs from the reference model
DEFAULT_MAX_EVENTS: Final = 5000  # a run's event budget
PASSED_KEPT: Final = 4096  # passing machines remembered while a failure shrinks
RUN_ENDS: Final = "run-ends"  # the run exceeded its event budget or memory bound: a livelock?
HELD_ENOUGH: Final = 4  # messages in one link direction: the target stops pushing there
WATCHDOG_S: Final = 20.0  # [s] of CPU, for a loop that emits no events (never in a sane run)


@dataclass(frozen=True, slots=True)
class CampaignConfig:
    """What a campaign does; the same config gives the same campaign."""

    examples: int = 200
    seed: int = 0
    max_events: int = DEFAULT_MAX_EVENTS  # per run: exceeding it is a failure (RUN_ENDS)
    gen: GenConfig = field(default_factory=GenConfig)
    invariants: tuple[str, ...] = KERNEL_INVARIANTS
    model: bool = True  # compare every run with the reference model of the whole machine
    #: User properties (docs/properties.md): one failing is a counterexample too.
    props: tuple[Property, ...] = ()


@dataclass(slots=True)
class Outcome:
    """One run of one generated machine, audited."""

    scenario: FuzzScenario
    events: list[Event]
    failed: list[str]  # ids of failed invariants, KERNEL_ERROR, MODEL_AGREEMENT
    reasons: list[str]  # one sentence per failure, with the seq where it shows
    #: The kernel's batches of records the events were built from (None: not kept).
    batches: list[tuple[int, list[Any]]] | None = None

    @property
    def ok(self) -> bool:
        """True when nothing failed."""
        return not self.failed


def run_example(
    scenario: FuzzScenario,
    *,
    max_events: int | None = None,
    invariants: Sequence[str] = KERNEL_INVARIANTS,
    model: bool = True,
    watchdog_s: float = WATCHDOG_S,
    props: Sequence[Property] = (),
) -> Outcome:
    """Run one machine in memory and audit it (against ``props`` too, if given).

    The run has an event budget (``max_events``, else the scenario's, else
    ``CampaignConfig.max_events``) checked at every event: a run that exceeds
    it did not end, and that is a failure (:data:`RUN_ENDS`), not a cut log.
    """
    limit = max_events if max_events is not None else scenario.max_events
    sink = BudgetSink(limit if limit is not None else DEFAULT_MAX_EVENTS)
    failed: list[str] = []
    reasons: list[str] = []
    busy: dict[str, int] | None = None
    try:
        m = build_machine(scenario, sink=sink)
        with watchdog(watchdog_s):
            m.run(scenario.until_us)  # the sink holds the budget, inside an instant too
        busy = kernel_occupancy(m)
    except RunDidNotEnd as exc:
        where = f" (stopped at seq {exc.seq}, t={exc.t_us} us)" if exc.seq >= 0 else ""
        why = [f"{RUN_ENDS}: {exc.what}{where}"]
        return Outcome(scenario, sink.events, [RUN_ENDS], why, sink.batches())
    except Exception as exc:  # a kernel bug: the run stops loudly, and that is a finding
        failed.append(KERNEL_ERROR)
        at = sink.events[-1].seq + 1 if sink.events else 0
        reasons.append(
            f"{KERNEL_ERROR}: the kernel raised at seq {at}: {type(exc).__name__}: {exc}"
        )
    failed_audit, why = audit(
        scenario,
        sink.events,
        invariants=invariants,
        model=model and not failed,
        busy_us=busy,
        props=props,
        batches=sink.batches(),
    )
    return Outcome(scenario, sink.events, failed + failed_audit, reasons + why, sink.batches())


def kernel_occupancy(m: Machine) -> dict[str, int]:
    """The running time [us] the kernel counted, per process (``pu/pid``) and per PU."""
    out = {f"{pu}/{pid}": us for (pu, pid), us in m.process_busy_us().items()}
    for name, share in m.occupancy().items():
        out[name] = round(share * max(m.now_us, 1))
    return out


def audit(
    scenario: FuzzScenario,
    events: list[Event],
    *,
    invariants: Sequence[str] = KERNEL_INVARIANTS,
    model: bool = True,
    busy_us: dict[str, int] | None = None,
    props: Sequence[Property] = (),
    batches: Sequence[tuple[int, list[Any]]] | None = None,
) -> tuple[list[str], list[str]]:
    """The audit of one finished run: ``(failed ids, one reason each)``.

    The verifier's invariants and the user's properties first; then, if they
    all hold, the comparison with the reference model: the events, and the
    running time the kernel counted (``busy_us``, :func:`kernel_occupancy`) if
    given. Further checks of a run go here, each adding its ids and reasons.
    ``batches``, the kernel's records of the same run if kept, spare the comparison
    the reading of ``events``.
    """
    failed: list[str] = []
    reasons: list[str] = []
    report = verify(events, only=invariants)
    for r in report.invariants:
        if not r.ok:
            failed.append(r.id)
            first = f": {r.violations[0]}" if r.violations else ""
            reasons.append(f"{r.id}{first}")
    if props:
        from yamabico.props import PropsChecker

        for p in PropsChecker(props).report_after(events).results:
            if not p.ok:
                failed.append(p.id)
                reasons.append(f"{p.id}: {p.violations[0]}" if p.violations else p.id)
    if model and not failed:
        reference = MachineModel(scenario)
        seen = observe_records(batches) if batches is not None else observe_machine(events)
        diff = first_difference(seen, reference.run())
        if diff is None and busy_us is not None:
            diff = occupancy_difference(busy_us, reference.occupancy())
        if diff is not None:
            failed.append(MODEL_AGREEMENT)
            reasons.append(f"{MODEL_AGREEMENT}: {diff}")
    return failed, reasons


@dataclass(slots=True)
class Progress:
    """How far a campaign is, for a progress line."""

    examples: int  # generated so far (shrinking steps not counted)
    total: int
    elapsed_s: float  # wall-clock, for examples per second only
    events: int  # kernel events of the examples so far
    kinds: int  # distinct event kinds seen
    exercised: int  # invariants put at risk
    invariants: int  # invariants checked
    shrinking: bool  # a failure was found and is being shrunk
    shrinks: int  # shrinking runs so far

    @property
    def rate(self) -> float:
        """Examples per second."""
        return self.examples / self.elapsed_s if self.elapsed_s > 0 else 0.0


@dataclass(slots=True)
class CampaignResult:
    """What a campaign found and what it exercised."""

    config: CampaignConfig
    examples: int  # examples generated (shrinking runs not counted)
    elapsed_s: float
    coverage: Coverage
    failure: Outcome | None = None  # the shrunk counterexample
    found_at: int | None = None  # the example (1-based) that first failed
    shrinks: int = 0
    resumed: int = 0  # examples not run again: they passed before (``fuzz --resume``)

    @property
    def ok(self) -> bool:
        """True when no run failed."""
        return self.failure is None


@contextlib.contextmanager
def _no_local_constants() -> Iterator[None]:
    """Keep Hypothesis from drawing constants collected from the modules loaded so far.

    Hypothesis (6.13x and later) draws, now and then, a literal found in the
    source of any loaded non-library module; which modules are loaded differs
    between ``yamabico fuzz`` and pytest, so the same seed would generate
    different machines. This uses Hypothesis internals; on a version without
    them it does nothing (there is nothing to switch off).
    """
    try:
        providers: Any = importlib.import_module("hypothesis.internal.conjecture.providers")
        cache = providers.CONSTANTS_CACHE
        original = providers._get_local_constants
        empty = providers.Constants(
            integers=providers.SortedSet(),
            floats=providers.SortedSet(key=providers.float_to_int),
            bytes=providers.SortedSet(),
            strings=providers.SortedSet(),
        )
    except (ImportError, AttributeError, TypeError):
        yield
        return
    cache.cache.clear()  # it holds constants chosen from the local ones
    providers._get_local_constants = lambda: empty
    try:
        yield
    finally:
        providers._get_local_constants = original
        cache.cache.clear()


def _reduced(failure: Outcome, config: CampaignConfig) -> tuple[Outcome, int]:
    """The shrunk failure with what it does not need removed (:mod:`yamabico.fuzz.reduce`)."""

    def rerun(scenario: FuzzScenario) -> Outcome:
        return run_example(
            scenario,
            max_events=config.max_events,
            invariants=config.invariants,
            model=config.model,
            props=config.props,
        )

    smaller, runs = reduce(failure.scenario, failure.failed, lambda s: rerun(s).failed)
    if smaller == failure.scenario:
        return failure, runs
    return rerun(smaller), runs + 1


class _Found(Exception):
    """Raised inside the Hypothesis test when a run fails (so that it shrinks)."""


def run_campaign(
    config: CampaignConfig,
    *,
    on_progress: Callable[[Progress], None] | None = None,
    database: ExampleDatabase | None = None,
) -> CampaignResult:
    """Run a campaign; on a failure, shrink it and return the smallest machine found.

    With a ``database`` (``fuzz --examples-db``: a folder shared by the workers),
    the failures saved there by any campaign are replayed first (Hypothesis's
    ``reuse`` phase) and this campaign's failures are saved for the others; the
    campaign then depends on what the folder holds, not on its seed alone.
    """
    phases = (Phase.generate, Phase.target, Phase.shrink)
    strategy = machines(config.gen)
    # Machines that passed while a failure shrinks (a run is a pure function of its
    # machine): Hypothesis tries some of them more than once.
    passed: set[FuzzScenario] = set()
    coverage = Coverage()
    result = CampaignResult(config, 0, 0.0, coverage)
    start = time.perf_counter()

    def progress() -> None:
        if on_progress is not None:
            on_progress(
                Progress(
                    examples=result.examples,
                    total=config.examples,
                    elapsed_s=time.perf_counter() - start,
                    events=coverage.events,
                    kinds=len(coverage.kinds),
                    exercised=len(coverage.exercised(config.invariants)),
                    invariants=len(config.invariants),
                    shrinking=result.found_at is not None,
                    shrinks=result.shrinks,
                )
            )

    # @settings outside @seed: @seed sets database=None on the settings it finds.
    @settings(
        settings.get_profile("default"),  # not whatever profile a test suite loaded
        max_examples=config.examples,
        database=database,
        deadline=None,
        derandomize=False,
        phases=phases if database is None else (Phase.reuse, *phases),
        suppress_health_check=list(HealthCheck),
        verbosity=Verbosity.quiet,
        report_multiple_bugs=False,
        print_blob=False,
    )
    @seed(config.seed)
    @given(st.data())
    def campaign(data: st.DataObject) -> None:
        peak_pool, most_held = 0.0, 0
        failure: Outcome | None = None
        scenario = data.draw(strategy)
        spent = result.found_at is None and result.examples >= config.examples
        scenario = dataclasses.replace(scenario, max_events=config.max_events)
        known = result.found_at is not None and scenario in passed  # passed while shrinking
        if not (spent or known):
            outcome = run_example(
                scenario,
                max_events=config.max_events,
                invariants=config.invariants,
                model=config.model,
                props=config.props,
            )
            if outcome.batches is not None:
                seen = survey_records(scenario, outcome.batches)
            else:
                seen = survey(scenario, outcome.events)
            peak_pool, most_held = seen.peak_pool, seen.most_held
            if result.found_at is None:
                result.examples += 1
                coverage.add(outcome.events, seen)
            else:
                result.shrinks += 1
            if not outcome.ok:
                if result.found_at is None:
                    result.found_at = result.examples
                failure = outcome
            elif result.found_at is not None and len(passed) < PASSED_KEPT:
                passed.add(scenario)
        # Steer towards the boundaries: full pools, long lines on the links.
        target(peak_pool, label="peak pool use")
        # Capped: three behind the wire is the corner; longer lines only cost time.
        target(float(min(most_held, HELD_ENOUGH)), label="messages held in a link")
        if failure is not None:
            result.failure = failure  # Hypothesis replays the smallest one last
        progress()
        if failure is not None:
            raise _Found

    with _no_local_constants(), contextlib.suppress(_Found):
        campaign()  # the shrunk failure is in result.failure
    if result.failure is not None:
        result.failure, runs = _reduced(result.failure, config)
        result.shrinks += runs
    result.elapsed_s = time.perf_counter() - start
    progress()
    return result
