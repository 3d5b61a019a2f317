"""Columnar output: rows gathered per entity and sent to Rerun in batches.

Discussion: a million events must not become a million ``log`` calls. Each
entity's rows are appended, value after value, to one flat list (``extend`` of a
short tuple: the cheapest thing Python does, and the columns are then slices of
that list, cut in C without touching each row) and sent as one ``send_columns``
batch per entity every so many events
(:mod:`yamabico.replay.timeline` decides how many: memory is bounded by those
events' rows, whatever the length of the log), with two columnar time indexes:
``sim_time`` (a duration timeline of virtual time) and ``seq`` (a sequence
timeline, so a user can step event by event).

The :class:`Recorder` holds the recording and attaches its output (file,
viewer, server) lazily, once the process table is known, so that the default
blueprint can name every PU; static data logged before that is queued.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any, Final

import numpy as np
import pyarrow as pa  # (ships with rerun-sdk)
import rerun as rr

from yamabico.errors import YamabicoError

SIM_TIME: Final = "sim_time"
SEQ: Final = "seq"
#: The latest virtual time Rerun's clock can hold: its durations are int64 nanoseconds
#: (about 292 years); the trace's ``t`` is any integer.
MAX_TIME_US: Final = (2**63 - 1) // 1000

#: Builds the component columns of a batch from its value columns.
ColumnBuilder = Callable[[list[list[Any]]], Iterable[Any]]


class OutOfClockError(YamabicoError):
    """An event's time (or seq) does not fit the recording's timelines."""


class Recorder:
    """A Rerun recording whose output is attached on first use, and its tracks."""

    __slots__ = ("_attach", "_pending", "attached", "rec", "tracks")

    def __init__(self, rec: rr.RecordingStream, attach: Callable[[], None]) -> None:
        self.rec = rec
        self._attach = attach
        self._pending: list[tuple[str, tuple[Any, ...]]] = []
        self.attached = False
        self.tracks: list[Track] = []

    def ensure_attached(self) -> None:
        """Attach the output now (idempotent), then send what was queued."""
        if self.attached:
            return
        self._attach()
        self.attached = True
        pending, self._pending = self._pending, []
        for entity, archetypes in pending:
            self.rec.log(entity, *archetypes, static=True)

    def log_static(self, entity: str, *archetypes: Any) -> None:
        """Log timeless data (walls, graph, styles): queued until the output is attached."""
        if self.attached:
            self.rec.log(entity, *archetypes, static=True)
        else:
            self._pending.append((entity, archetypes))

    def send(
        self, entity: str, t_us: Sequence[int], seq: Sequence[int], columns: Iterable[Any]
    ) -> None:
        """Send one batch of rows of ``entity`` on both timelines."""
        self.ensure_attached()
        # (integers first, then viewed as durations: twice as fast as converting to them)
        try:
            stamps = np.asarray(t_us, dtype=np.int64)
            seqs = np.asarray(seq, dtype=np.int64)
        except OverflowError:
            stamps = None
        if stamps is None or (
            len(stamps) and max(-int(stamps.min()), int(stamps.max())) > MAX_TIME_US
        ):
            raise OutOfClockError(
                f"virtual time {max(t_us, key=abs)} us (seq {max(seq)}) is beyond the "
                f"replay's clock: Rerun holds times up to {MAX_TIME_US} us (about 292 years)"
            )
        self.rec.send_columns(
            entity,
            indexes=[
                rr.TimeColumn(SIM_TIME, duration=stamps.view("timedelta64[us]")),
                rr.TimeColumn(SEQ, sequence=seqs),
            ],
            columns=columns,
        )

    def flush_all(self) -> None:
        """Send every row gathered so far."""
        for track in self.tracks:
            track.flush()


class Track:
    """The rows of one entity, kept until a batch is full.

    A row is ``(t_us, seq, value, ...)``, of :attr:`width` values, stored one after
    the other in :attr:`flat`; hot paths extend it directly
    (``track.flat.extend((t, seq, v))``), and the pass has the :class:`Recorder`
    send them every so many events. The builder gets the value columns (one list
    per value of the row).
    """

    __slots__ = ("_build", "_recorder", "entity", "flat", "rows_sent", "width")

    def __init__(
        self, recorder: Recorder, entity: str, build: ColumnBuilder, width: int = 0
    ) -> None:
        self.entity = entity
        self._recorder = recorder
        self._build = build
        self.width = width  # values per row; 0: taken from the first row added
        self.flat: list[Any] = []
        self.rows_sent = 0
        recorder.tracks.append(self)

    @property
    def rows(self) -> list[tuple[Any, ...]]:
        """The rows gathered so far, as tuples."""
        w = self.width
        if not w:
            return []
        return list(zip(*(self.flat[i::w] for i in range(w)), strict=True))

    def add(self, row: tuple[Any, ...]) -> None:
        """Append one row ``(t_us, seq, value, ...)``."""
        if not self.width:
            self.width = len(row)
        self.flat.extend(row)

    def flush(self) -> None:
        """Send the rows gathered so far."""
        flat = self.flat
        if not flat:
            return
        w = self.width
        t_us, seq, *values = [flat[i::w] for i in range(w)]
        self.rows_sent += len(t_us)
        flat.clear()  # in place: hot paths may hold ``flat.extend``
        self._recorder.send(self.entity, t_us, seq, self._build(values))


def scalars(values: list[list[Any]]) -> list[Any]:
    """Columns of a time series whose rows hold one float."""
    return list(rr.Scalars.columns(scalars=np.asarray(values[0], dtype=np.float64)))


def utf8(texts: list[str]) -> pa.Array:
    """A column of strings as Arrow, at once (Rerun's own conversion goes string by string)."""
    return pa.array(texts, type=pa.utf8())


def text_log(values: list[list[Any]]) -> list[Any]:
    """Columns of a text log whose rows hold ``text, level``."""
    return list(rr.TextLog.columns(text=utf8(values[0]), level=utf8(values[1])))
