"""Where a command writes: never over one of its inputs, never over a file without
``--force``, never a suffix of another format, never half a file under the user's name.

Every command that writes a file (a log, an ``.rrd``, a JUnit report, a graph, a
counterexample) goes through two steps::

    out = check_output(path, inputs=[log], suffixes=(".rrd",), force=force, what="--save")
    with atomic_path(out) as tmp:       # a temporary file beside ``out``
        write_everything_to(tmp)        # renamed onto ``out`` only if this returns

:func:`check_output` refuses, with one line that says what to do, an output that
is one of the command's inputs (the same resolved path, or the same inode: a hard
link or a symlink to it), an existing file (unless ``force`` or ``replaceable``
says it may go), a suffix that names another format (naming the right one), a
missing folder, a folder that is a file, and a folder. :func:`atomic_path` and
:class:`AtomicFile` write beside the target (``NAME.<random>.part``) and rename
into place when the file is complete; on a failure the temporary file is removed
(or, with ``keep_on_error``, left so that what was written can still be read).

This module is a leaf: it imports nothing of yamabico but the errors, so that
every layer (the trace writer included) can use it.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import BinaryIO, Final

from yamabico.errors import YamabicoError

#: What each suffix a yamabico command writes or reads names (for a refusal's message).
FORMATS: Final[dict[str, str]] = {
    ".mcap": "an MCAP log",
    ".rrd": "a Rerun recording",
    ".xml": "an XML (JUnit) report",
    ".graphml": "a GraphML graph",
    ".dot": "a Graphviz graph",
    ".json": "a JSON file",
    ".jsonl": "a JSON Lines file",
    ".toml": "a scenario (TOML)",
    ".pftrace": "a Perfetto trace",
}
#: The suffix of the temporary file an output is written to before its rename.
PART_SUFFIX: Final = ".part"

PathLike = str | os.PathLike[str]


class OutputError(YamabicoError):
    """An output that would lose data or name the wrong format."""


def same_file(a: PathLike, b: PathLike) -> bool:
    """Whether ``a`` and ``b`` are one file: the same resolved path or the same inode."""
    pa, pb = Path(a), Path(b)
    try:
        if pa.resolve() == pb.resolve():
            return True
    except (OSError, RuntimeError):  # a symlink loop: compare what stat says
        pass
    try:
        return os.path.samefile(pa, pb)
    except OSError:  # one of them does not exist (yet): not the same file
        return False


def check_not_input(path: PathLike, inputs: Iterable[PathLike], *, what: str = "output") -> None:
    """Refuse an output that is one of the command's inputs."""
    for source in inputs:
        if same_file(path, source):
            raise OutputError(
                f"{what} {os.fspath(path)} is the input {os.fspath(source)}; "
                "writing it would destroy the input: choose another file name"
            )


def check_suffix(path: PathLike, suffixes: Iterable[str], *, what: str = "output") -> None:
    """Refuse a suffix that names another known format; ``suffixes`` are the right ones.

    A suffix no yamabico format uses (or none) is left to the user: ``-o run`` is fine.
    """
    right = tuple(suffixes)
    suffix = Path(path).suffix.lower()
    if not right or suffix in right or suffix not in FORMATS:
        return
    names = " or ".join(right)
    raise OutputError(
        f"{what} {os.fspath(path)}: {suffix} names {FORMATS[suffix]}, but this writes "
        f"{FORMATS.get(right[0], right[0] + ' files')}: use a {names} name"
    )


def check_folder(path: PathLike, *, what: str = "output") -> None:
    """Refuse an output whose folder is missing, a file, or not writable, or that is a folder."""
    out = Path(path)
    if out.is_dir():
        raise OutputError(
            f"{what} {out} is a folder; give a file name such as {out / ('run' + out.suffix)}"
        )
    folder = out.parent
    # The nearest part of the path that exists says what is wrong with it.
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if existing.exists() and not existing.is_dir():
        raise OutputError(
            f"cannot write {out}: {existing} is a file, not a folder "
            "(move it away or choose another output)"
        )
    if existing != folder:
        raise OutputError(f"cannot write {out}: the folder {folder} does not exist (create it)")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write {out}: the folder {folder} is not writable")


def check_output(
    path: PathLike,
    *,
    inputs: Iterable[PathLike] = (),
    suffixes: Iterable[str] = (),
    force: bool = False,
    replaceable: Callable[[Path], bool] | None = None,
    what: str = "output",
) -> Path:
    """Every check of an output before anything is written; returns ``path`` as a Path.

    Args:
        path: where the command will write.
        inputs: the files the command reads; none of them may be ``path`` (even
            with ``force``).
        suffixes: the suffixes of the format written (the first is named in errors).
        force: replace an existing file (the user said ``--force``).
        replaceable: says whether an existing file may be replaced without
            ``force`` (for instance: the same run, so the same bytes).
        what: how the error names the output (``"--save"``, ``"-o"``, ...).
    """
    out = Path(path)
    check_not_input(out, inputs, what=what)
    check_suffix(out, suffixes, what=what)
    check_folder(out, what=what)
    if out.exists() and not force and not (replaceable is not None and replaceable(out)):
        raise OutputError(f"{what} {out} exists; pass --force to replace it")
    return out


def part_path(path: PathLike) -> Path:
    """A fresh temporary file beside ``path`` (``NAME.<random>.part``), created empty."""
    out = Path(path)
    fd, name = tempfile.mkstemp(prefix=f"{out.name}.", suffix=PART_SUFFIX, dir=out.parent or ".")
    os.close(fd)
    return Path(name)


def _commit(tmp: Path, out: Path) -> None:
    """Rename ``tmp`` onto ``out`` with the permissions a new file would get."""
    umask = os.umask(0)
    os.umask(umask)
    with contextlib.suppress(OSError):
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a log is as readable as any file
    os.replace(tmp, out)


@contextlib.contextmanager
def atomic_path(path: PathLike, *, keep_on_error: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` if the block succeeds.

    For writers that want a file name (Rerun's ``save``, networkx's writers). On
    an exception the temporary file is removed, unless ``keep_on_error``; an
    ``OSError`` becomes an :class:`OutputError` naming ``path``.
    """
    out = Path(path)
    try:
        tmp = part_path(out)
    except OSError as exc:
        raise OutputError(f"cannot write {out}: {exc.strerror}") from None
    try:
        yield tmp
    except BaseException as exc:
        if not keep_on_error:
            tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError):  # a full disk, a lost mount: the user's to fix
            raise OutputError(f"cannot write {out}: {exc.strerror or exc}") from None
        raise
    try:
        _commit(tmp, out)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"cannot write {out}: {exc.strerror}") from None


def write_bytes(path: PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


class AtomicFile:
    """A binary file written beside its target and renamed onto it by :meth:`commit`.

    For writers that outlive one ``with`` block (the MCAP writer). :meth:`abandon`
    closes the temporary file and leaves it (``NAME.<random>.part``): what was
    written stays readable, never under the user's name.
    """

    def __init__(self, path: PathLike) -> None:
        self.path = Path(path)
        try:
            self.part = part_path(self.path)
            self.file: BinaryIO = open(self.part, "wb")  # noqa: SIM115 (closed by commit/abandon)
        except OSError as exc:
            raise OutputError(f"cannot write {self.path}: {exc.strerror}") from None
        self.done = False

    def commit(self) -> None:
        """Close the file and rename it onto its target."""
        if self.done:
            return
        self.done = True
        self.file.close()
        try:
            _commit(self.part, self.path)
        except OSError as exc:
            raise OutputError(
                f"cannot write {self.path}: {exc.strerror}; what was written is in {self.part}"
            ) from None

    def abandon(self) -> None:
        """Close the file and leave it where it is, under its temporary name."""
        if self.done:
            return
        self.done = True
        self.file.close()

    def discard(self) -> None:
        """Close the file and remove it."""
        self.abandon()
        self.part.unlink(missing_ok=True)
