"""The simulator's channels, recorded beside the kernel events on the same clock.

Each channel carries JSON objects with a JSON Schema generated from the Struct:

============== ====================================================================
``/sim/world``  once at t = 0: ``walls``, ``exit``, ``robot_radius`` (and obstacles)
``/sim/pose``   ``t``, ``x``, ``y``, ``theta`` [rad]: at a fixed rate and at every motion change
``/sim/sonar``  ``t``, ``sensor``, ``range`` [m] or null, the beam's origin and direction
``/sim/motion`` each locomotion command the leg executes
``/sim/obstacles`` the moving obstacles' centres, at the pose rate (only if there are any)
============== ====================================================================
"""

from __future__ import annotations

from typing import Any, Protocol

import msgspec

WORLD = "/sim/world"
POSE = "/sim/pose"
SONAR = "/sim/sonar"
MOTION = "/sim/motion"
OBSTACLES = "/sim/obstacles"


class WorldInfo(msgspec.Struct, frozen=True, kw_only=True):
    """The world as the run starts."""

    t: int
    walls: list[list[float]]  # [x1, y1, x2, y2] in metres
    exit: list[float] | None  # [x, y, r] or null
    robot_radius: float
    obstacles: list[dict[str, Any]] = []
    transducers: list[str] = []


class PoseSample(msgspec.Struct, frozen=True, kw_only=True):
    """The robot's exact pose; ``cause`` is "tick" or "motion"."""

    t: int
    x: float
    y: float
    theta: float
    cause: str = "tick"


class SonarSample(msgspec.Struct, frozen=True, kw_only=True):
    """One transducer reading as the device produced it (``t`` = when it fired)."""

    t: int
    sensor: str
    range: float | None
    x: float  # the beam's origin [m]
    y: float
    direction: float  # [rad]
    half_width: float  # [rad]
    t_echo: int  # when the echo (or the end of the listening window) came back


class MotionSample(msgspec.Struct, frozen=True, kw_only=True):
    """A locomotion command as the leg device executes it, or how it ended."""

    t: int
    command: str  # "straight", "turn", "halt", "done", "contact"
    v: float  # [m/s]
    omega: float  # [rad/s]
    duration_us: int | None
    x: float
    y: float
    theta: float


class ObstacleSample(msgspec.Struct, frozen=True, kw_only=True):
    """The centres of the moving obstacles."""

    t: int
    centres: list[list[float]]


SCHEMAS: dict[str, type[msgspec.Struct]] = {
    WORLD: WorldInfo,
    POSE: PoseSample,
    SONAR: SonarSample,
    MOTION: MotionSample,
    OBSTACLES: ObstacleSample,
}


def schema(topic: str) -> dict[str, Any]:
    """The JSON Schema of one message of ``topic``."""
    out: dict[str, Any] = msgspec.json.schema(SCHEMAS[topic])
    out["title"] = f"yamabico {topic}"
    return out


class Observer(Protocol):
    """Receives the simulator's samples, in time order."""

    def sample(self, topic: str, t_us: int, obj: msgspec.Struct) -> None:
        """Take one sample of ``topic`` at ``t_us``."""


class ListObserver:
    """Keep every sample in memory (tests)."""

    def __init__(self) -> None:
        self.samples: list[tuple[str, int, msgspec.Struct]] = []

    def sample(self, topic: str, t_us: int, obj: msgspec.Struct) -> None:
        """Append the sample."""
        self.samples.append((topic, t_us, obj))

    def of(self, topic: str) -> list[Any]:
        """The samples of one topic."""
        return [obj for top, _, obj in self.samples if top == topic]
