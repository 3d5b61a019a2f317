"""The ``[timing]`` table of a scenario: declared WCETs, arrivals, deadlines and chains.

``yamabico timing`` reads it (docs/timing.md); the run itself ignores it, so a scenario's
log changes only by the text it carries. Every complaint names file, key and line.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Final

from yamabico.sim.tomlcheck import Checker, Key

TIMING_KEYS: Final = ("wcet_us", "period_us", "min_interarrival_us", "jitter_us", "deadline_us")
CHAIN_KEYS: Final = ("path", "deadline_us", "link_us")
_US_MAX: Final = 10**12  # [us]: eleven days, longer than any run


@dataclass(frozen=True, slots=True)
class TimingConfig:
    """What ``[timing.NAME]`` declares about a process (docs/timing.md); None: not given."""

    wcet_us: int | None = None
    period_us: int | None = None
    min_interarrival_us: int | None = None
    jitter_us: int = 0
    deadline_us: int | None = None


@dataclass(frozen=True, slots=True)
class ChainConfig:
    """A ``[[timing.chains]]`` entry: a message flow A -> B -> C."""

    path: tuple[str, ...]
    deadline_us: int | None = None
    link_us: int | None = None


def _known(c: Checker, value: Any, key: Key, procs: Mapping[str, object]) -> str:
    name = c.string(value, key)
    if name not in procs:
        close = difflib.get_close_matches(name, list(procs), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else f"; known: {', '.join(procs)}"
        raise c.fail(key, f"no process {name!r}{hint}")
    return name


def timing_table(
    c: Checker, raw: Any, procs: Mapping[str, object]
) -> tuple[dict[str, TimingConfig], tuple[ChainConfig, ...]]:
    """``[timing.NAME]`` per process and ``[[timing.chains]]``, for ``yamabico timing``."""
    if not isinstance(raw, dict):
        raise c.fail(("timing",), "must be a table of [timing.NAME] tables")
    for name in raw:
        if name != "chains":
            _known(c, name, ("timing", name), procs)
    table = c.table(raw, ("timing",), (*procs, "chains"))
    out: dict[str, TimingConfig] = {}
    for name, value in table.items():
        if name == "chains":
            continue
        key: Key = ("timing", name)
        t = c.table(value, key, TIMING_KEYS)
        if "period_us" in t and "min_interarrival_us" in t:
            raise c.fail(key, "give period_us or min_interarrival_us, not both")

        def us(field_: str, lo: int, t: dict[str, Any] = t, key: Key = key) -> int | None:
            if field_ not in t:
                return None
            value = t[field_]
            if isinstance(value, int | float) and not isinstance(value, bool) and value < lo:
                sign = "> 0" if lo == 1 else ">= 0"
                raise c.fail((*key, field_), f"must be {sign} (whole microseconds), not {value}")
            return c.integer(value, (*key, field_), lo, _US_MAX)

        out[name] = TimingConfig(
            wcet_us=us("wcet_us", 1),
            period_us=us("period_us", 1),
            min_interarrival_us=us("min_interarrival_us", 1),
            jitter_us=us("jitter_us", 0) or 0,
            deadline_us=us("deadline_us", 1),
        )
    rows = table.get("chains", [])
    if not isinstance(rows, list):
        raise c.fail(("timing", "chains"), "must be an array of tables [[timing.chains]]")
    chains = []
    for i, row in enumerate(rows):
        key = ("timing", "chains", i)
        t = c.table(row, key, CHAIN_KEYS)
        path = t.get("path")
        if not isinstance(path, list) or len(path) < 2:
            raise c.fail((*key, "path"), 'must name two or more processes, e.g. ["FLW", "CD"]')
        names = tuple(_known(c, n, (*key, "path"), procs) for n in path)
        if len(set(names)) != len(names):
            raise c.fail((*key, "path"), "names a process twice")
        deadline = t.get("deadline_us")
        link = t.get("link_us")
        chains.append(
            ChainConfig(
                names,
                None
                if deadline is None
                else c.integer(deadline, (*key, "deadline_us"), 1, _US_MAX),
                None if link is None else c.integer(link, (*key, "link_us"), 0, _US_MAX),
            )
        )
    return out, tuple(chains)
