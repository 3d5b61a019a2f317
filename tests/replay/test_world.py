"""The map entities from the ``/sim/*`` channels."""

from __future__ import annotations

import math
from typing import Any

import pytest

from tests.replay.helpers import kernel_events, read_rrd, replay_to
from yamabico.replay.columns import Recorder
from yamabico.replay.world import BEAM_TTL_US, NO_ECHO_RAY_M, WorldTracks

WORLD = {
    "t": 0,
    "walls": [[0, 0, 4, 0], [0, 2, 4, 2]],
    "exit": [3.5, 1.0, 0.4],
    "robot_radius": 0.25,
    "obstacles": [{"radius": 0.3, "path": [[2, 0.5], [2, 1.5]], "speed": 0.5}],
    "transducers": ["left", "front", "right"],
}


def channels() -> list[tuple[str, int, Any]]:
    sonar = {"sensor": "front", "x": 1.0, "y": 1.0, "direction": 0.0, "half_width": 0.1}
    return [
        ("/sim/world", 0, WORLD),
        ("/sim/pose", 0, {"t": 0, "x": 1.0, "y": 1.0, "theta": 0.0, "cause": "tick"}),
        ("/sim/sonar", 1_000, {**sonar, "t": 1_000, "range": 2.5, "t_echo": 1_500}),
        (
            "/sim/sonar",
            1_200,
            {
                **sonar,
                "t": 1_200,
                "sensor": "left",
                "range": None,
                "direction": math.pi / 2,
                "t_echo": 1_700,
            },
        ),
        ("/sim/pose", 2_000, {"t": 2_000, "x": 1.5, "y": 1.0, "theta": math.pi / 2}),
        ("/sim/pose", 2_500, {"t": 2_500, "y": 1.0}),  # malformed: skipped
        ("/sim/obstacles", 2_000, {"t": 2_000, "centres": [[2.0, 0.6]]}),
        (
            "/sim/motion",
            3_000,
            {
                "t": 3_000,
                "command": "contact",
                "v": 0.0,
                "omega": 0.0,
                "duration_us": None,
                "x": 1.5,
                "y": 1.0,
                "theta": 0.0,
            },
        ),
    ]


@pytest.fixture(scope="module")
def rrd(tmp_path_factory: pytest.TempPathFactory) -> Any:
    path = tmp_path_factory.mktemp("world") / "world.rrd"
    replay_to(path, kernel_events(until_us=5_000), channels(), check=False)
    return read_rrd(path)


def test_walls_and_exit_are_static(rrd: Any) -> None:
    assert rrd.static["/world/walls"]["LineStrips2D:strips"] == [
        [[0.0, 0.0], [4.0, 0.0]],
        [[0.0, 2.0], [4.0, 2.0]],
    ]
    assert rrd.static["/world/exit"]["Ellipses2D:half_sizes"][0] == pytest.approx([0.4, 0.4])
    assert rrd.static["/world/robot"]["Points2D:radii"] == [0.25]
    assert rrd.static["/world/obstacles/0"]["Points2D:radii"] == [pytest.approx(0.3)]


def test_the_robot_is_a_disc_with_its_heading_at_every_pose(rrd: Any) -> None:
    rows = rrd.entity("/world/robot")
    assert [r["Points2D:positions"] for r in rows] == [[[1.0, 1.0]], [[1.5, 1.0]]]
    assert rows[0]["Arrows2D:vectors"] == [[0.25, 0.0]]
    assert rows[1]["Arrows2D:vectors"][0] == pytest.approx([0.0, 0.25], abs=1e-6)


def test_the_trail_is_one_segment_per_pose_after_the_first(rrd: Any) -> None:
    rows = rrd.entity("/world/trail")
    assert [r["LineStrips2D:strips"] for r in rows] == [[[[1.0, 1.0], [1.5, 1.0]]]]


def test_sonar_shows_every_transducers_last_beam_coloured_by_transducer(rrd: Any) -> None:
    rows = rrd.entity("/world/sonar")
    assert [len(r["Arrows2D:vectors"]) for r in rows] == [1, 2]
    last = rows[-1]
    assert last["Arrows2D:vectors"][0] == [2.5, 0.0]  # front: a ray to its echo
    assert last["Arrows2D:vectors"][1] == pytest.approx([0.0, NO_ECHO_RAY_M], abs=1e-5)
    front, left = last["Arrows2D:colors"]
    assert front != left  # one colour per transducer
    assert left & 0xFF < front & 0xFF  # no echo: a faint ray (lower alpha)


def test_obstacles_and_motion(rrd: Any) -> None:
    assert rrd.entity("/world/obstacles/0")[0]["Points2D:positions"] == [[2.0, pytest.approx(0.6)]]
    motion = rrd.entity("/world/motion")
    assert [(r["TextLog:text"], r["TextLog:level"]) for r in motion] == [
        (["contact v=0.0 omega=0.0"], ["WARN"])
    ]


def test_position_at_interpolates_between_poses() -> None:
    world = WorldTracks(Recorder(None, lambda: None))  # type: ignore[arg-type]
    assert world.position_at(5) is None
    world.on_message("/sim/pose", 0, 0, {"x": 0.0, "y": 0.0, "theta": 0.0})
    world.on_message("/sim/pose", 100, 0, {"x": 1.0, "y": 2.0, "theta": 0.0})
    assert world.position_at(-1) == (0.0, 0.0)
    assert world.position_at(25) == pytest.approx((0.25, 0.5))
    assert world.position_at(1_000) == (1.0, 2.0)


def test_a_transducer_that_stopped_sampling_is_no_longer_drawn() -> None:
    world = WorldTracks(Recorder(None, lambda: None))  # type: ignore[arg-type]
    beam = {"x": 1.0, "y": 1.0, "direction": 0.0, "range": 1.0}
    world.on_message("/sim/sonar", 0, 0, {**beam, "sensor": "rear"})  # the look-around
    world.on_message("/sim/sonar", 200_000, 1, {**beam, "sensor": "front"})
    world.on_message("/sim/sonar", BEAM_TTL_US + 1, 2, {**beam, "sensor": "front"})
    rows = world.sonar.flat[2::3]  # (t, seq, beams shown) per row
    assert rows == [1, 2, 1]  # both while fresh; then the rear beam is stale
    assert world._sonar_values[-5:] == [1.0, 1.0, 1.0, 0.0, world._sonar_values[-1]]
