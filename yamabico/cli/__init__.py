"""The ``yamabico`` command: parses arguments, calls the packages, maps errors to exit codes.

Exit codes, for every subcommand: 0 success, 1 a check failed, 2 bad input
(one line ``error: ...`` on stderr, never a traceback; ``--debug`` shows one).
"""

from __future__ import annotations

import sys

import click

from yamabico import __version__
from yamabico.cli.fuzz import fuzz
from yamabico.cli.info import info
from yamabico.cli.record import record_cmd
from yamabico.cli.replay import replay_cmd
from yamabico.cli.reproduce import reproduce_cmd
from yamabico.cli.scenarios import scenarios_cmd
from yamabico.cli.verify import graph_cmd, verify_cmd
from yamabico.errors import YamabicoError

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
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


# Each command lives in its own module; the group only collects them.
for _command in (
    record_cmd,
    scenarios_cmd,
    info,
    verify_cmd,
    graph_cmd,
    replay_cmd,
    fuzz,
    reproduce_cmd,
):
    cli.add_command(_command)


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
