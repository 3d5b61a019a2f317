"""The recorder's Foxglove channels: Foxglove's schemas exactly, every message valid, times
on the scenario's start time, the robot and its beams frame-locked, and --no-foxglove."""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from mcap.reader import make_reader

from yamabico.sim import builtins
from yamabico.sim.recording import record
from yamabico.sim.sonar import TRANSDUCERS
from yamabico.sim.starttime import DEFAULT_START_TIME_NS
from yamabico.trace import foxglove as fx
from yamabico.trace.events import OK, Fault, MsgReceive, MsgSend, Proc, RunEnd, Svc
from yamabico.trace.reader import open_log
from yamabico.verify.api import verify_log

US = 1_000_000
SIM = ("/sim/world", "/sim/pose", "/sim/sonar", "/sim/motion", "/sim/obstacles")


@pytest.fixture(scope="module")
def crossing(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Three seconds of the crossing (it has moving obstacles)."""
    path = tmp_path_factory.mktemp("fx") / "crossing.mcap"
    record(builtins.load("crossing"), 0, path, duration_us=3 * US)
    return path


def _messages(path: Path) -> list[tuple[str, str, str, str, int, Any]]:
    """(topic, schema name, schema encoding, message encoding, log time, JSON) of each."""
    out = []
    with path.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            assert schema is not None
            out.append(
                (
                    channel.topic,
                    schema.name,
                    schema.encoding,
                    channel.message_encoding,
                    message.log_time,
                    json.loads(message.data),
                )
            )
    return out


def test_foxglove_channels_use_foxgloves_schemas_exactly(crossing: Path) -> None:
    with crossing.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    by_topic = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
    for topic, name in fx.TOPIC_SCHEMAS.items():
        schema = by_topic[topic]
        assert (schema.name, schema.encoding) == (name, "jsonschema")
        assert json.loads(schema.data) == fx.schema(name)
    assert {c.message_encoding for c in summary.channels.values()} == {"json"}


def test_every_foxglove_message_is_valid_and_stamped_with_its_log_time(crossing: Path) -> None:
    validators = {}
    for name in fx.TOPIC_SCHEMAS.values():
        schema = fx.schema(name)
        validators[name] = jsonschema.validators.validator_for(schema)(schema)
    seen: Counter[str] = Counter()
    for topic, name, _enc, _menc, log_time, obj in _messages(crossing):
        if not topic.startswith("/foxglove/"):
            continue
        validators[name].validate(obj)
        stamps = [obj["timestamp"]] if "timestamp" in obj else []
        stamps += [e["timestamp"] for e in obj.get("entities", [])]
        assert stamps and all(s["sec"] * 10**9 + s["nsec"] == log_time for s in stamps)
        seen[topic] += 1
    assert set(seen) == set(fx.TOPIC_SCHEMAS)


def test_one_transform_and_pose_per_pose_sample_one_scene_per_world_sonar_and_obstacles(
    crossing: Path,
) -> None:
    counts = Counter(topic for topic, *_ in _messages(crossing))
    assert counts["/foxglove/tf"] == counts["/foxglove/pose"] == counts["/sim/pose"] > 0
    assert counts["/sim/obstacles"] > 0
    assert counts["/foxglove/scene"] == 1 + counts["/sim/sonar"] + counts["/sim/obstacles"]


def test_the_transform_moves_base_link_to_the_recorded_pose(crossing: Path) -> None:
    msgs = _messages(crossing)
    poses = [o for topic, *_, o in msgs if topic == "/sim/pose"]
    tfs = [o for topic, *_, o in msgs if topic == "/foxglove/tf"]
    for pose, tf in zip(poses, tfs, strict=True):
        assert (tf["parent_frame_id"], tf["child_frame_id"]) == ("world", "base_link")
        assert (tf["translation"]["x"], tf["translation"]["y"]) == (pose["x"], pose["y"])
        q = tf["rotation"]
        assert math.isclose(2 * math.atan2(q["z"], q["w"]), pose["theta"], abs_tol=1e-12)


def test_walls_exit_and_robot_come_first_and_the_beams_ride_on_the_robot(crossing: Path) -> None:
    msgs = _messages(crossing)
    scenes = [o for topic, *_, o in msgs if topic == "/foxglove/scene"]
    (world,) = [o for topic, *_, o in msgs if topic == "/sim/world"]
    first = {e["id"]: e for e in scenes[0]["entities"]}
    assert set(first) == {"walls", "robot"} | ({"exit"} if world["exit"] else set())
    points = first["walls"]["lines"][0]["points"]
    assert len(points) == 2 * len(world["walls"])
    assert first["robot"]["frame_id"] == "base_link" and first["robot"]["frame_locked"]
    sonar = [o for topic, *_, o in msgs if topic == "/sim/sonar"]
    beams = [e for s in scenes for e in s["entities"] if e["id"].startswith("sonar/")]
    assert len(beams) == len(sonar)
    angles = {t.name: t.angle for t in TRANSDUCERS}
    r = world["robot_radius"]
    for reading, beam in zip(sonar, beams, strict=True):
        assert beam["id"] == f"sonar/{reading['sensor']}"
        assert beam["frame_id"] == "base_link" and beam["frame_locked"]
        apex, left, _right = beam["triangles"][0]["points"]
        a = angles[reading["sensor"]]
        assert math.isclose(apex["x"], r * math.cos(a), abs_tol=1e-12)
        assert math.isclose(apex["y"], r * math.sin(a), abs_tol=1e-12)
        reach = math.dist((apex["x"], apex["y"]), (left["x"], left["y"]))
        if reading["range"] is not None:
            assert math.isclose(reach, reading["range"], rel_tol=1e-9)


def test_log_lines_match_the_events_one_for_one(crossing: Path) -> None:
    with open_log(crossing) as log:
        events = list(log.events())
        lines = [o for _topic, _t, o in log.channel_messages([fx.LOG_TOPIC])]
    want = [
        e.seq
        for e in events
        if type(e) in (Proc, MsgSend, MsgReceive, Fault, RunEnd)
        or (isinstance(e, Svc) and not (e.svc == "send" and e.status == OK))
    ]
    assert [o["line"] for o in lines] == want


def test_mcap_times_start_at_the_default_start_time(crossing: Path) -> None:
    msgs = _messages(crossing)
    events = [(lt, o) for topic, *_, lt, o in msgs if topic == "/rcs/events"]
    assert all(lt == DEFAULT_START_TIME_NS + o["t"] * 1000 for lt, o in events)
    with open_log(crossing) as log:
        assert log.start_time_ns == DEFAULT_START_TIME_NS
        for _topic, t_us, obj in log.channel_messages(SIM):
            assert t_us == obj["t"]  # the reader takes the start time off again


def test_the_start_time_is_the_scenarios(tmp_path: Path) -> None:
    text = builtins.text("corridor").replace("[run]", "[run]\nstart_time = 2001-02-03T04:05:06Z")
    assert text != builtins.text("corridor")
    from yamabico.sim.scenario import load_text

    scenario = load_text(text, "t.toml")
    path = tmp_path / "c.mcap"
    record(scenario, 0, path, duration_us=US // 2)
    with path.open("rb") as f:
        reader = make_reader(f)
        first = next(iter(reader.iter_messages(topics=["/rcs/events"])))[2]
        (meta,) = [m for m in reader.iter_metadata() if m.name == "yamabico.run"]
    assert first.log_time == 981_173_106 * 10**9
    assert meta.metadata["start_time_ns"] == str(981_173_106 * 10**9)


def test_no_foxglove_leaves_them_out_and_the_trace_unchanged(
    crossing: Path, tmp_path: Path
) -> None:
    plain = tmp_path / "plain.mcap"
    record(builtins.load("crossing"), 0, plain, duration_us=3 * US, foxglove=False)
    topics = {topic for topic, *_ in _messages(plain)}
    assert not any(t.startswith("/foxglove/") for t in topics)
    keep = ("/rcs/events", *SIM)
    with_fx = [(t, lt, o) for t, _n, _e, _m, lt, o in _messages(crossing) if t in keep]
    without = [(t, lt, o) for t, _n, _e, _m, lt, o in _messages(plain) if t in keep]
    assert with_fx == without
    assert verify_log(crossing).ok and verify_log(plain).ok


def test_same_scenario_seed_and_options_same_bytes(tmp_path: Path) -> None:
    sc = builtins.load("crossing")
    paths = [tmp_path / f"{i}.mcap" for i in range(4)]
    for i, path in enumerate(paths):
        record(sc, 0, path, duration_us=US, foxglove=i < 2)
    data = [p.read_bytes() for p in paths]
    assert data[0] == data[1] and data[2] == data[3] and data[0] != data[2]


def test_a_kernel_only_scenario_gets_only_the_log_lines(tmp_path: Path) -> None:
    path = tmp_path / "relay.mcap"
    record(builtins.load("relay"), 0, path, duration_us=US // 2)
    topics = Counter(topic for topic, *_ in _messages(path))
    assert {t for t in topics if t.startswith("/foxglove/")} == {"/foxglove/log"}
    check = jsonschema.validators.validator_for(fx.schema(fx.LOG))(fx.schema(fx.LOG))
    for topic, *_, obj in _messages(path):
        if topic == "/foxglove/log":
            check.validate(obj)
