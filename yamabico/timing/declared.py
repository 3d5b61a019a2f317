"""The timing a scenario declares: its ``[timing]`` table, read from the scenario text.

The scenario loader (``yamabico.sim.scenario``) checks the table with file and line
when a scenario is loaded; a log carries the scenario text it was recorded from
(its ``scenario.toml`` attachment), so the timing analysis reads the same table from
the log without the simulator. Here the checks are only those the analysis needs to
be safe, for text that did not come through the loader::

    [timing.SONAR]
    wcet_us = 1200            # the job's processor time, its SVC costs and dispatch included
    period_us = 100000        # or min_interarrival_us (sporadic)
    jitter_us = 0             # release jitter (optional)
    deadline_us = 20000       # relative deadline (optional)

    [[timing.chains]]
    path = ["SONAR", "FLW", "CD", "LEG"]
    deadline_us = 150000      # end-to-end (optional)
    link_us = 4000            # bound on one inter-PU hop (optional; else the log's worst)
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Final

from yamabico.errors import YamabicoError

PROCESS_KEYS: Final = ("wcet_us", "period_us", "min_interarrival_us", "jitter_us", "deadline_us")
CHAIN_KEYS: Final = ("path", "deadline_us", "link_us")
SWITCH_US: Final = 30  # CostModel.switch_us at 1 MHz (docs/kernel.md)


class TimingError(YamabicoError):
    """A ``[timing]`` table the analysis cannot use."""


@dataclass(frozen=True, slots=True)
class Declared:
    """What a scenario declares about one process; None where it says nothing."""

    wcet_us: int | None = None
    period_us: int | None = None
    min_interarrival_us: int | None = None
    jitter_us: int = 0
    deadline_us: int | None = None


@dataclass(frozen=True, slots=True)
class ChainSpec:
    """A message flow A -> B -> C whose end-to-end latency is observed and bounded."""

    path: tuple[str, ...]
    deadline_us: int | None = None
    link_us: int | None = None

    @property
    def name(self) -> str:
        """``A->B->C``."""
        return "->".join(self.path)


@dataclass(frozen=True, slots=True)
class TimingSpec:
    """The ``[timing]`` table and the PU clocks (they scale the context switch)."""

    processes: Mapping[str, Declared] = field(default_factory=dict)
    chains: tuple[ChainSpec, ...] = ()
    switch_us: Mapping[str, int] = field(default_factory=dict)  # per PU, when not 30 us
    source: str = "scenario"  # where the table came from, for messages


def _int(value: Any, where: str, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise TimingError(f"{where}: must be a whole number >= {lo}, not {value!r}")
    return value


def spec_from_text(text: str | None, source: str = "scenario") -> TimingSpec:
    """The timing declared by a scenario's text (an empty spec when it declares none)."""
    if not text:
        return TimingSpec()
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TimingError(f"{source}: not valid TOML: {exc}") from None
    switch: dict[str, int] = {}
    pus = raw.get("pus", {})
    if isinstance(pus, dict):
        for pu, table in pus.items():
            clock = table.get("clock_mhz") if isinstance(table, dict) else None
            if isinstance(clock, int | float) and not isinstance(clock, bool) and clock > 0:
                # the kernel's scaled_costs: every cost divided by the clock, rounded
                switch[pu] = round(SWITCH_US / clock)
    timing = raw.get("timing", {})
    if not isinstance(timing, dict):
        raise TimingError(f"{source}: timing: must be a table")
    procs: dict[str, Declared] = {}
    chains: list[ChainSpec] = []
    for name, table in timing.items():
        where = f"{source}: timing.{name}"
        if name == "chains":
            if not isinstance(table, list):
                raise TimingError(f"{where}: must be an array of tables [[timing.chains]]")
            chains.extend(_chain(row, f"{where}[{i}]") for i, row in enumerate(table))
            continue
        if not isinstance(table, dict):
            raise TimingError(f"{where}: must be a table")
        for key in table:
            if key not in PROCESS_KEYS:
                raise TimingError(f"{where}.{key}: unknown key; valid: {', '.join(PROCESS_KEYS)}")
        if "period_us" in table and "min_interarrival_us" in table:
            raise TimingError(f"{where}: give period_us or min_interarrival_us, not both")
        get = table.get
        procs[name] = Declared(
            wcet_us=None if get("wcet_us") is None else _int(get("wcet_us"), where, 1),
            period_us=None if get("period_us") is None else _int(get("period_us"), where, 1),
            min_interarrival_us=None
            if get("min_interarrival_us") is None
            else _int(get("min_interarrival_us"), where, 1),
            jitter_us=_int(get("jitter_us", 0), where, 0),
            deadline_us=None if get("deadline_us") is None else _int(get("deadline_us"), where, 1),
        )
    return TimingSpec(procs, tuple(chains), switch, source)


def _chain(row: Any, where: str) -> ChainSpec:
    if not isinstance(row, dict):
        raise TimingError(f"{where}: must be a table with path = [...]")
    for key in row:
        if key not in CHAIN_KEYS:
            raise TimingError(f"{where}.{key}: unknown key; valid: {', '.join(CHAIN_KEYS)}")
    path = row.get("path")
    if not isinstance(path, list) or len(path) < 2 or not all(isinstance(p, str) for p in path):
        raise TimingError(f"{where}.path: must name two or more processes")
    if len(set(path)) != len(path):
        raise TimingError(f"{where}.path: names a process twice")
    deadline = row.get("deadline_us")
    link = row.get("link_us")
    return ChainSpec(
        tuple(path),
        None if deadline is None else _int(deadline, where, 1),
        None if link is None else _int(link, where, 0),
    )
