"""``yamabico explore``: every schedule and declared fault of a scenario, each run audited.

Runs the scenario again and again, each time steered through its choice points
(ties between PUs, declared latency and delay ranges, declared faults), audits
every run with the verifier and stops at the first failure unless ``--keep-going``;
a failure is shrunk to the fewest deviations from the default schedule and saved
as a counterexample that replay, verify and reproduce accept. Exit 0 when no run
failed, 1 on a failure, 2 on bad input.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from yamabico.cli.options import cluster_option, ledger_option, quiet_option, workers_option
from yamabico.cli.record import _fuzz_scenario_text
from yamabico.errors import YamabicoError

if TYPE_CHECKING:
    from yamabico.explore.checkpoint import Checkpointer
    from yamabico.explore.search import Progress

EXIT_OK = 0
EXIT_FAILED = 1
#: The explorations' name in the seed ledger.
COMMAND = "explore"
_REPLAYS = (
    "{} replays a schedule ([explore] schedule): explore the scenario it came "
    "from, or remove the [explore] table"
)


class Bound(click.ParamType):  # type: ignore[type-arg]
    """A number of deviations, or ``none`` for no bound."""

    name = "K|none"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        """An int >= 0, or None for ``none``."""
        if value is None or isinstance(value, int):
            return value
        if str(value).strip().lower() == "none":
            return None
        try:
            k = int(value)
        except ValueError:
            self.fail(f"{value!r} is not a number of deviations or 'none'", param, ctx)
        if k < 0:
            self.fail(f"{k} is below 0", param, ctx)
        return k


def _summary(stats: Any, strategy: str, limits: Any) -> dict[str, Any]:
    rate = stats.transitions / stats.elapsed_s if stats.elapsed_s > 0 else 0.0
    return {
        "strategy": strategy,
        "max_deviations": limits.max_deviations,
        "runs": stats.runs,
        "pruned": stats.pruned,
        "schedules": len(stats.schedules),
        "final_states": len(stats.final_states),
        "failing_final_states": len(stats.failing_states),
        "failures": len(stats.failures),
        "complete": stats.complete,
        "stopped_by": "everything"
        if stats.complete
        else "failure"
        if stats.failures and not limits.keep_going
        else "limit",
        "run_end": dict(sorted(stats.reasons.items())),
        "transitions": stats.transitions,
        "transitions_per_s": round(rate),
        "elapsed_s": round(stats.elapsed_s, 3),
        "choice_points": {
            label: {"met": n, "deviated": stats.deviated.get(label, 0)}
            for label, n in sorted(stats.points.items())
        },
        "counterexample": None,  # the shrunk failure, when a run failed
    }


@click.command("explore")
@click.argument("scenario")
@click.option(
    "--strategy",
    type=click.Choice(["dfs", "random", "pct"]),
    default="dfs",
    show_default=True,
    help="dfs: every schedule within --max-deviations (sleep sets); random, pct: sampled.",
)
@click.option(
    "--max-deviations",
    type=Bound(),
    default="2",
    show_default=True,
    help="How many choices may differ from the default, or 'none' (dfs: every schedule, "
    "with sleep sets; pct: its change points, 2 with none).",
)
@click.option("--max-runs", type=click.IntRange(min=1), default=None, help="Stop after N runs.")
@click.option(
    "--time-limit", type=click.FloatRange(min=0.0), default=None, help="Stop after S seconds."
)
@click.option("--seed", type=int, default=0, show_default=True, help="The runs' seed.")
@click.option(
    "--duration",
    type=click.FloatRange(min=0.0, min_open=True),
    default=None,
    help="Simulated seconds of each run (default: the scenario's).",
)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False),
    default="logs",
    show_default=True,
    help="Where a counterexample, and the save of an exploration under way, is written.",
)
@click.option(
    "--props",
    "props_files",
    multiple=True,
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="A property file (docs/properties.md) checked on every run; may repeat.",
)
@ledger_option
@click.option(
    "--resume",
    is_flag=True,
    help="Go on from this exploration's save in OUT if it stopped midway; run nothing if "
    "the ledger says it passed, with this configuration and code.",
)
@click.option(
    "--save-every",
    type=click.FloatRange(min=0.0, min_open=True),
    default=None,
    metavar="SECONDS",
    help="Save the exploration's progress this often (default 10) in OUT, so that "
    "--resume continues one stopped midway.",
)
@click.option("--keep-going", is_flag=True, help="Do not stop at the first failure.")
@click.option(
    "--force",
    is_flag=True,
    help="Replace an existing counterexample file; explore from the start over a saved "
    "exploration.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@workers_option
@cluster_option
@quiet_option
def explore_cmd(
    scenario: str,
    strategy: str,
    max_deviations: int | None,
    max_runs: int | None,
    time_limit: float | None,
    seed: int,
    duration: float | None,
    out_dir: str,
    props_files: tuple[Path, ...],
    ledger_path: Path | None,
    resume: bool,
    save_every: float | None,
    keep_going: bool,
    force: bool,
    as_json: bool,
    workers: int | None,
    cluster: str | None,
    quiet: bool,
) -> None:
    """Explore the schedules and declared faults of SCENARIO (a built-in name or a .toml).

    SCENARIO may also be a generated machine (a .toml that yamabico fuzz wrote).

    \b
    Examples:
      yamabico explore relay
      yamabico explore maze --strategy random --max-runs 50 --duration 120
      yamabico explore my.toml --max-deviations 1 --keep-going --json
      yamabico explore maze --props walw.props --strategy pct --max-runs 20
      yamabico explore relay --max-deviations 3 --workers 2
      yamabico explore relay --max-deviations 3 --cluster tcp://10.0.0.5:8786
      for s in 1 2 3; do yamabico explore maze --strategy random --seed $s --resume; done
    """
    from yamabico.explore import Limits, dfs, sample, shrink
    from yamabico.explore.scenario import scenario_target, write_counterexample
    from yamabico.fleet import open_engine
    from yamabico.fleet.ledger import LEDGER_NAME
    from yamabico.sim.builtins import resolve

    fuzz_text = _fuzz_scenario_text(scenario)
    duration_us = None if duration is None else round(duration * 1_000_000)
    props: list[Any] = []
    if props_files:
        from yamabico.cli.propcheck import load_files

        props = load_files(props_files)
    if fuzz_text is not None:
        from yamabico.explore.fuzzform import fuzz_target, has_schedule

        if has_schedule(fuzz_text):
            raise YamabicoError(_REPLAYS.format(scenario))
        target = fuzz_target(fuzz_text, seed, duration_us, props)
    else:
        loaded = resolve(scenario)
        if loaded.schedule is not None:
            raise YamabicoError(_REPLAYS.format(scenario))
        target = scenario_target(loaded, seed, duration_us, props)
    limits = Limits(max_deviations, max_runs, time_limit, keep_going)
    ledger_file = ledger_path if ledger_path is not None else Path(out_dir) / LEDGER_NAME
    text = fuzz_text if fuzz_text is not None else loaded.text
    key = _ledger_key(text, props_files, limits, duration_us, strategy=strategy, seed=seed)
    if resume:
        before = _passed_before(ledger_file, key)
        if before is not None:
            _report_resumed(before, ledger_file, as_json=as_json, quiet=quiet)
            raise click.exceptions.Exit(EXIT_OK)
    saving = _checkpointer(Path(out_dir), key, save_every)
    start = _saved_progress(saving, resume=resume, force=force)
    if start is not None and not as_json and not quiet:
        click.echo(f"resuming {key[1]} after {start.runs} runs ({saving.path})")
    try:
        with open_engine(workers, cluster=cluster) as engine:
            if strategy == "dfs":
                stats = dfs(target, limits, engine=engine, start=start,
                            on_progress=saving.offer, pause_s=saving.every_s)  # fmt: skip
            else:
                stats = sample(target, limits, seed=seed, strategy=strategy, engine=engine,
                               start=start, on_progress=saving.offer)  # fmt: skip
    except KeyboardInterrupt:
        saved = saving.save()
        if saved is not None:
            click.echo(
                f"interrupted: {saved} runs saved in {saving.path}; the same command with "
                "--resume goes on from there",
                err=True,
            )
        raise
    saving.discard()
    summary = _summary(stats, strategy, limits)
    files = None
    if stats.failures:
        best, tries = shrink(target, stats.failures[0])
        if fuzz_text is not None:
            from yamabico.explore.fuzzform import write_fuzz_counterexample

            files = write_fuzz_counterexample(
                fuzz_text, seed, best.deviations, out_dir,
                failed=best.failed, duration_us=duration_us, force=force,
            )  # fmt: skip
        else:
            files = write_counterexample(
                loaded, seed, best.deviations, out_dir,
                failed=best.failed, duration_us=duration_us, force=force,
            )  # fmt: skip
        summary["counterexample"] = {
            "log": str(files.log),
            "scenario": str(files.scenario),
            "failed": list(best.failed),
            "detail": best.detail,
            "deviations": [list(d) for d in best.deviations],
            "shrink_runs": tries,
            "points": [best.labels[i] for i, _ in best.deviations],
        }
    _record(ledger_file, summary, key)
    summary["ledger"] = str(ledger_file)
    if as_json:
        sys.stdout.write(json.dumps(summary) + "\n")  # one object on one line
    elif not quiet:
        _print(summary)
    if files is not None:
        if not as_json and not quiet:
            ce = summary["counterexample"]
            click.echo(f"FAILED {', '.join(ce['failed'])}: {ce['detail']}")
            where = "; ".join(
                f"#{d[0]} {p} -> option {d[1]}"
                for d, p in zip(ce["deviations"], ce["points"], strict=True)
            )
            n = len(ce["deviations"])
            click.echo(f"shrunk in {ce['shrink_runs']} runs to {n} deviation(s): {where or 'none'}")
            click.echo(f"counterexample: {files.log}")
            click.echo(f"scenario:       {files.scenario}")
            for what, command in files.commands():
                click.echo(f"{what + ':':15} {command}")
        raise click.exceptions.Exit(EXIT_FAILED)
    raise click.exceptions.Exit(EXIT_OK)


def _ledger_key(
    text: str,
    props_files: tuple[Path, ...],
    limits: Any,
    duration_us: int | None,
    *,
    strategy: str,
    seed: int,
) -> tuple[str, str]:
    """The exploration's (configuration hash, unit) in the seed ledger (docs/fleet.md).

    The configuration hash covers what shapes the runs but the seed: the scenario's
    text, the properties' texts, the limits and the duration; the unit is what
    ``--strategy`` and ``--seed`` choose (the seed draws a sampled run's choices and
    seeds the scenario itself, a dfs's too), so the same exploration gives the same row.
    """
    h = hashlib.sha256()
    for part in (text, *(f.read_text(encoding="utf-8") for f in props_files)):
        h.update(part.encode())
        h.update(b"\0")
    h.update(repr((limits, duration_us)).encode())
    return h.hexdigest()[:16], f"{strategy} seed {seed}"


def _checkpointer(out_dir: Path, key: tuple[str, str], every_s: float | None) -> Checkpointer:
    """Where this exploration's progress is saved (``yamabico.explore.checkpoint``)."""
    from yamabico.explore.checkpoint import SAVE_EVERY_S, Checkpointer, Key
    from yamabico.fleet.ledger import source_commit

    k = Key(key[0], key[1], source_commit())
    return Checkpointer(out_dir / k.file_name(), k, every_s=every_s or SAVE_EVERY_S)


def _saved_progress(saving: Checkpointer, *, resume: bool, force: bool) -> Progress | None:
    """The progress to resume from, or None to explore from the start.

    A saved exploration is never replaced unasked: without ``--resume`` it is an
    error, and so is one that cannot be resumed, unless ``--force``.
    """
    if not saving.path.exists():
        return None
    if not resume:
        if force:
            return None
        raise YamabicoError(
            f"{saving.path} holds this exploration stopped midway: --resume goes on from "
            "there, --force explores from the start"
        )
    try:
        return saving.load()
    except YamabicoError:
        if force:
            return None
        raise


def _passed_before(ledger_file: Path, key: tuple[str, str]) -> Any:
    """The ledger's row of this exploration when it passed on this code, else None."""
    from yamabico.fleet.ledger import PASS, Ledger, source_commit

    if not ledger_file.is_file():
        return None
    wanted = (COMMAND, *key, source_commit(), PASS)
    with Ledger(ledger_file, create=False) as ledger:
        for row in ledger.rows():
            if (row.command, row.config_hash, row.unit, row.commit_id, row.verdict) == wanted:
                return row
    return None


def _report_resumed(row: Any, ledger_file: Path, *, as_json: bool, quiet: bool) -> None:
    if as_json:
        obj = {"resumed": True, "unit": row.unit, "runs": row.runs, "verdict": row.verdict,
               "ledger": str(ledger_file)}  # fmt: skip
        sys.stdout.write(json.dumps(obj) + "\n")
    elif not quiet:
        click.echo(
            f"already explored: {row.unit} passed {row.runs} runs on this code and "
            f"configuration ({ledger_file}); nothing run (leave out --resume to run it again)"
        )


def _record(ledger_file: Path, summary: dict[str, Any], key: tuple[str, str]) -> None:
    """The exploration's row in the seed ledger: one row a run of explore."""
    from yamabico.fleet.ledger import FAIL, PASS, Ledger, Row, source_commit

    ce = summary.get("counterexample")
    ledger_file.parent.mkdir(parents=True, exist_ok=True)
    with Ledger(ledger_file) as ledger:
        ledger.record(
            Row(
                command=COMMAND,
                config_hash=key[0],
                commit_id=source_commit(),
                position=0,
                unit=key[1],
                runs=summary["runs"],
                verdict=PASS if ce is None else FAIL,
                failed="" if ce is None else ",".join(ce["failed"]),
                duration_s=summary["elapsed_s"],
                counterexample=None if ce is None else ce["log"],
            )
        )


def _print(s: dict[str, Any]) -> None:
    k = s["max_deviations"]
    bound = (
        "sampled"
        if s["strategy"] != "dfs"
        else "unbounded"
        if k is None
        else f"within {k} deviation(s)"
    )
    done = {
        "everything": "all explored",
        "failure": "stopped at the first failure",
        "limit": "stopped at a limit",
    }[s["stopped_by"]]
    click.echo(
        f"{s['runs']} runs ({s['strategy']}, {bound}, {done}): {s['schedules']} distinct "
        f"schedules, {s['final_states']} distinct final states, {s['pruned']} cut by sleep sets"
    )
    click.echo(
        f"{s['transitions']:,} kernel events in {s['elapsed_s']:.1f} s "
        f"({s['transitions_per_s']:,} events/s)"
    )
    ends = ", ".join(f"{reason} {n}" for reason, n in s["run_end"].items())
    click.echo(f"runs ended by: {ends or 'nothing (every run was cut)'}")
    points = s["choice_points"]
    click.echo(f"choice points met: {len(points)}")
    for label, n in points.items():
        click.echo(f"  {label:32} met {n['met']:6}  taken otherwise {n['deviated']:6}")
    if not s["failures"]:
        click.echo("no run failed")
