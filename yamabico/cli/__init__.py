"""The ``yamabico`` command: parses arguments, calls the packages, maps errors to exit codes.

Exit codes, for every subcommand: 0 success, 1 a check failed, 2 bad input
(one line ``error: ...`` on stderr, never a traceback; ``--debug`` shows one),
130 Ctrl-C, 128 + n a signal n that stopped ``replay --serve``. The options every
command shares (``-q/--quiet``, ``--json``, ``--force``) are in
:mod:`yamabico.cli.options`, the way they print in :mod:`yamabico.cli.textout`, and
the checks of every output file in :mod:`yamabico.outputs` (``docs/scripting.md``).
"""

from __future__ import annotations

import difflib
import importlib
import sys

import click

from yamabico import __version__
from yamabico.errors import YamabicoError

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2


#: Each command lives in its own module, imported only when it runs (or for --help):
#: a command should not pay for the start-up of the others (Rerun, Hypothesis, ...).
COMMANDS: dict[str, tuple[str, str]] = {
    "record": ("yamabico.cli.record", "record_cmd"),
    "scenarios": ("yamabico.cli.scenarios", "scenarios_cmd"),
    "info": ("yamabico.cli.info", "info"),
    "verify": ("yamabico.cli.verify", "verify_cmd"),
    "graph": ("yamabico.cli.verify", "graph_cmd"),
    "replay": ("yamabico.cli.replay", "replay_cmd"),
    "export": ("yamabico.cli.export", "export_cmd"),
    "fuzz": ("yamabico.cli.fuzz", "fuzz"),
    "reproduce": ("yamabico.cli.reproduce", "reproduce_cmd"),
    "timing": ("yamabico.cli.timing", "timing_cmd"),
    "explore": ("yamabico.cli.explore", "explore_cmd"),
    "ledger": ("yamabico.cli.ledger", "ledger_cmd"),
}


class LazyGroup(click.Group):
    """A group whose subcommands are imported on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        """Every command name, sorted."""
        return sorted({*COMMANDS, *self.commands})

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        """Import the command's module when it is asked for."""
        if cmd_name in self.commands:
            return self.commands[cmd_name]
        spec = COMMANDS.get(cmd_name)
        if spec is None:
            return None
        command: click.Command = getattr(importlib.import_module(spec[0]), spec[1])
        return command

    def resolve_command(
        self, ctx: click.Context, args: list[str]
    ) -> tuple[str | None, click.Command | None, list[str]]:
        """Suggest the closest command for a typo."""
        name = args[0] if args else ""
        if args and not name.startswith("-") and self.get_command(ctx, name) is None:
            close = difflib.get_close_matches(name, self.list_commands(ctx), n=1)
            if close:
                ctx.fail(f"No such command {name!r}; did you mean {close[0]!r}?")
        return super().resolve_command(ctx, args)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(
    __version__, "--version", prog_name="yamabico", message="%(prog)s %(version)s"
)
@click.option("--debug", is_flag=True, help="Show tracebacks instead of one-line errors.")
@click.pass_context
def cli(ctx: click.Context, debug: bool) -> None:
    """Record, replay, fuzz and audit the Yamabico 9 Robot Control System.

    \b
    Examples:
      yamabico record                      # the default maze -> logs/maze-s0.mcap
      yamabico verify logs/maze-s0.mcap    # audit it against the paper's rules
      yamabico replay logs/maze-s0.mcap    # open it in Rerun
    """
    ctx.obj = {"debug": debug}


def main(argv: list[str] | None = None) -> None:
    """Run the command line; never a traceback for a user's mistake."""
    args = sys.argv[1:] if argv is None else argv
    debug = "--debug" in args
    try:
        code = cli.main(args=args, prog_name="yamabico", standalone_mode=False)
    except click.exceptions.Exit as exc:
        code = exc.exit_code
    except click.Abort:
        click.echo("error: aborted", err=True)
        code = 130
    except click.UsageError as exc:
        path = exc.ctx.command_path if exc.ctx else "yamabico"
        hint = f" (see '{path} --help')"
        click.echo(f"error: {exc.format_message()}{hint}", err=True)
        code = EXIT_BAD_INPUT
    except click.ClickException as exc:
        click.echo(f"error: {exc.format_message()}", err=True)
        code = EXIT_BAD_INPUT
    except YamabicoError as exc:
        if debug:
            raise
        click.echo(f"error: {exc}", err=True)
        code = exc.exit_code
    sys.exit(code if isinstance(code, int) else 0)
