"""No command writes over one of its inputs, replaces a file without --force, or writes
a suffix of another format; every output appears whole or not at all."""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

import click
import pytest

from yamabico.cli import COMMANDS, LazyGroup, cli, main

RELAY = '[kernel]\ndemo = "relay"\n[run]\nduration_s = 1\n'


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    out, err = capsys.readouterr()
    code = exit_info.value.code
    return (code if isinstance(code, int) else 0), out, err


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One small log, recorded once (the kernel-only relay: fast)."""
    folder = tmp_path_factory.mktemp("recorded")
    path = folder / "relay.mcap"
    with pytest.raises(SystemExit) as exit_info:
        main(["record", "relay", "--duration", "1", "-q", "-o", str(path)])
    assert exit_info.value.code in (0, None)
    return path


@pytest.fixture
def files(tmp_path: Path, recorded: Path) -> dict[str, Path]:
    """A log, a second log, a scenario, and links to them, in a fresh folder."""
    log = tmp_path / "x.mcap"
    shutil.copy(recorded, log)
    other = tmp_path / "y.mcap"
    shutil.copy(recorded, other)
    scenario = tmp_path / "s.toml"
    scenario.write_text(RELAY, encoding="utf-8")
    (tmp_path / "sym.mcap").symlink_to(log)
    os.link(log, tmp_path / "hard.rrd")
    os.link(scenario, tmp_path / "hard.mcap")
    return {"log": log, "other": other, "scenario": scenario}


#: Every command that writes a file, with every way its output can be one of its inputs.
#: ``{log}``, ``{other}``, ``{scenario}`` are inputs; ``{dir}`` is their folder.
AGAINST_AN_INPUT: list[tuple[str, list[str], str]] = [
    ("record", ["record", "{scenario}", "-o", "{scenario}"], "scenario"),
    ("record", ["record", "{scenario}", "-o", "{dir}/hard.mcap"], "scenario"),  # hard link
    ("record", ["record", "{scenario}", "-o", "{dir}/../{dirname}/s.toml", "--force"], "scenario"),
    ("verify", ["verify", "{log}", "--junit", "{log}"], "log"),
    ("verify", ["verify", "{log}", "{other}", "--junit", "{other}", "--force"], "other"),
    ("verify", ["verify", "{log}", "--junit", "{dir}/sym.mcap"], "log"),  # symlink
    ("graph", ["graph", "{log}", "-o", "{log}"], "log"),
    ("graph", ["graph", "{log}", "-o", "{dir}/sym.mcap", "--force"], "log"),
    ("replay", ["replay", "{log}", "--save", "{log}"], "log"),
    ("replay", ["replay", "{log}", "--save", "{dir}/hard.rrd", "--force"], "log"),  # hard link
    ("replay", ["replay", "{log}", "--save", "{log}", "--serve"], "log"),
    ("export", ["export", "{log}", "--perfetto", "{log}", "--force"], "log"),
    ("export", ["export", "{log}", "--perfetto", "{dir}/hard.rrd"], "log"),  # hard link
]

#: Commands that write no file a user names (fuzz writes counterexample-<hash> files
#: into --out: a name that depends only on the machine, never an input's).
NO_OUTPUT_FILE = {"info", "reproduce", "scenarios", "fuzz", "timing", "explore", "ledger"}


@pytest.mark.parametrize(
    ("command", "argv", "victim"),
    AGAINST_AN_INPUT,
    ids=[" ".join(a) for _, a, _ in AGAINST_AN_INPUT],
)
def test_no_command_writes_over_one_of_its_inputs(
    command: str,
    argv: list[str],
    victim: str,
    files: dict[str, Path],
    capsys: pytest.CaptureFixture[str],
) -> None:
    folder = files["log"].parent
    names = {k: str(v) for k, v in files.items()}
    args = [a.format(**names, dir=folder, dirname=folder.name) for a in argv]
    before = {k: digest(v) for k, v in files.items()}
    listing = sorted(p.name for p in folder.iterdir())
    code, _out, err = run(args, capsys)
    assert code == 2, err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert "is the input" in err and "Traceback" not in err
    assert {k: digest(v) for k, v in files.items()} == before  # every input untouched
    assert sorted(p.name for p in folder.iterdir()) == listing  # and nothing else written


def _writes_a_file(command: click.Command) -> bool:
    """Whether a command has an option naming a file it writes."""
    names = {"output", "save", "junit", "perfetto_out"}
    return any(isinstance(p, click.Option) and p.name in names for p in command.params)


def test_the_table_covers_every_command_that_writes_a_file() -> None:
    ctx = click.Context(cli)
    assert isinstance(cli, LazyGroup)
    writers = set()
    for name in COMMANDS:
        command = cli.get_command(ctx, name)
        assert command is not None
        if _writes_a_file(command):
            writers.add(name)
    assert writers == {c for c, _, _ in AGAINST_AN_INPUT}
    assert writers | NO_OUTPUT_FILE == set(COMMANDS)


EXISTING: list[tuple[list[str], str]] = [
    (["record", "{scenario}", "-o", "{dir}/out.mcap"], "out.mcap"),
    (["verify", "{log}", "--junit", "{dir}/out.xml"], "out.xml"),
    (["graph", "{log}", "-o", "{dir}/out.graphml"], "out.graphml"),
    (["replay", "{log}", "--save", "{dir}/out.rrd"], "out.rrd"),
    (["export", "{log}", "--perfetto", "{dir}/out.pftrace", "--no-verify"], "out.pftrace"),
]


@pytest.mark.parametrize(("argv", "name"), EXISTING, ids=[n for _, n in EXISTING])
def test_an_existing_output_is_replaced_only_with_force(
    argv: list[str], name: str, files: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    folder = files["log"].parent
    args = [a.format(log=files["log"], scenario=files["scenario"], dir=folder) for a in argv]
    target = folder / name
    target.write_bytes(b"somebody's 215 s run")
    code, _out, err = run(args, capsys)
    assert code == 2 and "exists; pass --force to replace it" in err and err.count("\n") == 1
    assert target.read_bytes() == b"somebody's 215 s run"
    code, _out, err = run([*args, "--force"], capsys)
    assert code in (0, 1), err  # verify may find a failure; it still writes its report
    assert target.read_bytes() != b"somebody's 215 s run"
    assert not list(folder.glob("*.part"))


WRONG_SUFFIX: list[tuple[list[str], str]] = [
    (["record", "{scenario}", "-o", "{dir}/out.rrd"], "use a .mcap name"),
    (["replay", "{log}", "--save", "{dir}/out.mcap"], "use a .rrd name"),
    (["verify", "{log}", "--junit", "{dir}/out.json"], "use a .xml name"),
    (["graph", "{log}", "-o", "{dir}/out.mcap"], "use a .graphml or .dot or .json name"),
    (["export", "{log}", "--perfetto", "{dir}/out.mcap"], "use a .pftrace name"),
]


@pytest.mark.parametrize(("argv", "hint"), WRONG_SUFFIX, ids=[h for _, h in WRONG_SUFFIX])
def test_a_suffix_naming_another_format_is_refused(
    argv: list[str], hint: str, files: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    folder = files["log"].parent
    args = [a.format(log=files["log"], scenario=files["scenario"], dir=folder) for a in argv]
    listing = sorted(p.name for p in folder.iterdir())
    code, _out, err = run(args, capsys)
    assert code == 2 and hint in err and err.count("\n") == 1
    assert sorted(p.name for p in folder.iterdir()) == listing


def test_the_default_log_is_replaced_by_the_same_run_only(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert run(["record", "relay", "-q"], capsys)[0] == 0
    log = tmp_path / "logs" / "relay-s0.mcap"
    first = digest(log)
    # The same scenario, seed and duration: the same bytes, so no --force is needed.
    assert run(["record", "relay", "-q"], capsys)[0] == 0
    assert digest(log) == first
    # A short trial gets a name of its own and never clobbers the full run.
    assert run(["record", "relay", "-q", "--duration", "0.5"], capsys)[0] == 0
    assert (tmp_path / "logs" / "relay-s0-0.5s.mcap").is_file() and digest(log) == first
    # Anything else under the default name is kept unless --force.
    log.write_bytes(b"not this run")
    code, _, err = run(["record", "relay", "-q"], capsys)
    assert code == 2 and "exists; pass --force" in err
    assert log.read_bytes() == b"not this run"
    assert run(["record", "relay", "-q", "--force"], capsys)[0] == 0
    assert digest(log) == first


def test_a_crashing_replay_leaves_no_half_recording(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from yamabico.errors import YamabicoError
    from yamabico.replay import graph

    def boom(*args: object, **kwargs: object) -> tuple[int, int]:
        raise YamabicoError("planted failure halfway through the replay")

    monkeypatch.setattr(graph, "log_graph", boom)
    folder = files["log"].parent
    out = folder / "out.rrd"
    out.write_bytes(b"yesterday's recording")
    code, _, err = run(["replay", str(files["log"]), "--save", str(out), "--force"], capsys)
    assert code == 2 and "planted failure" in err
    assert out.read_bytes() == b"yesterday's recording"
    assert not list(folder.glob("*.part"))


def test_a_crashing_graph_writer_leaves_no_half_graph(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import networkx as nx

    def half(g: object, path: str) -> None:
        Path(path).write_text("<graphml half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(nx, "write_graphml", half)
    folder = files["log"].parent
    code, _, err = run(["graph", str(files["log"]), "-o", str(folder / "g.graphml")], capsys)
    assert code == 2 and "No space left on device" in err
    assert not (folder / "g.graphml").exists() and not list(folder.glob("*.part"))


def test_replay_without_a_display_keeps_an_existing_rrd_unless_force(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import sys

    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    rrd = files["log"].with_suffix(".rrd")
    rrd.write_bytes(b"an annotated recording")
    code, _, err = run(["replay", str(files["log"])], capsys)
    assert code == 2 and "exists; pass --force" in err and err.count("\n") == 1
    assert rrd.read_bytes() == b"an annotated recording"
    code, _, err = run(["replay", str(files["log"]), "--force"], capsys)
    assert code == 0 and rrd.read_bytes() != b"an annotated recording"


def test_recording_a_counterexample_never_writes_over_its_toml(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from yamabico.fuzz.ops import OpSend
    from yamabico.fuzz.scenario import FuzzScenario, ProcessSpec, PuSpec, to_toml

    machine = FuzzScenario(
        pus=(PuSpec("a"),),
        processes=(ProcessSpec("a", 1, "P", 10, ops=(OpSend(("a", 2), 4, 0),)),),
    )
    toml = tmp_path / "counterexample-x.toml"
    toml.write_text(to_toml(machine), encoding="utf-8")
    before = digest(toml)
    code, _, err = run(["record", str(toml), "-o", str(toml)], capsys)
    assert code == 2 and "is the input" in err
    assert digest(toml) == before and sorted(tmp_path.iterdir()) == [toml]
    code, _, err = run(["record", str(toml), "-o", str(tmp_path / "c.mcap")], capsys)
    assert code == 0, err
