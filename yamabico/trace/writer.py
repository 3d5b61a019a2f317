"""Record a run to MCAP: the kernel's events on ``/rcs/events``, plus extra JSON channels.

Layout of a log (``docs/trace-format.md`` is the reference)::

    magic, header
    metadata "yamabico.run"      format_version, scenario, seed, yamabico_version, extras
    attachment "scenario.toml"   the scenario text (when there is one)
    chunk, message indexes ...   zstd chunks of ~128 KiB: schema + channel records, then
                                 one JSON message per event (log_time = start + t * 1000 ns)
    data end, summary, footer, magic

Metadata and attachment come *before* the first chunk so that even a log cut
short by a hard kill still says which scenario and seed produced it.

Determinism: nothing here reads a clock. Every byte is a function of the events,
the metadata and the versions of yamabico and mcap (the header's library string),
so the same run gives the same file.

Crash safety, for the recorder (``yamabico record``):

* The file is written beside its name (``PATH.<random>.part``, see
  :mod:`yamabico.outputs`) and renamed onto ``PATH`` when it is finished, so no
  crash leaves half a log under the user's name or replaces their previous one.
* Hard kill (SIGKILL, the process killed by the OS): every chunk is handed to
  the operating system as soon as it is complete, so the reader gets every event
  up to the last complete chunk of the ``.part`` file and reports it incomplete.
* A writer that is garbage-collected, or still open when the interpreter exits
  (a script that forgot ``with`` or ``close()``), is finished then, as by
  :meth:`McapWriter.finish_interrupted`, with a ``RuntimeWarning``.
* Ctrl-C / SIGTERM: run the machine inside :func:`interrupt_guard` with a
  callback that only *asks* the machine to stop. ``Machine.stop`` sets a flag;
  the kernel stops at an event boundary and emits ``run_end`` with reason
  ``"interrupted"`` itself; leaving the ``with`` block finishes the file::

      with McapWriter(path, scenario_name=name, scenario_text=text, seed=seed) as writer:
          machine = build(seed, sink=writer)
          with interrupt_guard(lambda: machine.stop("interrupted")):
              reason = machine.run(until_us)

  If the run is left some other way (a second Ctrl-C raises
  ``KeyboardInterrupt``), ``__exit__`` calls :meth:`McapWriter.finish_interrupted`,
  which appends ``run_end`` reason ``"interrupted"`` unless one was already
  emitted. A ``KeyboardInterrupt`` raised *inside* :meth:`McapWriter.emit` may
  leave the chunk in progress half-written; then that chunk is dropped and the
  ``.part`` file ends as after a hard kill (readable, incomplete). :func:`interrupt_guard`
  exists so that this does not happen. Any other exception (a kernel bug)
  finishes the file without ``run_end`` and leaves it under its ``.part`` name:
  readable, reported incomplete, and not mistaken for the run that was asked for.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import signal
import warnings
import weakref
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from operator import attrgetter
from types import FrameType, TracebackType
from typing import Any, BinaryIO, Final

import msgspec
import numpy as np
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from yamabico import __version__
from yamabico.outputs import AtomicFile
from yamabico.trace import events
from yamabico.trace.chunkwriter import U32, ChunkAppender
from yamabico.trace.events import Event, RunEnd
from yamabico.trace.records import events as events_of

EVENTS_TOPIC: Final = "/rcs/events"
EVENTS_SCHEMA_NAME: Final = "yamabico.trace.Event"
MESSAGE_ENCODING: Final = "json"
SCHEMA_ENCODING: Final = "jsonschema"
METADATA_NAME: Final = "yamabico.run"
SCENARIO_ATTACHMENT: Final = "scenario.toml"
SCENARIO_MEDIA_TYPE: Final = "application/toml"
#: Uncompressed bytes per chunk: small enough that a hard kill loses little,
#: large enough for zstd to compress well (~1000 events).
DEFAULT_CHUNK_SIZE: Final = 128 * 1024
_NS_PER_US: Final = 1000
_U64_MAX: Final = 2**64 - 1
_I64_MAX: Final = 2**63 - 1
_TIME_OF: Final = attrgetter("t")
#: The metadata key of the run's start time (ns since the Unix epoch), when it has one.
START_TIME_KEY: Final = "start_time_ns"
_RESERVED_KEYS: Final = (
    "format_version",
    "scenario",
    "seed",
    "yamabico_version",
    START_TIME_KEY,
)


def _canonical_json(obj: Any) -> bytes:
    """JSON with sorted keys, so a schema's bytes do not depend on dict order."""
    return msgspec.json.encode(obj, order="sorted")


class McapWriter:
    """Record a run to an MCAP file; a :class:`~yamabico.trace.sink.Sink` for the kernel."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        scenario_name: str,
        scenario_text: str | None = None,
        seed: int,
        extra_metadata: Mapping[str, str] | None = None,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        start_time_ns: int | None = None,
    ) -> None:
        """``start_time_ns`` (ns since the Unix epoch) is where virtual time 0 falls on
        MCAP's clock: every ``log_time`` is ``start_time_ns + t * 1000``; it is written
        to the metadata so that readers can take it off again. None: 0, not written."""
        extra = dict(extra_metadata or {})
        clash = sorted(set(extra) & set(_RESERVED_KEYS))
        if clash:
            raise ValueError(f"extra_metadata may not set {', '.join(clash)}")
        self.path = os.fspath(path)
        # Written beside ``path`` and renamed onto it when finished: a crash never
        # leaves half a log under the user's name (nor replaces their old one).
        self._out = AtomicFile(self.path)
        self._file: BinaryIO = self._out.file
        # The writer's own chunking is disabled (huge chunk_size): this class cuts
        # chunks itself so that it can flush each one to the OS at once.
        self._writer = Writer(self._file, chunk_size=2**62, compression=CompressionType.ZSTD)
        self._writer.start(library=f"yamabico/{__version__} {LIBRARY_IDENTIFIER}")
        run = {
            "format_version": events.FORMAT_VERSION,
            "scenario": scenario_name,
            "seed": str(seed),
            "yamabico_version": __version__,
        }
        self._origin_ns = 0 if start_time_ns is None else start_time_ns
        if start_time_ns is not None:
            if not 0 <= start_time_ns <= _U64_MAX:
                raise ValueError(f"start_time_ns {start_time_ns} is not an MCAP time")
            run[START_TIME_KEY] = str(start_time_ns)
        run.update(sorted(extra.items()))
        self._writer.add_metadata(METADATA_NAME, run)
        if scenario_text is not None:
            self._writer.add_attachment(
                create_time=self._origin_ns,
                log_time=self._origin_ns,
                name=SCENARIO_ATTACHMENT,
                media_type=SCENARIO_MEDIA_TYPE,
                data=scenario_text.encode("utf-8"),
            )
        self._channels: dict[str, int] = {}
        self._channel_seq: dict[int, int] = {}
        # Messages go to the Writer's chunk builder directly, a batch at a time, byte
        # for byte as add_message would put them (pinned by the golden logs).
        self._chunks = ChunkAppender(self._writer, chunk_size, self.flush)
        self._channel_id = self._register(EVENTS_TOPIC, EVENTS_SCHEMA_NAME, events.json_schema())
        encoder = msgspec.json.Encoder()
        self._encode = encoder.encode
        self._encode_lines = encoder.encode_lines
        self._emitting = False
        self._closed = False
        self.events_written = 0
        #: The last event emitted, or None.
        self.last_event: Event | None = None
        _UNFINISHED.add(self)

    # -- the kernel's sink ------------------------------------------------

    def emit(self, event: Event) -> None:
        """Write one kernel event as one message on ``/rcs/events``."""
        self._emitting = True
        t_ns = event.t * _NS_PER_US + self._origin_ns
        if not 0 <= t_ns <= _U64_MAX:
            # MCAP times are u64; the JSON keeps the true value for the verifier.
            t_ns = 0 if t_ns < 0 else _U64_MAX
        self._append(self._channel_id, t_ns, self._encode(event), event.seq & U32)
        self.last_event = event
        self.events_written += 1
        self._emitting = False

    def emit_batch(self, seq: int, records: list[Any]) -> None:
        """Write a batch of the kernel's records (``yamabico.trace.sink.BatchSink``)."""
        self.emit_events(events_of(seq, records))

    def emit_events(self, batch: list[Event]) -> None:
        """Write kernel events, in ``seq`` order, as :meth:`emit` of each would.

        They are encoded in one call, as lines (JSON never holds a raw newline), which
        costs half as much as one call per event, and appended to the chunk as one run
        (``yamabico.trace.chunkwriter``).
        """
        if not batch:
            return
        self._emitting = True
        lines = self._encode_lines(batch).split(b"\n")
        del lines[-1]  # the empty one after the last newline
        origin = self._origin_ns
        ts = list(map(_TIME_OF, batch))
        if min(ts) >= 0 and max(ts) * _NS_PER_US + origin <= _I64_MAX:
            stamps = np.array(ts, np.int64)
            stamps *= _NS_PER_US
            stamps += origin
        else:
            # MCAP times are u64; the JSON keeps the true value for the verifier.
            times = [t * _NS_PER_US + origin for t in ts]
            clamped = [0 if t < 0 else _U64_MAX if t > _U64_MAX else t for t in times]
            stamps = np.array(clamped, np.uint64)
        self._chunks.append_run(self._channel_id, stamps, lines, batch[0].seq)
        self.last_event = batch[-1]
        self.events_written += len(batch)
        self._emitting = False

    def _append(self, channel_id: int, t_ns: int, data: bytes, sequence: int) -> None:
        """Add one message to the chunk in progress, as ``Writer.add_message`` does."""
        self._chunks.append(channel_id, t_ns, data, sequence)

    # -- extra channels (the simulator's /sim/* topics) --------------------

    def add_channel(self, topic: str, schema: dict[str, Any]) -> None:
        """Register a JSON channel ``topic`` whose messages follow JSON Schema ``schema``."""
        if topic in self._channels:
            raise ValueError(f"channel {topic} is already registered")
        name = schema.get("title")
        self._register(topic, name if isinstance(name, str) else topic, schema)

    def write_channel(
        self, topic: str, t_us: int, payload: bytes | msgspec.Struct | dict[str, Any]
    ) -> None:
        """Write one message on a channel registered with :meth:`add_channel`."""
        channel_id = self._channels.get(topic)
        if channel_id is None or channel_id == self._channel_id:
            raise ValueError(f"channel {topic} is not registered: call add_channel first")
        data = payload if isinstance(payload, bytes) else self._encode(payload)
        t_ns = min(max(t_us * _NS_PER_US + self._origin_ns, 0), _U64_MAX)
        seq = self._channel_seq[channel_id]
        self._channel_seq[channel_id] = seq + 1
        self._append(channel_id, t_ns, data, seq & U32)

    def _register(self, topic: str, schema_name: str, schema: dict[str, Any]) -> int:
        data = _canonical_json(schema)
        schema_id = self._writer.register_schema(
            name=schema_name, encoding=SCHEMA_ENCODING, data=data
        )
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding=MESSAGE_ENCODING, schema_id=schema_id
        )
        # Both records go into the chunk in progress: count them towards its size.
        self._chunks.pending += 64 + len(data) + len(schema_name) + len(topic)
        self._channels[topic] = channel_id
        self._channel_seq[channel_id] = 0
        return channel_id

    # -- finishing -----------------------------------------------------------

    def flush(self) -> None:
        """End the chunk in progress and hand it to the OS (it survives a hard kill)."""
        self._writer.flush()  # type: ignore[no-untyped-call]
        self._chunks.pending = 0

    def close(self, run_end: RunEnd | None = None) -> None:
        """Emit ``run_end`` (if given) and finish the file: summary, footer, magic."""
        if self._closed:
            return
        if run_end is not None:
            self.emit(run_end)
        self._closed = True
        _UNFINISHED.discard(self)
        try:
            self._writer.finish()  # type: ignore[no-untyped-call]
        except BaseException:
            self._out.abandon()
            raise
        self._out.commit()

    def _abandon(self) -> None:
        """Close the file without its summary, under its temporary name (see the module)."""
        self._closed = True
        _UNFINISHED.discard(self)
        self._out.abandon()

    @property
    def part_path(self) -> str:
        """Where the file is written until it is finished (``PATH.<random>.part``)."""
        return os.fspath(self._out.part)

    def finish_interrupted(self, t_us: int | None = None, *, pu: str | None = None) -> None:
        """End the log with ``run_end`` reason ``"interrupted"`` at ``t_us`` and finish it.

        ``t_us`` defaults to the time of the last event, ``pu`` to its PU. If the
        kernel already emitted a ``run_end`` the file is just finished. If an
        exception interrupted :meth:`emit` halfway, the chunk in progress cannot
        be trusted: the file is closed without it, as after a hard kill.
        """
        if self._closed:
            return
        if self._emitting:
            self._abandon()
            return
        last = self.last_event
        if isinstance(last, RunEnd):
            self.close()
            return
        t_last = 0 if last is None else last.t
        t_end = t_last if t_us is None else max(t_us, t_last)
        self.close(
            RunEnd(
                seq=0 if last is None else last.seq + 1,
                t=t_end,
                pu=(pu if pu is not None else "" if last is None else last.pu),
                reason="interrupted",
                t_end=t_end,
            )
        )

    @property
    def closed(self) -> bool:
        """Whether the file is finished (or abandoned)."""
        return self._closed

    def __enter__(self) -> McapWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is not None and issubclass(exc_type, KeyboardInterrupt):
            self.finish_interrupted()
        elif exc_type is not None and self._emitting:
            # An error inside emit: the chunk in progress may be half-written.
            self._abandon()
        elif exc_type is not None:
            # A kernel bug: finish what was recorded, but beside the user's name
            # (``part_path``), for it is not the run they asked for.
            self._finish_aside()
        else:
            self.close()

    def _finish_aside(self) -> None:
        """Write the summary and footer, and leave the file under its temporary name."""
        if self._closed:
            return
        self._closed = True
        _UNFINISHED.discard(self)
        try:
            self._writer.finish()  # type: ignore[no-untyped-call]
        finally:
            self._out.abandon()

    def __del__(self) -> None:
        # A writer dropped without close() (a script that forgot ``with``): finish
        # the file rather than lose every event, and say so.
        if not getattr(self, "_closed", True):
            _finish_forgotten(self)


#: Writers not yet finished; at interpreter exit each is finished (see __del__).
_UNFINISHED: weakref.WeakSet[McapWriter] = weakref.WeakSet()


def _finish_forgotten(writer: McapWriter) -> None:
    """Finish a writer nobody closed, with a warning that says how to avoid it."""
    warnings.warn(
        f"McapWriter({writer.path!r}) was never closed; finished it now. "
        "Use 'with McapWriter(...) as writer:' or call writer.close()",
        RuntimeWarning,
        stacklevel=2,
    )
    with contextlib.suppress(Exception):
        writer.finish_interrupted()


@atexit.register
def _finish_all() -> None:
    for writer in list(_UNFINISHED):
        if not writer.closed:
            _finish_forgotten(writer)


@contextmanager
def interrupt_guard(on_interrupt: Callable[[], None]) -> Iterator[None]:
    """Turn SIGINT and SIGTERM into one call of ``on_interrupt`` while the block runs.

    ``on_interrupt`` runs inside a signal handler, between two bytecodes of
    whatever the kernel was doing: it must only set a flag (as
    ``Machine.stop`` does), never write to the log. A second signal raises
    ``KeyboardInterrupt`` (the user insists). Outside the main thread, where
    Python cannot install handlers, this does nothing.
    """
    fired = False

    def handler(signum: int, frame: FrameType | None) -> None:
        nonlocal fired
        if fired:
            raise KeyboardInterrupt
        fired = True
        on_interrupt()

    try:
        previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
