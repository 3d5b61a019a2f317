"""How every command prints: one way to write numbers, and plain text when piped.

On a terminal, rich renders tables and colours at the terminal's width. Piped to
a file or another program, the same renderables are laid out without a width
limit (no wrapping at 80 columns), without colour, and with no trailing spaces,
so that ``grep``, ``awk`` and diffs see one line per row.
"""

from __future__ import annotations

import io
import json
import sys
from collections.abc import Callable
from typing import Any

import click
from rich.console import Console, RenderableType

#: The width of piped output: wide enough that no line is wrapped.
PIPE_WIDTH = 10_000
US = 1_000_000


def count(n: int) -> str:
    """A count, as every command prints one: ``39,116``."""
    return f"{n:,}"


def seconds(t_us: int | float) -> str:
    """Virtual time in seconds, as every command prints it: ``215.206 s``."""
    return f"{t_us / US:.3f} s"


def percent(fraction: float) -> str:
    """A share, as every command prints one: ``0.77%``."""
    return f"{100 * fraction:.2f}%"


def stdout_is_terminal() -> bool:
    """Whether stdout is a terminal (rich's own test, which honours FORCE_COLOR/TTY_*)."""
    return Console().is_terminal


def show(*renderables: RenderableType, markup: bool = True) -> None:
    """Print to stdout: rich on a terminal, plain unwrapped lines otherwise."""

    def draw(console: Console) -> None:
        for r in renderables:
            console.print(r, markup=markup)

    show_with(draw)


def show_with(draw: Callable[[Console], None]) -> None:
    """Let ``draw`` print on a console: stdout's on a terminal, else plain unwrapped lines."""
    if stdout_is_terminal():
        draw(Console(highlight=False))
        return
    buffer = io.StringIO()
    draw(Console(file=buffer, width=PIPE_WIDTH, color_system=None, highlight=False, soft_wrap=True))
    text = "\n".join(line.rstrip() for line in buffer.getvalue().splitlines())
    click.echo(text)
    sys.stdout.flush()


def echo_json(obj: Any) -> None:
    """Print one JSON object on one line."""
    click.echo(json.dumps(obj))
    sys.stdout.flush()
