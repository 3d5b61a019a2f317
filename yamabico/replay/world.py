"""The robot's side of the replay: the map entities, from the simulator's ``/sim/*`` channels.

======================= ==================================================================
``/world/walls``         line strips, static (from ``/sim/world``)
``/world/exit``          the exit circle, static
``/world/robot``         the disc (``Points2D`` with the robot's radius) and its heading
``/world/trail``         the path so far: one segment per pose sample, shown from the start
                         of the run up to the time cursor (the blueprint's visible range)
``/world/sonar``         each transducer's last beam, a ray from its origin to its echo,
                         coloured by transducer (a beam with no echo: a faint ray)
``/world/obstacles/<i>`` the moving obstacles' discs (``/sim/obstacles``)
``/world/motion``        each locomotion command the leg executes, as a text line
======================= ==================================================================

The channels are read as plain JSON objects (the replay imports nothing of the
simulator); a message missing a field is skipped, not fatal: a foreign or
older log still replays what it can.
"""

from __future__ import annotations

from array import array
from bisect import bisect_right
from math import cos, sin
from typing import Any, Final

import numpy as np
import pyarrow as pa  # (ships with rerun-sdk)
import rerun as rr

from yamabico.replay.columns import Recorder, Track, text_log

WORLD: Final = "/sim/world"
POSE: Final = "/sim/pose"
SONAR: Final = "/sim/sonar"
MOTION: Final = "/sim/motion"
OBSTACLES: Final = "/sim/obstacles"
TOPICS: Final = (WORLD, POSE, SONAR, MOTION, OBSTACLES)

#: A transducer's last beam is drawn until this long after it was taken [us]: several
#: sonar cycles (200 ms each), so a sampling transducer never flickers.
BEAM_TTL_US: Final = 1_000_000

#: Drawn length of a beam that heard no echo [m] (the simulated sonar's default range).
NO_ECHO_RAY_M: Final = 4.0
#: Radius of the robot when a log does not say [m].
DEFAULT_ROBOT_RADIUS_M: Final = 0.2

WALL_COLOR: Final = (200, 200, 200, 255)
EXIT_COLOR: Final = (63, 185, 80, 255)
ROBOT_COLOR: Final = (88, 166, 255, 255)
TRAIL_COLOR: Final = (88, 166, 255, 160)
OBSTACLE_COLOR: Final = (219, 109, 40, 255)
#: One colour per transducer, in the order the world lists them (or first heard).
SENSOR_COLORS: Final = (
    (255, 123, 114),
    (121, 192, 255),
    (210, 168, 255),
    (126, 231, 135),
    (255, 166, 87),
    (242, 204, 96),
)


def _robot_columns(values: list[list[Any]]) -> list[Any]:
    xy = np.column_stack([values[0], values[1]]).astype(np.float32)
    vec = np.column_stack([values[2], values[3]]).astype(np.float32)
    return [*rr.Points2D.columns(positions=xy), *rr.Arrows2D.columns(origins=xy, vectors=vec)]


def _trail_columns(values: list[list[Any]]) -> list[Any]:
    # One strip of two points per row, built as Arrow arrays at once: the generic
    # ``LineStrips2D.columns`` converts strip by strip, ten times slower.
    n = len(values[0])
    flat = pa.array(np.column_stack(values).astype(np.float32).ravel())
    points = pa.FixedSizeListArray.from_arrays(flat, 2)
    strips = pa.ListArray.from_arrays(pa.array(np.arange(0, 2 * n + 1, 2, dtype=np.int32)), points)
    batch = rr.components.LineStrip2DBatch(
        strips.cast(rr.components.LineStrip2DBatch._ARROW_DATATYPE)
    )
    return [rr.ComponentColumn(rr.LineStrips2D.descriptor_strips(), batch)]


def _sonar_columns(counts: list[int], values: list[float]) -> list[Any]:
    """Columns of the sonar: per row, ``counts[i]`` beams of ``(ox, oy, vx, vy, rgba)``."""
    beams = np.asarray(values, dtype=np.float64).reshape(-1, 5)
    return list(
        rr.Arrows2D.columns(
            origins=beams[:, 0:2].astype(np.float32),
            vectors=beams[:, 2:4].astype(np.float32),
            colors=beams[:, 4].astype(np.uint32),
        ).partition(counts)
    )


def _obstacle_columns(values: list[list[Any]]) -> list[Any]:
    xy = np.column_stack([values[0], values[1]]).astype(np.float32)
    return list(rr.Points2D.columns(positions=xy))


class WorldTracks:
    """Builds the map entities from the ``/sim/*`` messages, in time order."""

    def __init__(self, recorder: Recorder) -> None:
        self._recorder = recorder
        self.robot_radius = DEFAULT_ROBOT_RADIUS_M
        self.robot = Track(recorder, "/world/robot", _robot_columns, 6)
        self.trail = Track(recorder, "/world/trail", _trail_columns, 6)
        # A sonar row holds how many beams it shows; their values wait in _sonar_values.
        self.sonar = Track(recorder, "/world/sonar", self._sonar_batch, 3)
        self.motion = Track(recorder, "/world/motion", text_log, 4)
        self._obstacles: list[Track] = []
        self._sensors: dict[str, int] = {}  # transducer -> colour index
        self._rgb: dict[str, int] = {}  # transducer -> its colour as RGBA, alpha 0
        self._robot_add = self.robot.flat.extend
        self._trail_add = self.trail.flat.extend
        self._sonar_add = self.sonar.flat.extend
        self._beams: dict[str, int] = {}  # transducer -> its place in _last_beams
        self._last_beams: list[float] = []  # every transducer's last beam, 5 values each
        self._beam_t: list[int] = []  # when each transducer's last beam was taken [us]
        self._sonar_values: list[float] = []  # the beams of the sonar rows not sent yet
        self._last_xy: tuple[float, float] | None = None
        # The pose history, kept to pin violations to where the robot was: compact arrays.
        self.pose_t = array("q")
        self.pose_x = array("d")
        self.pose_y = array("d")
        self.world_seen = False

    def on_message(self, topic: str, t_us: int, seq: int, obj: Any) -> None:
        """Take one message of a ``/sim/*`` channel (``seq``: the last kernel event)."""
        if not isinstance(obj, dict):
            return
        try:
            if topic == SONAR:
                self._sonar(t_us, seq, obj)
            elif topic == POSE:
                self._pose(t_us, seq, obj)
            elif topic == OBSTACLES:
                self._obstacle_sample(t_us, seq, obj)
            elif topic == MOTION:
                self._motion(t_us, seq, obj)
            elif topic == WORLD and not self.world_seen:
                self._world(obj)
        except (KeyError, TypeError, ValueError, IndexError):
            return  # a malformed sample is skipped: the kernel trace is what must replay

    def position_at(self, t_us: int) -> tuple[float, float] | None:
        """Where the robot was at ``t_us`` (linear between pose samples); None without poses."""
        ts = self.pose_t
        if not ts:
            return None
        i = bisect_right(ts, t_us)
        if i == 0:
            return self.pose_x[0], self.pose_y[0]
        if i == len(ts):
            return self.pose_x[-1], self.pose_y[-1]
        t0, t1 = ts[i - 1], ts[i]
        f = (t_us - t0) / (t1 - t0) if t1 > t0 else 0.0
        x0, y0 = self.pose_x[i - 1], self.pose_y[i - 1]
        return x0 + f * (self.pose_x[i] - x0), y0 + f * (self.pose_y[i] - y0)

    # -- channels ------------------------------------------------------------------

    def _world(self, obj: dict[str, Any]) -> None:
        self.world_seen = True
        walls = np.asarray(obj.get("walls") or [], dtype=np.float32).reshape(-1, 2, 2)
        rec = self._recorder
        rec.log_static(
            "/world/walls",
            rr.LineStrips2D(list(walls), colors=[WALL_COLOR], radii=[0.02]),
        )
        exit_ = obj.get("exit")
        if exit_:
            x, y, r = (float(v) for v in exit_[:3])
            rec.log_static(
                "/world/exit",
                rr.Ellipses2D(centers=[(x, y)], half_sizes=[(r, r)], colors=[EXIT_COLOR]),
                rr.Points2D([(x, y)], radii=[0.01], colors=[EXIT_COLOR], labels=["exit"]),
            )
        radius = obj.get("robot_radius")
        if isinstance(radius, int | float) and radius > 0:
            self.robot_radius = float(radius)
        rec.log_static(
            "/world/robot",
            rr.Points2D.from_fields(radii=[self.robot_radius], colors=[ROBOT_COLOR]),
            rr.Arrows2D.from_fields(colors=[(255, 255, 255, 255)], radii=[0.015]),
        )
        rec.log_static("/world/trail", rr.LineStrips2D.from_fields(colors=[TRAIL_COLOR]))
        for name in obj.get("transducers") or []:
            self._sensor_color(str(name))
        for i, ob in enumerate(obj.get("obstacles") or []):
            track = self._obstacle(i)
            size = ob.get("radius") if isinstance(ob, dict) else None
            if isinstance(size, int | float):
                rec.log_static(
                    track.entity,
                    rr.Points2D.from_fields(radii=[float(size)], colors=[OBSTACLE_COLOR]),
                )

    def _pose(self, t_us: int, seq: int, obj: dict[str, Any]) -> None:
        x, y, theta = float(obj["x"]), float(obj["y"]), float(obj["theta"])
        r = self.robot_radius
        self._robot_add((t_us, seq, x, y, r * cos(theta), r * sin(theta)))
        last = self._last_xy
        if last is not None:
            self._trail_add((t_us, seq, last[0], last[1], x, y))
        self._last_xy = (x, y)
        self.pose_t.append(t_us)
        self.pose_x.append(x)
        self.pose_y.append(y)

    def _sonar(self, t_us: int, seq: int, obj: dict[str, Any]) -> None:
        sensor = str(obj["sensor"])
        x, y, direction = float(obj["x"]), float(obj["y"]), float(obj["direction"])
        rng = obj.get("range")
        rgb = self._rgb.get(sensor)
        if rgb is None:
            r, g, b = SENSOR_COLORS[self._sensor_color(sensor) % len(SENSOR_COLORS)]
            rgb = self._rgb[sensor] = (r << 24) | (g << 16) | (b << 8)
        if isinstance(rng, int | float):
            length, alpha = float(rng), 255
        else:
            length, alpha = NO_ECHO_RAY_M, 60
        beam = (x, y, length * cos(direction), length * sin(direction), rgb | alpha)
        beams, last, taken = self._beams, self._last_beams, self._beam_t
        at = beams.get(sensor)
        if at is None:
            beams[sensor] = len(beams)
            last.extend(beam)
            taken.append(t_us)
        else:
            last[5 * at : 5 * at + 5] = beam
            taken[at] = t_us
        # Every transducer's last beam, so that all of them show at any moment; but not
        # one that has stopped sampling (the rear one after the look-around): a stale ray
        # would point from where the robot no longer is.
        oldest = t_us - BEAM_TTL_US
        if min(taken) >= oldest:
            self._sonar_values.extend(last)
            self._sonar_add((t_us, seq, len(beams)))
            return
        fresh = [i for i, t in enumerate(taken) if t >= oldest]
        for i in fresh:
            self._sonar_values.extend(last[5 * i : 5 * i + 5])
        self._sonar_add((t_us, seq, len(fresh)))

    def _sonar_batch(self, values: list[list[Any]]) -> list[Any]:
        columns = _sonar_columns(values[0], self._sonar_values)
        self._sonar_values.clear()
        return columns

    def _obstacle_sample(self, t_us: int, seq: int, obj: dict[str, Any]) -> None:
        for i, centre in enumerate(obj["centres"]):
            self._obstacle(i).add((t_us, seq, float(centre[0]), float(centre[1])))

    def _motion(self, t_us: int, seq: int, obj: dict[str, Any]) -> None:
        parts = [str(obj.get("command", "?"))]
        parts += [f"{k}={obj[k]}" for k in ("v", "omega", "duration_us") if obj.get(k) is not None]
        level = "WARN" if obj.get("command") == "contact" else "INFO"
        self.motion.add((t_us, seq, " ".join(parts), level))

    def _sensor_color(self, sensor: str) -> int:
        index = self._sensors.get(sensor)
        if index is None:
            index = self._sensors[sensor] = len(self._sensors)
        return index

    def _obstacle(self, i: int) -> Track:
        while len(self._obstacles) <= i:
            entity = f"/world/obstacles/{len(self._obstacles)}"
            self._obstacles.append(Track(self._recorder, entity, _obstacle_columns, 4))
        return self._obstacles[i]
