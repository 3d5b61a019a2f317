"""Write a shrunk counterexample as a self-contained log plus the scenario beside it.

``DIR/counterexample-<hash>.mcap`` is recorded by the trace writer from a fresh
run of the counterexample's scenario, with the scenario text attached, so that
``yamabico replay``, ``yamabico verify`` and ``yamabico reproduce`` work on it
alone; ``DIR/counterexample-<hash>.toml`` is the same scenario as a file.
``<hash>`` is the first 12 hex digits of the SHA-256 of the scenario (named
``counterexample``), so the same counterexample always gets the same name.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Final

from yamabico.errors import YamabicoError
from yamabico.fuzz.budget import bounded
from yamabico.fuzz.scenario import FuzzScenario, build_machine, to_toml
from yamabico.outputs import write_bytes
from yamabico.trace.writer import McapWriter
from yamabico.verify import IDS

SOURCE: Final = "yamabico fuzz"
MACHINE_SEED: Final = 0  # fuzzed machines draw nothing from the run's random numbers


@dataclass(frozen=True, slots=True)
class CounterexampleFiles:
    """Where a counterexample was written and how to look at it again."""

    log: Path
    scenario: Path
    name: str
    failed: tuple[str, ...] = ()  # what failed: invariant ids, kernel-error, model-agreement

    def commands(self) -> list[tuple[str, str]]:
        """``(what, shell command)`` pairs to replay, audit and re-run it."""
        invariants = [f for f in self.failed if f in IDS]
        only = f" --only {','.join(invariants)}" if invariants else ""
        return [
            ("replay", f"yamabico replay {self.log}"),
            ("audit", f"yamabico verify {self.log}{only}"),
            ("re-run", f"yamabico reproduce {self.log}"),
        ]


def counterexample_name(scenario: FuzzScenario) -> str:
    """``counterexample-<hash>``: a name that depends only on the machine."""
    text = to_toml(dataclasses.replace(scenario, name="counterexample"))
    return "counterexample-" + hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]


def write_counterexample(
    scenario: FuzzScenario,
    out_dir: str | os.PathLike[str],
    *,
    failed: tuple[str, ...] = (),
    campaign_seed: int | None = None,
) -> CounterexampleFiles:
    """Record ``scenario`` to ``DIR/<name>.mcap`` and write ``DIR/<name>.toml``."""
    name = counterexample_name(scenario)
    named = scenario.renamed(name)
    text = to_toml(named)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise YamabicoError(f"cannot create {out}: {exc.strerror}; pass --out DIR") from None
    toml_path = out / f"{name}.toml"
    log_path = out / f"{name}.mcap"
    # Through a temporary file and a rename (the log too, by the writer): a crash
    # leaves no half file. The same machine gets the same name and the same
    # bytes, so an existing counterexample of that name is replaced by itself.
    write_bytes(toml_path, text.encode("utf-8"))
    extra = {"source": SOURCE, "failed": ",".join(failed)}
    if campaign_seed is not None:
        extra["fuzz_seed"] = str(campaign_seed)
    with McapWriter(
        log_path,
        scenario_name=name,
        scenario_text=text,
        seed=MACHINE_SEED,
        extra_metadata=extra,
    ) as writer:
        machine = build_machine(named, seed=MACHINE_SEED, sink=bounded(writer, named.max_events))
        # A kernel crash or a run past its budget (a livelock) is the finding: keep
        # what was written before it.
        with contextlib.suppress(Exception):
            machine.run(named.until_us, max_events=named.max_events)
    return CounterexampleFiles(log_path, toml_path, name, failed)
