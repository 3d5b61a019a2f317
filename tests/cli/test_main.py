"""The ``yamabico`` group: version, help, one-line usage errors, lazy commands."""

from __future__ import annotations

import subprocess
import sys

import pytest

from yamabico import __version__
from yamabico.cli import COMMANDS, main


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    out, err = capsys.readouterr()
    code = exit_info.value.code
    return (code if isinstance(code, int) else 0), out, err


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["--version"], capsys)[:2] == (0, f"yamabico {__version__}\n")


def test_every_command_is_listed_and_has_examples_in_its_help(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, out, _ = run(["--help"], capsys)
    assert code == 0
    for name in COMMANDS:
        assert f"  {name} " in out
        sub_code, sub_out, _ = run([name, "--help"], capsys)
        assert sub_code == 0 and "Example" in sub_out, name


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["recrod"],
            "error: No such command 'recrod'; did you mean 'record'? (see 'yamabico --help')",
        ),
        (["zzz"], "error: No such command 'zzz'. (see 'yamabico --help')"),
        (["record", "--sed", "1"], "error: No such option '--sed'. Did you mean '--seed'?"),
        (["verify"], "error: Missing argument 'LOGS...'. (see 'yamabico verify --help')"),
    ],
)
def test_a_usage_mistake_is_one_line_and_exit_2(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(args, capsys)
    assert (code, out) == (2, "")
    assert err.startswith(message) and len(err.splitlines()) == 1


def test_python_dash_m_works_like_the_command() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "yamabico", "--version"], capture_output=True, text=True, check=True
    )
    assert out.stdout == f"yamabico {__version__}\n"


def test_the_command_does_not_load_rerun_or_hypothesis_until_a_command_needs_them() -> None:
    code = (
        "import sys; from yamabico.cli import cli; "
        "print(sorted(m for m in ('rerun', 'hypothesis') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
