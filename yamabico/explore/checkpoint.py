"""An exploration's progress saved as it goes, so that one stopped midway resumes there.

Discussion: an exploration is a preorder of runs (``dfs``) or a sequence of runs by
index (``random``, ``pct``), and what it finds is counted from those runs only
(``yamabico.explore.search``). So its state between two rounds is plain data: the
runs made and, for ``dfs``, the nodes not explored yet with their sleep sets
(:class:`~yamabico.explore.search.Progress`). A :class:`Checkpointer` is handed the
progress after every round and writes it when it is due (every ``every_s`` seconds of
wall time, and never more than a tenth of the time: a save that took 0.2 s waits 2 s),
beside its target and renamed into place, so that a kill leaves the last whole save.
On Ctrl-C the command saves the last round's progress at once. Saving changes where
rounds are cut, never what is found: resumed, the exploration finds what it would
have found in one go (``tests/explore/test_checkpoint.py``).

A saved exploration belongs to one configuration, strategy and seed (its name says
them, as the ledger's row does) and to the code that made its runs: runs made by
other code are not mixed with new ones, so another commit's save is refused.

The file is msgpack (``msgspec``): a head (what it is, its format, the key), then
the choice points' labels once, then the slots, each either runs or a node.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import msgspec

from yamabico.errors import YamabicoError
from yamabico.explore.run import Run
from yamabico.explore.search import Progress, Slot
from yamabico.explore.units import Node
from yamabico.outputs import write_bytes

KIND: Final = "yamabico explore checkpoint"
FORMAT: Final = 1
SUFFIX: Final = ".checkpoint"
#: Seconds of wall time between two saves, by default.
SAVE_EVERY_S: Final = 10.0
#: A save waits at least this many times what the last one took.
COST_FACTOR: Final = 10.0


class _Run(msgspec.Struct, array_like=True, frozen=True):
    labels: list[int]  # indexes into the file's label table
    picks: list[int]
    transitions: int
    reason: str
    final_state: str
    failed: list[str]
    detail: str
    pruned: bool


class _Node(msgspec.Struct, array_like=True, frozen=True):
    prefix: list[int]
    sleep: list[tuple[str, list[str]]]  # sorted: the same progress, the same bytes


class _Slot(msgspec.Struct, array_like=True, frozen=True):
    runs: list[_Run] | None = None
    node: _Node | None = None


class _File(msgspec.Struct, frozen=True):
    kind: str
    format: int
    config_hash: str
    unit: str
    commit: str
    units: int
    elapsed_s: float
    labels: list[str]
    slots: list[_Slot]


@dataclass(frozen=True, slots=True)
class Key:
    """Whose progress a file holds: the ledger row's configuration and unit, the code."""

    config_hash: str
    unit: str  # "dfs seed 0", "random seed 7", ...
    commit: str

    def file_name(self) -> str:
        """The checkpoint's file name (in the exploration's output folder)."""
        return f"explore-{self.unit.replace(' ', '-')}-{self.config_hash}{SUFFIX}"


def encode(key: Key, progress: Progress) -> bytes:
    """The file's bytes for ``progress``."""
    table: dict[str, int] = {}
    slots: list[_Slot] = []
    for slot in progress.slots:
        if isinstance(slot, Node):
            sleep = sorted((k, sorted(f)) for k, f in slot.sleep.items())
            slots.append(_Slot(node=_Node(list(slot.prefix), sleep)))
            continue
        runs = [_run(r, table) for r in slot]
        slots.append(_Slot(runs=runs))
    head = (KIND, FORMAT, key.config_hash, key.unit, key.commit)
    return msgspec.msgpack.encode(
        _File(*head, progress.units, progress.elapsed_s, list(table), slots)
    )


def _run(r: Run, table: dict[str, int]) -> _Run:
    labels = [table.setdefault(label, len(table)) for label in r.labels]
    return _Run(labels, list(r.picks), r.transitions, r.reason, r.final_state,
                list(r.failed), r.detail, r.pruned)  # fmt: skip


def decode(data: bytes, path: Path, key: Key) -> Progress:
    """The progress saved in ``data`` (the file at ``path``), which must be ``key``'s."""
    try:
        saved = msgspec.msgpack.decode(data, type=_File)
    except msgspec.DecodeError as exc:
        raise YamabicoError(
            f"{path} is not an exploration checkpoint ({exc}): remove it, or pass --force "
            "to explore from the start"
        ) from None
    if saved.kind != KIND or saved.format != FORMAT:
        raise YamabicoError(
            f"{path} is not a format-{FORMAT} exploration checkpoint: remove it, or pass "
            "--force to explore from the start"
        )
    if (saved.config_hash, saved.unit) != (key.config_hash, key.unit):
        raise YamabicoError(
            f"{path} holds another exploration ({saved.unit}, configuration "
            f"{saved.config_hash}): remove it, or pass --force to explore from the start"
        )
    if saved.commit != key.commit:
        raise YamabicoError(
            f"{path} was saved by other code (commit {saved.commit[:12] or 'unknown'}), "
            "whose runs are not this code's: pass --force to explore from the start"
        )
    labels = [sys.intern(label) for label in saved.labels]
    try:
        slots: list[Slot] = [_slot(s, labels) for s in saved.slots]
    except (IndexError, ValueError) as exc:
        raise YamabicoError(f"{path} is a corrupt exploration checkpoint ({exc})") from None
    return Progress(slots, saved.units, saved.elapsed_s)


def _slot(slot: _Slot, labels: list[str]) -> Slot:
    if slot.node is not None:
        if slot.runs is not None:
            raise ValueError("a slot holds both runs and a node")
        return Node(list(slot.node.prefix), {k: frozenset(f) for k, f in slot.node.sleep})
    if slot.runs is None:
        raise ValueError("an empty slot")
    out: list[Run] = []
    for r in slot.runs:
        if len(r.labels) != len(r.picks):
            raise ValueError("a run's labels and picks differ in number")
        out.append(
            Run(tuple(labels[i] for i in r.labels), tuple(r.picks), r.transitions, r.reason,
                r.final_state, tuple(r.failed), r.detail, r.pruned)
        )  # fmt: skip
    return out


class Checkpointer:
    """Saves an exploration's progress at ``path`` as it goes (see the module's docstring)."""

    def __init__(self, path: Path, key: Key, *, every_s: float = SAVE_EVERY_S) -> None:
        self.path = path
        self.key = key
        self.every_s = every_s
        self.latest: Progress | None = None
        self._due = time.monotonic() + every_s
        #: Saves written so far.
        self.saves = 0

    def load(self) -> Progress:
        """The progress saved at :attr:`path` (a one-line error if it cannot be resumed)."""
        try:
            data = self.path.read_bytes()
        except OSError as exc:
            raise YamabicoError(f"cannot read {self.path}: {exc.strerror}") from None
        return decode(data, self.path, self.key)

    def offer(self, progress: Progress) -> None:
        """Keep ``progress`` as the latest; write it if a save is due."""
        self.latest = progress
        if time.monotonic() >= self._due:
            self.save()

    def save(self) -> int | None:
        """Write the latest progress now; the runs it holds (None when there is none yet)."""
        if self.latest is None:
            return None
        t0 = time.monotonic()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise YamabicoError(f"cannot write {self.path}: {exc.strerror}") from None
        write_bytes(self.path, encode(self.key, self.latest))
        now = time.monotonic()
        self._due = now + max(self.every_s, COST_FACTOR * (now - t0))
        self.saves += 1
        return self.latest.runs

    def discard(self) -> None:
        """Remove the saved progress (the exploration ended: its row is in the ledger)."""
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.path)
