"""Deterministic reproduce: re-run the scenario and seed a log carries, compare event by event.

"A run is a pure function of (scenario text, seed, yamabico version)." So the
events of a re-run must equal the recorded ones, one by one. When they do not,
the first divergent ``seq`` and both events say what changed: a log edited by
hand, a kernel changed since, or a nondeterminism bug.

The comparison streams: the re-run's sink takes the recorded event of the same
position from the reader, compares, and stops the machine at the first
difference, so memory stays flat however long the log is.

Which scenario form: a fuzz scenario (``[kernel] form = "fuzz-1"``, see
:mod:`yamabico.fuzz.scenario`) is rebuilt here; any other text goes to the
simulator's loader (:func:`rerun_simulator`). Either may carry an ``[explore]
schedule`` (a counterexample of ``yamabico explore``: the deviations from the
default schedule, ``[[position, option], ...]``); the re-run replays it through a
``ScheduleChooser``, so the log of a schedule other than the default is re-run
exactly, and a log whose events came from another schedule diverges.
"""

from __future__ import annotations

import os
import tomllib
from collections.abc import Callable, Iterator
from dataclasses import dataclass

from yamabico.errors import NotALogError, YamabicoError
from yamabico.fuzz.budget import bounded
from yamabico.fuzz.scenario import build_machine, is_fuzz_scenario, parse_scenario
from yamabico.kernel import Machine
from yamabico.kernel.choice import ScheduleChooser
from yamabico.sim.build import build
from yamabico.sim.faults import schedule_table
from yamabico.sim.scenario import load_text
from yamabico.sim.tomlcheck import Checker
from yamabico.trace.events import Event, RunEnd
from yamabico.trace.reader import open_log
from yamabico.trace.sink import Sink

#: A re-run: given the scenario text, the seed, the log's metadata and a sink, run it.
Rerun = Callable[[str, int, dict[str, str], Sink, Callable[[Machine], None]], None]

DIVERGED = "diverged"  # the run_end reason of a re-run stopped at a difference


class NoScenarioError(YamabicoError):
    """The log carries no scenario to re-run."""


@dataclass(frozen=True, slots=True)
class Divergence:
    """The first position where the re-run and the log differ."""

    seq: int
    recorded: Event | None  # None: the log ends before the re-run does
    rerun: Event | None  # None: the re-run ends (or crashed) before the log does
    note: str = ""


@dataclass(frozen=True, slots=True)
class ReproduceResult:
    """The verdict of one reproduce."""

    path: str
    scenario: str
    seed: int
    compared: int  # events compared equal
    divergence: Divergence | None
    interrupted: bool = False  # the log ends with an interrupted run_end; the prefix matched
    cut: str | None = None  # the log is cut short (why); the events it holds matched
    last_seq: int | None = None  # the seq of the last event compared equal
    crash: str | None = None  # the re-run raised exactly where the log ends (a kernel crash)

    @property
    def identical(self) -> bool:
        """True when the re-run gave the recorded events exactly."""
        return self.divergence is None


class _Comparer:
    """A sink that compares every event of the re-run with the log's, in order."""

    def __init__(self, recorded: Iterator[Event], cut: Callable[[], str | None]) -> None:
        self.recorded = recorded
        self.is_cut = cut  # after the last recorded event: why the log is incomplete, if it is
        self.compared = 0
        self.last_seq: int | None = None
        self.divergence: Divergence | None = None
        self.interrupted = False
        self.cut: str | None = None
        self.crash: str | None = None
        self.machine: Machine | None = None

    def emit(self, event: Event) -> None:
        """Compare one re-run event with the next recorded one."""
        if self.divergence is not None or self.interrupted or self.cut is not None:
            return
        want = next(self.recorded, None)
        if want == event:
            self.compared += 1
            self.last_seq = want.seq
            return
        if isinstance(want, RunEnd) and want.reason == "interrupted" and want.seq == event.seq:
            self.interrupted = True  # the recording was cut short here on purpose
        elif want is None and (why := self.is_cut()) is not None:
            self.cut = why  # the log ends here, cut short: it held no more to compare
        else:
            self.divergence = Divergence(event.seq, want, event)
        if self.machine is not None:
            self.machine.stop(DIVERGED)

    def finish(self, crash: BaseException | None) -> None:
        """After the re-run: the log must end where the re-run ended."""
        if self.divergence is not None or self.interrupted or self.cut is not None:
            return
        extra = next(self.recorded, None)
        if crash is not None:
            what = f"{type(crash).__name__}: {crash}"
            if extra is None:  # the log ends where the kernel crashed again: reproduced
                self.crash = what
                return
            self.divergence = Divergence(extra.seq, extra, None, f"the re-run raised {what}")
        elif extra is not None:
            self.divergence = Divergence(extra.seq, extra, None, "the re-run ended here")


def fuzz_schedule(
    text: str, source: str = "the fuzz scenario"
) -> tuple[tuple[int, int], ...] | None:
    """The ``[explore] schedule`` of a fuzz-form text (checked as the simulator checks
    it: positions increasing, options 1..255), or None when it has no ``[explore]``."""
    raw = tomllib.loads(text).get("explore")  # parse_scenario has read it already
    return None if raw is None else schedule_table(Checker(source, text), raw)


def rerun_fuzz(
    text: str, seed: int, metadata: dict[str, str], sink: Sink, attach: Callable[[Machine], None]
) -> None:
    """Re-run a fuzz scenario into ``sink`` (its ``[explore] schedule`` replayed)."""
    scenario = parse_scenario(text)
    schedule = fuzz_schedule(text, f"the scenario of {metadata.get('scenario', 'the log')}")
    machine = build_machine(scenario, seed=seed, sink=bounded(sink, scenario.max_events))
    if schedule is not None:
        machine.chooser = ScheduleChooser(schedule)
    attach(machine)
    until_us = _int_meta(metadata, "duration_us", None)  # `yamabico record --duration`
    machine.run(scenario.until_us if until_us is None else until_us, max_events=scenario.max_events)


def rerun_simulator(
    text: str, seed: int, metadata: dict[str, str], sink: Sink, attach: Callable[[Machine], None]
) -> None:
    """Re-run a simulator scenario (a robot world or a kernel demo) into ``sink``."""
    scenario = load_text(text, source=f"the scenario of {metadata.get('scenario', 'the log')}")
    run = build(scenario, seed, sink=sink)
    attach(run.machine)
    duration_us = _int_meta(metadata, "duration_us", None)
    max_events = _int_meta(metadata, "max_events", None)
    until_us = scenario.duration_us if duration_us is None else duration_us
    run.machine.run(until_us, max_events=max_events)


def _int_meta(metadata: dict[str, str], key: str, default: int | None) -> int | None:
    raw = metadata.get(key)
    if raw is None or raw == "":
        return default
    try:
        return int(raw)
    except ValueError:
        raise NotALogError(f"metadata {key} = {raw!r} is not a whole number") from None


def reproduce(path: str | os.PathLike[str]) -> ReproduceResult:
    """Re-run the log's scenario and seed and compare the events one by one."""
    with open_log(path) as log:
        text = log.scenario_text
        if text is None and log.cut_in_head:
            raise NoScenarioError(
                f"{os.fspath(path)} is cut short before its first event (in or before its "
                "scenario): it holds no scenario to re-run and no event to compare"
            )
        if text is None:
            raise NoScenarioError(
                f"{os.fspath(path)} carries no scenario to re-run (it was not recorded "
                "by yamabico record or yamabico fuzz)"
            )
        raw_seed = log.metadata.get("seed", "0")
        try:
            seed = int(raw_seed)
        except ValueError:
            raise NotALogError(
                f"{os.fspath(path)}: metadata seed {raw_seed!r} is not a number"
            ) from None
        rerun: Rerun = rerun_fuzz if is_fuzz_scenario(text) else rerun_simulator
        comparer = _Comparer(log.events(), lambda: None if log.complete else log.problem)

        def attach(machine: Machine) -> None:
            comparer.machine = machine

        crash: BaseException | None = None
        try:
            rerun(text, seed, dict(log.metadata), comparer, attach)
        except YamabicoError:
            raise
        except Exception as exc:  # a kernel that crashes now: a difference, reported as one
            crash = exc
        comparer.finish(crash)
        return ReproduceResult(
            path=os.fspath(path),
            scenario=log.metadata.get("scenario", "?"),
            seed=seed,
            compared=comparer.compared,
            divergence=comparer.divergence,
            interrupted=comparer.interrupted,
            crash=comparer.crash,
            cut=comparer.cut,
            last_seq=comparer.last_seq,
        )
