"""Explore a simulator scenario; write a failing schedule as a counterexample.

A counterexample is the scenario's own text with an ``[explore] schedule`` table
(the deviations from the default, ``[[position, option], ...]``), so the simulator
that loads it replays the schedule: ``yamabico reproduce`` re-runs it exactly and
``yamabico record`` records it again. ``DIR/counterexample-<hash>.mcap`` is
recorded from that text (``<hash>``: the first 12 hex digits of its SHA-256), with
the schedule and what failed in the log's metadata too; ``.toml`` beside it.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from yamabico.errors import YamabicoError
from yamabico.explore.run import Target
from yamabico.kernel import Chooser, Machine
from yamabico.sim.build import build
from yamabico.sim.channels import Observer
from yamabico.sim.recording import record
from yamabico.sim.scenario import Scenario, load_text
from yamabico.trace.sink import ListSink

SOURCE: Final = "yamabico explore"


@dataclass(frozen=True, slots=True)
class ScenarioBuild:
    """Builds a scenario's machine for a sink and a chooser; plain data, so picklable
    (a worker process rebuilds the machine from it)."""

    scenario: Scenario
    seed: int
    until_us: int

    def __call__(
        self, sink: ListSink, chooser: Chooser, observer: Observer | None = None
    ) -> tuple[Machine, int, int | None]:
        """The machine, its chooser (and the simulator's observer) installed."""
        built = build(self.scenario, self.seed, sink=sink, chooser=chooser, observer=observer)
        return built.machine, self.until_us, None


def scenario_target(
    scenario: Scenario, seed: int, duration_us: int | None = None, props: Sequence[Any] = ()
) -> Target:
    """The machine of a simulator scenario, for the explorer (``props``: checked on each run)."""
    until = scenario.duration_us if duration_us is None else duration_us
    topics: frozenset[str] = frozenset()
    if props:
        from yamabico.props import PropsChecker

        topics = frozenset(PropsChecker(list(props)).sim_topics)
    return Target(scenario.name, ScenarioBuild(scenario, seed, until), tuple(props), topics)


def with_schedule(text: str, deviations: tuple[tuple[int, int], ...]) -> str:
    """The scenario text with its ``[explore]`` table replaced by this schedule."""
    lines, skipping = [], False
    for line in text.splitlines():
        if re.match(r"\[\[?\s*[A-Za-z_]", line):  # a table header (array rows are indented
            # or start with a number)
            skipping = re.match(r"\s*\[\s*explore\s*\]", line) is not None
        if not skipping:
            lines.append(line)
    kept = "\n".join(lines).rstrip("\n")
    rows = ", ".join(f"[{i}, {option}]" for i, option in deviations)
    return f"{kept}\n\n[explore]\nschedule = [{rows}]\n"


@dataclass(frozen=True, slots=True)
class CounterexampleFiles:
    """Where a counterexample was written and how to look at it again."""

    log: Path
    scenario: Path
    name: str

    def commands(self) -> list[tuple[str, str]]:
        """``(what, shell command)`` pairs to replay, audit and re-run it."""
        return [
            ("replay", f"yamabico replay {self.log}"),
            ("audit", f"yamabico verify {self.log}"),
            ("re-run", f"yamabico reproduce {self.log}"),
        ]


def write_schedule_text(
    text: str, out_dir: str | os.PathLike[str], *, force: bool
) -> tuple[str, Path, Path]:
    """Write a counterexample's scenario ``text`` as ``DIR/<name>.toml``, named by its hash.

    Returns the name, the ``.toml`` written and the ``.mcap`` to record beside it; an
    existing file of either name is refused unless ``force``.
    """
    name = "counterexample-" + hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]
    out = Path(out_dir)
    toml_path, log_path = out / f"{name}.toml", out / f"{name}.mcap"
    for path in (toml_path, log_path):
        if path.exists() and not force:
            raise YamabicoError(f"{path} exists; pass --force to replace it")
    try:
        out.mkdir(parents=True, exist_ok=True)
        toml_path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise YamabicoError(f"cannot write {toml_path}: {exc.strerror}; pass --out DIR") from None
    return name, toml_path, log_path


def write_counterexample(
    scenario: Scenario,
    seed: int,
    deviations: tuple[tuple[int, int], ...],
    out_dir: str | os.PathLike[str],
    *,
    failed: tuple[str, ...],
    duration_us: int | None = None,
    force: bool = False,
) -> CounterexampleFiles:
    """Write ``DIR/<name>.toml`` and record ``DIR/<name>.mcap`` replaying ``deviations``."""
    text = with_schedule(scenario.text, deviations)
    name, toml_path, log_path = write_schedule_text(text, out_dir, force=force)
    replayed = load_text(text, source=str(toml_path))
    extra = {
        "source": SOURCE,
        "schedule": json.dumps([list(d) for d in deviations]),
        "failed": ",".join(failed),
    }
    record(replayed, seed, log_path, duration_us=duration_us, extra_metadata=extra)
    return CounterexampleFiles(log_path, toml_path, name)
