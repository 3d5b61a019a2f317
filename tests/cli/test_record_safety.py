"""``yamabico record``: durations that are not numbers, a ``logs`` that is a file,
the progress bar at the end of a run that ended early."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from rich.console import Console

from yamabico.cli import main
from yamabico.cli import record as record_cli
from yamabico.sim.scenario import load_text


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    out, err = capsys.readouterr()
    code = exit_info.value.code
    return (code if isinstance(code, int) else 0), out, err


@pytest.mark.parametrize("value", ["inf", "-inf", "nan", "1e300", "0", "-5", "soon"])
def test_a_duration_that_is_not_a_finite_positive_number_is_one_line(
    value: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(
        ["record", "relay", "--duration", value, "-o", str(tmp_path / "x.mcap")], capsys
    )
    assert code == 2 and out == ""
    assert err.startswith("error: Invalid value for '--duration'") and err.count("\n") == 1
    assert not (tmp_path / "x.mcap").exists()


@pytest.mark.parametrize("value", ["inf", "-inf", "nan"])
def test_a_toml_duration_of_inf_or_nan_says_finite(value: str) -> None:
    from yamabico.errors import ScenarioError

    with pytest.raises(ScenarioError, match=f"must be a finite number, not {value}"):
        load_text(f'[kernel]\ndemo = "relay"\n[run]\nduration_s = {value}\n', "s.toml")


def test_logs_that_is_a_file_is_one_line_for_the_default_and_for_o(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "logs").write_text("my notes")
    code, _, err = run(["record", "relay"], capsys)
    assert code == 2 and err.count("\n") == 1
    assert "logs is a file, not a folder" in err
    code, _, err = run(["record", "relay", "-o", "logs/x.mcap"], capsys)
    assert code == 2 and "logs is a file, not a folder" in err and "does not exist" not in err
    assert (tmp_path / "logs").read_text() == "my notes"


def test_the_bar_ends_at_100_percent_when_the_run_ends_early(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    screen = io.StringIO()
    monkeypatch.setattr(
        record_cli, "err_console", lambda: Console(file=screen, force_terminal=True, width=120)
    )
    # The corridor's exit is reached after ~20 s of its 900.
    code, out, _ = run(["record", "corridor", "-o", str(tmp_path / "c.mcap")], capsys)
    assert code == 0 and "run_end    exit" in out
    frames = screen.getvalue()
    assert "100%" in frames
    last = frames.rsplit("corridor", 1)[1]
    assert "100%" in last  # the last frame drawn, not some earlier one
