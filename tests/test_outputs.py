"""The output-safety helper: inputs, existing files, suffixes, folders, temporary files."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from yamabico.outputs import (
    AtomicFile,
    OutputError,
    atomic_path,
    check_output,
    check_suffix,
    same_file,
    write_bytes,
)


def test_same_file_by_path_symlink_and_hard_link(tmp_path: Path) -> None:
    a = tmp_path / "a.mcap"
    a.write_bytes(b"log")
    (tmp_path / "sub").mkdir()
    (tmp_path / "link.mcap").symlink_to(a)
    os.link(a, tmp_path / "hard.rrd")
    assert same_file(a, tmp_path / "sub" / ".." / "a.mcap")
    assert same_file(a, tmp_path / "link.mcap")
    assert same_file(a, tmp_path / "hard.rrd")  # another name, the same inode
    assert not same_file(a, tmp_path / "other.mcap")  # does not exist yet
    (tmp_path / "copy.mcap").write_bytes(b"log")
    assert not same_file(a, tmp_path / "copy.mcap")  # same bytes, another file


def test_an_input_is_refused_even_with_force(tmp_path: Path) -> None:
    log = tmp_path / "x.mcap"
    log.write_bytes(b"precious")
    with pytest.raises(OutputError, match="is the input"):
        check_output(log, inputs=[tmp_path / "y.mcap", log], force=True)
    assert log.read_bytes() == b"precious"


def test_an_existing_file_needs_force_or_a_replaceable_verdict(tmp_path: Path) -> None:
    out = tmp_path / "out.xml"
    assert check_output(out) == out  # a new file is fine
    out.write_bytes(b"old")
    with pytest.raises(OutputError, match="exists; pass --force"):
        check_output(out, what="--junit")
    assert check_output(out, force=True) == out
    assert check_output(out, replaceable=lambda p: p.read_bytes() == b"old") == out
    with pytest.raises(OutputError):
        check_output(out, replaceable=lambda p: False)


@pytest.mark.parametrize(
    ("name", "suffixes", "right"),
    [
        ("out.mcap", (".rrd",), ".rrd"),
        ("out.rrd", (".mcap",), ".mcap"),
        ("audit.json", (".xml",), ".xml"),
        ("g.mcap", (".graphml", ".dot", ".json"), ".graphml or .dot or .json"),
    ],
)
def test_a_suffix_of_another_format_is_refused_naming_the_right_one(
    name: str, suffixes: tuple[str, ...], right: str
) -> None:
    with pytest.raises(OutputError, match=f"use a {right} name"):
        check_suffix(name, suffixes)


def test_the_right_suffix_or_an_unknown_one_is_left_alone() -> None:
    check_suffix("run.mcap", (".mcap",))
    check_suffix("run.MCAP", (".mcap",))
    check_suffix("run", (".mcap",))  # no suffix: the user's choice
    check_suffix("run.bin", (".mcap",))  # no yamabico format uses .bin


def test_folders_missing_a_file_or_the_output_itself(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="does not exist"):
        check_output(tmp_path / "no" / "x.mcap")
    (tmp_path / "logs").write_text("a file, not a folder")
    with pytest.raises(OutputError, match="logs is a file, not a folder"):
        check_output(tmp_path / "logs" / "x.mcap")
    with pytest.raises(OutputError, match="logs is a file, not a folder"):
        check_output(tmp_path / "logs" / "deeper" / "x.mcap")
    (tmp_path / "d.mcap").mkdir()
    with pytest.raises(OutputError, match="is a folder"):
        check_output(tmp_path / "d.mcap")


def test_atomic_path_renames_when_the_block_succeeds(tmp_path: Path) -> None:
    out = tmp_path / "g.graphml"
    out.write_bytes(b"old")
    with atomic_path(out) as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith("g.graphml.")
        tmp.write_bytes(b"new")
        assert out.read_bytes() == b"old"  # nothing under the name until it is complete
    assert out.read_bytes() == b"new"
    assert list(tmp_path.iterdir()) == [out]
    assert out.stat().st_mode & 0o644 == 0o644  # as readable as any new file


def test_atomic_path_leaves_the_old_file_when_the_block_fails(tmp_path: Path) -> None:
    out = tmp_path / "audit.xml"
    out.write_bytes(b"old")
    with pytest.raises(RuntimeError), atomic_path(out) as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("crash")
    assert out.read_bytes() == b"old"
    assert list(tmp_path.iterdir()) == [out]  # the temporary file is gone


def test_write_bytes_and_atomic_file(tmp_path: Path) -> None:
    write_bytes(tmp_path / "a.toml", b"x = 1\n")
    assert (tmp_path / "a.toml").read_bytes() == b"x = 1\n"
    f = AtomicFile(tmp_path / "b.mcap")
    f.file.write(b"part")
    assert not (tmp_path / "b.mcap").exists()
    f.commit()
    assert (tmp_path / "b.mcap").read_bytes() == b"part"
    g = AtomicFile(tmp_path / "c.mcap")
    g.file.write(b"half")
    g.abandon()
    assert not (tmp_path / "c.mcap").exists() and g.part.read_bytes() == b"half"
    h = AtomicFile(tmp_path / "d.mcap")
    h.discard()
    assert not h.part.exists() and not (tmp_path / "d.mcap").exists()
