"""``yamabico fuzz``: a property-based campaign against the kernel, outside pytest.

Generates whole machines with Hypothesis, runs each in memory and audits it with
the verifier; on a failure, shrinks it and writes the smallest machine found as
``DIR/counterexample-<hash>.mcap`` (with its scenario attached) and ``.toml``,
and prints the commands that replay and re-run it. Exit 0 when nothing failed,
1 on a failure, 2 on bad arguments. The same ``--seed`` gives the same campaign.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from yamabico.cli.options import (
    cluster_option,
    json_option,
    ledger_option,
    quiet_option,
    workers_option,
)
from yamabico.cli.textout import count, echo_json, stdout_is_terminal
from yamabico.errors import YamabicoError
from yamabico.trace.events import KINDS

if TYPE_CHECKING:
    from yamabico.fleet.ledger import Ledger
    from yamabico.fuzz.campaign import CampaignResult
    from yamabico.fuzz.campaign import Progress as CampaignProgress
    from yamabico.fuzz.counterexample import CounterexampleFiles
    from yamabico.fuzz.slices import SliceResult
    from yamabico.props import Property

EXIT_OK = 0
EXIT_FAILED = 1


def _describe(p: CampaignProgress) -> str:
    what = f"shrinking ({p.shrinks} runs)" if p.shrinking else "fuzzing"
    return (
        f"{what}  {p.rate:6.0f} ex/s  kinds {p.kinds}/{len(KINDS)}  "
        f"invariants at risk {p.exercised}/{p.invariants}"
    )


def _report(console: Console, result: CampaignResult) -> None:
    cov = result.coverage
    cfg = result.config
    rate = result.examples / result.elapsed_s if result.elapsed_s > 0 else 0.0
    console.print(
        f"{count(result.examples)} examples, seed {cfg.seed}, {result.elapsed_s:.1f} s "
        f"({count(round(rate))} examples/s, {count(cov.events)} kernel events)"
    )
    never_kinds = cov.kinds_never()
    console.print(
        f"event kinds seen: {len(cov.kinds)}/{len(KINDS)}"
        + (f"  never: {', '.join(never_kinds)}" if never_kinds else "")
    )
    exercised = cov.exercised(cfg.invariants)
    never = cov.never_at_risk(cfg.invariants)
    console.print(
        f"invariants at risk: {len(exercised)}/{len(cfg.invariants)}"
        + (f"  never at risk: {', '.join(never)}" if never else "")
    )
    produced = [s for s, n in cov.statuses.most_common() if n]
    missing = cov.statuses_never()
    console.print(
        f"SVC statuses produced: {', '.join(produced) or 'none'}"
        + (f"  never produced: {', '.join(missing)}" if missing else "")
    )
    from yamabico.fuzz.situations import SITUATIONS

    unseen = cov.situations_never()
    console.print(
        f"kernel situations produced: {len(SITUATIONS) - len(unseen)}/{len(SITUATIONS)}"
        + (f"  never produced: {', '.join(unseen)}" if unseen else "")
    )
    from yamabico.fuzz.campaign import PROGRAM_RULES

    unchecked = [i for i in PROGRAM_RULES if i not in cfg.invariants]
    if unchecked:
        console.print(f"not checked (rules about programs, not RCS): {', '.join(unchecked)}")


def result_obj(
    result: CampaignResult, files: CounterexampleFiles | None, ledger: Path | None = None
) -> dict[str, Any]:
    """``fuzz --json``: the campaign as one JSON object (shape in the README)."""
    from yamabico.fuzz.campaign import PROGRAM_RULES
    from yamabico.fuzz.scenario import process_count, total_ops

    cov, cfg = result.coverage, result.config
    obj: dict[str, Any] = {
        "ok": result.ok,
        "examples": result.examples,
        "seed": cfg.seed,
        "elapsed_s": round(result.elapsed_s, 3),
        "kernel_events": cov.events,
        "kinds_seen": sorted(cov.kinds),
        "kinds_never": cov.kinds_never(),
        "invariants_at_risk": cov.exercised(cfg.invariants),
        "invariants_never_at_risk": cov.never_at_risk(cfg.invariants),
        "statuses": {s: n for s, n in cov.statuses.most_common() if n},
        "statuses_never": cov.statuses_never(),
        "not_checked": [i for i in PROGRAM_RULES if i not in cfg.invariants],
        "resumed": result.resumed,
        "ledger": None if ledger is None else str(ledger),
        "failure": None,
    }
    failure = result.failure
    if failure is not None and files is not None:
        scn = failure.scenario
        obj["failure"] = {
            "failed": list(failure.failed),
            "found_at": result.found_at,
            "shrinks": result.shrinks,
            "processes": process_count(scn),
            "ops": total_ops(scn),
            "jobs": len(scn.jobs),
            "reasons": list(failure.reasons),
            "log": str(files.log),
            "scenario": str(files.scenario),
            "commands": dict(files.commands()),
        }
    return obj


def _check_out_dir(folder: Path) -> None:
    """Fail before the campaign, not after it, when a counterexample could not be saved."""
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise YamabicoError(f"cannot write counterexamples to {folder}: pass --out DIR")


@click.command("fuzz")
@click.option(
    "--examples",
    type=click.IntRange(min=1),
    default=200,
    show_default=True,
    help="How many machines to generate.",
)
@click.option(
    "--seed",
    type=int,
    default=0,
    show_default=True,
    help="The campaign's seed: the same seed gives the same campaign.",
)
@click.option(
    "--max-events",
    type=click.IntRange(min=10),
    default=5000,
    show_default=True,
    help="Event budget of one run; a run that exceeds it fails (a livelock?).",
)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False),
    default="logs",
    show_default=True,
    help="Where a counterexample is written.",
)
@click.option(
    "--props",
    "props_files",
    multiple=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Also check these properties on every run (repeatable; docs/properties.md).",
)
@workers_option
@cluster_option
@ledger_option
@click.option(
    "--resume",
    is_flag=True,
    help="Skip the slices the ledger says passed, with this configuration and code.",
)
@click.option(
    "--examples-db",
    "examples_dbs",
    multiple=True,
    metavar="DIR|redis://HOST:PORT/DB",
    help="Failing examples shared by every worker, replayed first, then added to: a folder "
    "or a Redis server; repeat it to use several (each example goes to all).",
)
@json_option
@quiet_option
def fuzz(
    examples: int,
    seed: int,
    max_events: int,
    out_dir: str,
    props_files: tuple[Path, ...],
    as_json: bool,
    quiet: bool,
    workers: int | None = None,
    cluster: str | None = None,
    ledger_path: Path | None = None,
    resume: bool = False,
    examples_dbs: tuple[str, ...] = (),
) -> None:
    """Fuzz the kernel with generated machines; shrink and save any counterexample.

    \b
    Examples:
      yamabico fuzz                          # 200 machines, seed 0
      yamabico fuzz --examples 5000 --seed 7 --out /tmp/fuzz
      yamabico fuzz --props my.props         # a property failing is a counterexample
      yamabico fuzz --examples 100000 --workers 8 --resume   # a long campaign, resumable
      yamabico fuzz --cluster tcp://sched:8786 --examples-db redis://cache:6379/0
    """
    # Imported here: Hypothesis takes a quarter of a second to load, which every
    # other command would pay at start-up.
    from yamabico.fleet import open_engine
    from yamabico.fleet.examples import check_store
    from yamabico.fleet.ledger import LEDGER_NAME, Ledger, source_commit
    from yamabico.fuzz.campaign import CampaignConfig
    from yamabico.fuzz.counterexample import write_counterexample
    from yamabico.fuzz.scenario import process_count, total_ops
    from yamabico.fuzz.slices import COMMAND, config_hash, cut, run_slices

    props: tuple[Property, ...] = ()
    if props_files:  # the property language is imported only then
        from yamabico.cli.propcheck import load_files

        props = tuple(load_files(props_files))
    _check_out_dir(Path(out_dir))
    config = CampaignConfig(examples=examples, seed=seed, max_events=max_events, props=props)
    ledger_file = ledger_path if ledger_path is not None else Path(out_dir) / LEDGER_NAME
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    ledger = Ledger(ledger_file)
    campaign_hash, commit = config_hash(config), source_commit()
    skip = frozenset(ledger.passed(COMMAND, campaign_hash, commit)) if resume else frozenset()
    stores = tuple(check_store(spec) for spec in examples_dbs)
    # Commands must stay on one line to be copied; piped, no colour and no padding.
    out = Console(soft_wrap=True, highlight=False, no_color=not stdout_is_terminal())
    err = Console(stderr=True)
    todo = sum(1 for p in cut(config) if p.unit not in skip)
    with (
        ledger,
        open_engine(workers, cluster=cluster, units=todo) as engine,
        Progress(
            TextColumn("[bold]yamabico fuzz[/]"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.description}"),
            TimeElapsedColumn(),
            console=err,
            transient=True,
            disable=quiet or not err.is_terminal,
        ) as bar,
    ):
        task = bar.add_task(f"{engine.workers} worker(s)", total=examples)
        bar.advance(task, sum(p.config.examples for p in cut(config) if p.unit in skip))

        def ledger_row(r: SliceResult) -> None:
            bar.advance(task, r.result.examples)
            if r.result.failure is None:  # a failure's row names its counterexample, below
                _record(ledger, r, campaign_hash, commit, None)

        result, done = run_slices(
            config,
            engine,
            skip=skip,
            examples_db=stores,
            on_slice=ledger_row,
        )
        failure = result.failure
        files = None
        if failure is not None:
            files = write_counterexample(
                failure.scenario, out_dir, failed=tuple(failure.failed), campaign_seed=seed
            )
            _record(ledger, done[-1], campaign_hash, commit, str(files.log))
    if as_json:
        echo_json(result_obj(result, files, ledger_file))
        raise click.exceptions.Exit(EXIT_OK if failure is None else EXIT_FAILED)
    if quiet:
        raise click.exceptions.Exit(EXIT_OK if failure is None else EXIT_FAILED)
    _report(out, result)
    if result.resumed:
        out.print(f"resumed: {count(result.resumed)} examples passed before ({ledger_file})")
    if failure is None or files is None:
        out.print("[green]no invariant failed[/]")
        raise click.exceptions.Exit(EXIT_OK)
    scn = failure.scenario
    out.print(
        f"[red]FAILED[/] {', '.join(failure.failed)} at example {result.found_at}; "
        f"shrunk in {result.shrinks} runs to {process_count(scn)} process(es), "
        f"{total_ops(scn)} op(s), {len(scn.jobs)} job(s)",
        highlight=False,
    )
    for reason in failure.reasons:
        out.print(f"  {reason}", highlight=False, markup=False)
    out.print(f"counterexample: {files.log}", highlight=False)
    out.print(f"scenario:       {files.scenario}", highlight=False)
    for what, command in files.commands():
        out.print(f"{what + ':':15} {command}", highlight=False, markup=False)
    if props_files and any(f in {p.name for p in props} for f in failure.failed):
        given = " ".join(f"--props {f}" for f in props_files)
        out.print(f"{'properties:':15} yamabico verify {files.log} {given}", highlight=False)
    raise click.exceptions.Exit(EXIT_FAILED)


def _record(
    ledger: Ledger, r: SliceResult, campaign_hash: str, commit: str, log: str | None
) -> None:
    """A slice's row in the seed ledger."""
    from yamabico.fleet.ledger import FAIL, PASS, Row

    failure = r.result.failure
    ledger.record(
        Row(
            command="fuzz",
            config_hash=campaign_hash,
            commit_id=commit,
            position=r.slice.index,
            unit=r.slice.unit,
            runs=r.result.examples,
            verdict=PASS if failure is None else FAIL,
            failed="" if failure is None else ",".join(failure.failed),
            duration_s=round(r.duration_s, 3),
            counterexample=log,
        )
    )
