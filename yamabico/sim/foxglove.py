"""The simulator's world as Foxglove draws it: ``foxglove.SceneUpdate``,
``foxglove.FrameTransform`` and ``foxglove.PoseInFrame``, beside the ``/sim/*`` channels.

Frames: ``world`` (the map, metres, z up) and ``base_link`` (the robot: x along its
heading, y to its left). ``/foxglove/tf`` moves ``base_link`` in ``world`` at every pose
sample; the robot's body and its sonar beams are drawn once in ``base_link`` with
``frame_locked``, so they follow the robot between samples without being redrawn.

==================== ============================================================
``/foxglove/scene``  walls (a line list), the exit (a flat disc), the robot's body (a
                     cylinder and a heading arrow) at t = 0; each transducer's latest
                     beam (a triangle: the cone to the echo, or to the end of the
                     listening window, faint, when none came back); the moving
                     obstacles at the pose rate
``/foxglove/tf``     ``world`` → ``base_link`` at every ``/sim/pose`` sample
``/foxglove/pose``   the same pose as a ``foxglove.PoseInFrame`` in ``world``
==================== ============================================================

Colours are the replay's (``yamabico.replay.world``), so both viewers look alike.
"""

from __future__ import annotations

import math
from typing import Any, Final

import msgspec

from yamabico.sim.channels import OBSTACLES, POSE, SONAR, WORLD
from yamabico.sim.sonar import SPEED_OF_SOUND_MPS, TRANSDUCERS
from yamabico.trace import foxglove as fx
from yamabico.trace.writer import McapWriter

WORLD_FRAME: Final = "world"
ROBOT_FRAME: Final = "base_link"
#: foxglove.LineType
LINE_LIST: Final = 2
WALL_HEIGHT_M: Final = 0.0  # walls are drawn on the floor plane, like the replay's map
WALL_THICKNESS_M: Final = 0.03
ROBOT_HEIGHT_M: Final = 0.25

# RGBA in 0..1: the replay's colours (yamabico.replay.world).
WALL: Final = (200 / 255, 200 / 255, 200 / 255, 1.0)
EXIT: Final = (63 / 255, 185 / 255, 80 / 255, 0.5)
ROBOT: Final = (88 / 255, 166 / 255, 255 / 255, 0.9)
HEADING: Final = (1.0, 1.0, 1.0, 1.0)
OBSTACLE: Final = (219 / 255, 109 / 255, 40 / 255, 0.9)
SENSOR_COLORS: Final = (
    (255, 123, 114),
    (121, 192, 255),
    (210, 168, 255),
    (126, 231, 135),
    (255, 166, 87),
    (242, 204, 96),
)
BEAM_ALPHA: Final = 0.45
NO_ECHO_ALPHA: Final = 0.12

_ANGLES: Final = {t.name: t.angle for t in TRANSDUCERS}
_IDENTITY: Final = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def _rgba(c: tuple[float, float, float, float]) -> dict[str, float]:
    return {"r": c[0], "g": c[1], "b": c[2], "a": c[3]}


def _point(x: float, y: float, z: float = 0.0) -> dict[str, float]:
    return {"x": x, "y": y, "z": z}


def _yaw(theta: float) -> dict[str, float]:
    """The quaternion of a rotation by ``theta`` [rad] about z."""
    return {"x": 0.0, "y": 0.0, "z": math.sin(theta / 2), "w": math.cos(theta / 2)}


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, theta: float = 0.0) -> dict[str, Any]:
    return {"position": _point(x, y, z), "orientation": _yaw(theta) if theta else _IDENTITY}


def entity(
    stamp: dict[str, int], frame: str, ident: str, *, frame_locked: bool = False, **shapes: Any
) -> dict[str, Any]:
    """A ``foxglove.SceneEntity`` with every primitive list the schema requires."""
    out: dict[str, Any] = {
        "timestamp": stamp,
        "frame_id": frame,
        "id": ident,
        "lifetime": {"sec": 0, "nsec": 0},  # until replaced by the same id
        "frame_locked": frame_locked,
        "metadata": [],
    }
    for kind in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts"):
        out[kind] = shapes.pop(kind, [])
    out["models"] = []
    if shapes:
        raise TypeError(f"unknown primitives: {sorted(shapes)}")
    return out


class FoxgloveScene:
    """The simulator's observer for Foxglove: each sample also as scene, transform, pose."""

    def __init__(self, writer: McapWriter, start_time_ns: int) -> None:
        self._writer = writer
        self._start_ns = start_time_ns
        self._encode = msgspec.json.Encoder().encode
        self._radius = 0.2
        self._obstacle_radii: list[float] = []
        self._sensors: dict[str, int] = {}  # transducer -> colour index
        for topic in (fx.SCENE_TOPIC, fx.TF_TOPIC, fx.POSE_TOPIC):
            fx.register(writer, topic)

    def sample(self, topic: str, t_us: int, obj: msgspec.Struct) -> None:
        """Translate one ``/sim/*`` sample."""
        stamp = fx.stamp(t_us, self._start_ns)
        if topic == POSE:
            x, y, theta = obj.x, obj.y, obj.theta  # type: ignore[attr-defined]
            tf = {
                "timestamp": stamp,
                "parent_frame_id": WORLD_FRAME,
                "child_frame_id": ROBOT_FRAME,
                "translation": _point(x, y),
                "rotation": _yaw(theta),
            }
            self._write(fx.TF_TOPIC, t_us, tf)
            pose = {"timestamp": stamp, "frame_id": WORLD_FRAME, "pose": _pose(x, y, 0.0, theta)}
            self._write(fx.POSE_TOPIC, t_us, pose)
        elif topic == SONAR:
            self._scene(t_us, [self._beam(stamp, obj)])
        elif topic == WORLD:
            self._scene(t_us, self._world(stamp, obj))
        elif topic == OBSTACLES:
            self._scene(t_us, [self._obstacles(stamp, obj.centres)])  # type: ignore[attr-defined]

    def _write(self, topic: str, t_us: int, message: dict[str, Any]) -> None:
        self._writer.write_channel(topic, t_us, self._encode(message))

    def _scene(self, t_us: int, entities: list[dict[str, Any]]) -> None:
        self._write(fx.SCENE_TOPIC, t_us, {"deletions": [], "entities": entities})

    def _world(self, stamp: dict[str, int], info: Any) -> list[dict[str, Any]]:
        self._radius = float(info.robot_radius)
        self._obstacle_radii = [float(o["radius"]) for o in info.obstacles]
        for name in info.transducers:
            self._sensors.setdefault(name, len(self._sensors))
        z = WALL_HEIGHT_M
        points = [_point(x, y, z) for x1, y1, x2, y2 in info.walls for x, y in ((x1, y1), (x2, y2))]
        walls = {
            "type": LINE_LIST,
            "pose": _pose(),
            "thickness": WALL_THICKNESS_M,
            "scale_invariant": False,
            "points": points,
            "color": _rgba(WALL),
            "colors": [],
            "indices": [],
        }
        out = [entity(stamp, WORLD_FRAME, "walls", lines=[walls])]
        if info.exit is not None:
            x, y, r = info.exit
            disc = {
                "pose": _pose(x, y, 0.005),
                "size": _point(2 * r, 2 * r, 0.01),
                "bottom_scale": 1.0,
                "top_scale": 1.0,
                "color": _rgba(EXIT),
            }
            out.append(entity(stamp, WORLD_FRAME, "exit", cylinders=[disc]))
        r = self._radius
        body = {
            "pose": _pose(0.0, 0.0, ROBOT_HEIGHT_M / 2),
            "size": _point(2 * r, 2 * r, ROBOT_HEIGHT_M),
            "bottom_scale": 1.0,
            "top_scale": 1.0,
            "color": _rgba(ROBOT),
        }
        heading = {
            "pose": _pose(0.0, 0.0, ROBOT_HEIGHT_M + 0.01),
            "shaft_length": 0.7 * r,
            "shaft_diameter": 0.15 * r,
            "head_length": 0.3 * r,
            "head_diameter": 0.35 * r,
            "color": _rgba(HEADING),
        }
        out.append(
            entity(
                stamp,
                ROBOT_FRAME,
                "robot",
                frame_locked=True,
                cylinders=[body],
                arrows=[heading],
            )
        )
        return out

    def _beam(self, stamp: dict[str, int], s: Any) -> dict[str, Any]:
        """The transducer's cone in ``base_link``: it sits on the rim at its own angle."""
        sensor = str(s.sensor)
        angle = _ANGLES.get(sensor)
        if angle is None:  # not one of this simulator's transducers: drawn straight ahead
            angle = 0.0
        # The listening window's length in metres when no echo came back.
        heard = s.range is not None
        reach = float(s.range) if heard else (s.t_echo - s.t) * SPEED_OF_SOUND_MPS / 2e6
        r = self._radius
        ox, oy = r * math.cos(angle), r * math.sin(angle)
        corners = [
            _point(ox + reach * math.cos(a), oy + reach * math.sin(a), 0.02)
            for a in (angle - s.half_width, angle + s.half_width)
        ]
        index = self._sensors.setdefault(sensor, len(self._sensors))
        red, green, blue = SENSOR_COLORS[index % len(SENSOR_COLORS)]
        color = (red / 255, green / 255, blue / 255, BEAM_ALPHA if heard else NO_ECHO_ALPHA)
        cone = {
            "pose": _pose(),
            "points": [_point(ox, oy, 0.02), *corners],
            "color": _rgba(color),
            "colors": [],
            "indices": [],
        }
        return entity(stamp, ROBOT_FRAME, f"sonar/{sensor}", frame_locked=True, triangles=[cone])

    def _obstacles(self, stamp: dict[str, int], centres: list[list[float]]) -> dict[str, Any]:
        # An obstacle /sim/world did not describe gets the robot's default size.
        radii = self._obstacle_radii + [0.2] * (len(centres) - len(self._obstacle_radii))
        discs = [
            {
                "pose": _pose(x, y, ROBOT_HEIGHT_M / 2),
                "size": _point(2 * rad, 2 * rad, ROBOT_HEIGHT_M),
                "bottom_scale": 1.0,
                "top_scale": 1.0,
                "color": _rgba(OBSTACLE),
            }
            for (x, y), rad in zip(centres, radii, strict=False)
        ]
        return entity(stamp, WORLD_FRAME, "obstacles", cylinders=discs)
