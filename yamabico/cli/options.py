"""The options every command spells and means the same way: ``-q/--quiet``, ``--json``,
``--force``, and the fleet's ``--workers``, ``--cluster`` and ``--ledger``."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import click

F = TypeVar("F", bound=Callable[..., Any])

QUIET_HELP = "Print nothing but errors and warnings (stderr); the exit code is the result."


def quiet_option(f: F) -> F:
    """``-q/--quiet``: no progress bar and no report; errors and warnings still show."""
    return click.option("-q", "--quiet", is_flag=True, help=QUIET_HELP)(f)


def json_option(f: F) -> F:
    """``--json``: one JSON object on stdout instead of the report (shape in the README)."""
    return click.option(
        "--json", "as_json", is_flag=True, help="Print one JSON object instead of the report."
    )(f)


def force_option(f: F) -> F:
    """``--force``: replace an existing output file (never one of the command's inputs)."""
    return click.option(
        "--force", is_flag=True, help="Replace an existing output file (never an input)."
    )(f)


def workers_option(f: F) -> F:
    """``--workers N``: local worker processes (default: the machine's cores)."""
    return click.option(
        "--workers",
        type=click.IntRange(min=1),
        default=None,
        metavar="N",
        help="Worker processes on this machine (default: its cores; 1: in this process).",
    )(f)


def cluster_option(f: F) -> F:
    """``--cluster ADDRESS``: run the units on a Dask cluster (docs/fleet.md)."""
    return click.option(
        "--cluster",
        metavar="ADDRESS",
        default=None,
        help="Run on a Dask cluster: a scheduler's tcp://HOST:PORT, or local[:N] (docs/fleet.md).",
    )(f)


def ledger_option(f: F) -> F:
    """``--ledger PATH``: the seed ledger a campaign appends to (docs/fleet.md)."""
    return click.option(
        "--ledger",
        "ledger_path",
        type=click.Path(dir_okay=False, path_type=Path),
        default=None,
        help="The seed ledger this run appends to (default: OUT/ledger.sqlite).",
    )(f)
