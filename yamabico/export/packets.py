"""Perfetto ``TracePacket``\\ s, framed as the ``perfetto`` package's streaming builder
frames them, made fast by reuse.

``perfetto.trace_builder.proto_builder.StreamingTraceProtoBuilder.write_packet`` wraps
each packet in a fresh ``Trace`` message and serializes it (~4 µs a packet in Python).
The exporter writes about one packet per two events, so it keeps one ``Trace`` holding
one packet per *shape* (slice begin, slice end, instant, counter, ...), sets only the
fields that change and serializes that (~1 µs): the same bytes, from the same protos.
A file is then a concatenation of one-packet ``Trace`` messages, which protobuf (and
Perfetto) read as one ``Trace``.
"""

from __future__ import annotations

from typing import Any, Final

from perfetto.protos.perfetto.trace.perfetto_trace_pb2 import (
    CounterDescriptor,
    Trace,
    TracePacket,
    TrackDescriptor,
    TrackEvent,
)

#: The trusted_packet_sequence_id of every packet (one writer, one sequence).
SEQUENCE_ID: Final = 1


class _Shape:
    """One reusable one-packet ``Trace`` whose track event has a fixed type."""

    __slots__ = ("event", "packet", "serialize")

    def __init__(self, kind: int, name: str | None = None) -> None:
        trace = Trace()
        self.packet: Any = trace.packet.add()
        self.packet.trusted_packet_sequence_id = SEQUENCE_ID
        self.event: Any = self.packet.track_event
        self.event.type = kind
        if name is not None:
            self.event.name = name
        self.serialize = trace.SerializeToString


class Packets:
    """Encoders of the exporter's packets; each returns the framed bytes."""

    def __init__(self) -> None:
        self._begin = _Shape(TrackEvent.TYPE_SLICE_BEGIN, "")
        self._end = _Shape(TrackEvent.TYPE_SLICE_END)
        self._instant = _Shape(TrackEvent.TYPE_INSTANT, "")
        self._flow_out = _Shape(TrackEvent.TYPE_INSTANT, "")
        self._flow_out.event.flow_ids.append(0)
        self._flow_in = _Shape(TrackEvent.TYPE_INSTANT, "")
        self._flow_in.event.terminating_flow_ids.append(0)
        self._count = _Shape(TrackEvent.TYPE_COUNTER)
        self._count.event.counter_value = 0
        self._level = _Shape(TrackEvent.TYPE_COUNTER)
        self._level.event.double_counter_value = 0.0

    def slice_begin(self, t_ns: int, track: int, name: str) -> bytes:
        """A slice named ``name`` opens on ``track``."""
        s = self._begin
        s.packet.timestamp = t_ns
        s.event.track_uuid = track
        s.event.name = name
        return s.serialize()  # type: ignore[no-any-return]

    def slice_end(self, t_ns: int, track: int) -> bytes:
        """The innermost open slice of ``track`` closes."""
        s = self._end
        s.packet.timestamp = t_ns
        s.event.track_uuid = track
        return s.serialize()  # type: ignore[no-any-return]

    def instant(self, t_ns: int, track: int, name: str) -> bytes:
        """An instant event."""
        s = self._instant
        s.packet.timestamp = t_ns
        s.event.track_uuid = track
        s.event.name = name
        return s.serialize()  # type: ignore[no-any-return]

    def flow_start(self, t_ns: int, track: int, name: str, flow: int) -> bytes:
        """An instant event that starts flow ``flow``."""
        s = self._flow_out
        s.packet.timestamp = t_ns
        s.event.track_uuid = track
        s.event.name = name
        s.event.flow_ids[0] = flow
        return s.serialize()  # type: ignore[no-any-return]

    def flow_end(self, t_ns: int, track: int, name: str, flow: int) -> bytes:
        """An instant event that ends flow ``flow``."""
        s = self._flow_in
        s.packet.timestamp = t_ns
        s.event.track_uuid = track
        s.event.name = name
        s.event.terminating_flow_ids[0] = flow
        return s.serialize()  # type: ignore[no-any-return]

    def count(self, t_ns: int, track: int, value: int) -> bytes:
        """An integer sample of counter track ``track``."""
        s = self._count
        s.packet.timestamp = t_ns
        s.event.track_uuid = track
        s.event.counter_value = value
        return s.serialize()  # type: ignore[no-any-return]

    def level(self, t_ns: int, track: int, value: float) -> bytes:
        """A floating-point sample of counter track ``track``."""
        s = self._level
        s.packet.timestamp = t_ns
        s.event.track_uuid = track
        s.event.double_counter_value = value
        return s.serialize()  # type: ignore[no-any-return]


def _framed(packet: Any) -> bytes:
    trace = Trace()
    trace.packet.append(packet)
    return trace.SerializeToString()  # type: ignore[no-any-return]


def first_packet() -> bytes:
    """The sequence's first packet: it clears the (unused) incremental state, as Perfetto
    expects of a new sequence."""
    packet = TracePacket(
        trusted_packet_sequence_id=SEQUENCE_ID,
        sequence_flags=TracePacket.SEQ_INCREMENTAL_STATE_CLEARED,
    )
    return _framed(packet)


def process_track(uuid: int, pid: int, name: str) -> bytes:
    """A process track (a PU): Perfetto groups its thread tracks under it."""
    desc = TrackDescriptor(uuid=uuid, name=name)
    desc.process.pid = pid
    desc.process.process_name = name
    return _framed(TracePacket(trusted_packet_sequence_id=SEQUENCE_ID, track_descriptor=desc))


def thread_track(uuid: int, pid: int, tid: int, name: str) -> bytes:
    """A thread track (a process of the paper) of the process track of ``pid``."""
    desc = TrackDescriptor(uuid=uuid, name=name)
    desc.thread.pid = pid
    desc.thread.tid = tid
    desc.thread.thread_name = name
    return _framed(TracePacket(trusted_packet_sequence_id=SEQUENCE_ID, track_descriptor=desc))


def counter_track(uuid: int, parent: int, name: str, *, unit_bytes: bool) -> bytes:
    """A counter track under ``parent`` (bytes, or a plain number such as a percentage)."""
    desc = TrackDescriptor(uuid=uuid, parent_uuid=parent, name=name)
    if unit_bytes:
        desc.counter.unit = CounterDescriptor.UNIT_SIZE_BYTES
    else:
        desc.counter.unit_name = "%"
    return _framed(TracePacket(trusted_packet_sequence_id=SEQUENCE_ID, track_descriptor=desc))
