"""The reused packet shapes give exactly the bytes of a fresh packet per event, framed as
the perfetto package's streaming builder frames it."""

from __future__ import annotations

import io

from hypothesis import given
from hypothesis import strategies as st
from perfetto.protos.perfetto.trace.perfetto_trace_pb2 import TracePacket, TrackEvent
from perfetto.trace_builder.proto_builder import StreamingTraceProtoBuilder

from yamabico.export.packets import SEQUENCE_ID, Packets

U64 = st.integers(0, 2**64 - 1)
NAMES = st.text(max_size=40)


def _builder_bytes(**fields: object) -> bytes:
    out = io.BytesIO()
    event = fields.pop("event")
    packet = TracePacket(trusted_packet_sequence_id=SEQUENCE_ID, track_event=event, **fields)
    StreamingTraceProtoBuilder(out).write_packet(packet)
    return out.getvalue()


@given(st.lists(st.tuples(st.sampled_from(range(7)), U64, U64, NAMES, U64), max_size=20))
def test_each_shape_is_the_builders_packet(calls: list[tuple[int, int, int, str, int]]) -> None:
    p = Packets()
    for shape, t, track, name, n in calls:
        flow = n or 1
        value = n - 2**63  # any int64
        level = n / 7
        got, event = {
            0: (p.slice_begin(t, track, name), TrackEvent(type=1, track_uuid=track, name=name)),
            1: (p.slice_end(t, track), TrackEvent(type=2, track_uuid=track)),
            2: (p.instant(t, track, name), TrackEvent(type=3, track_uuid=track, name=name)),
            3: (
                p.flow_start(t, track, name, flow),
                TrackEvent(type=3, track_uuid=track, name=name, flow_ids=[flow]),
            ),
            4: (
                p.flow_end(t, track, name, flow),
                TrackEvent(type=3, track_uuid=track, name=name, terminating_flow_ids=[flow]),
            ),
            5: (
                p.count(t, track, value),
                TrackEvent(type=4, track_uuid=track, counter_value=value),
            ),
            6: (
                p.level(t, track, level),
                TrackEvent(type=4, track_uuid=track, double_counter_value=level),
            ),
        }[shape]
        assert got == _builder_bytes(timestamp=t, event=event)
