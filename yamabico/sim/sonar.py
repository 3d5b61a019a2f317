"""The ultrasonic range finder: transducers with a beam, a range, noise and echo time.

Each transducer sits on the rim of the robot's disc and looks outward at a fixed
angle from the heading. It hears the first echo from anything inside its cone
(the beam's half-width) up to the maximum range; the range it reports carries
Gaussian noise drawn from the run's own ``random.Random``; the echo comes back
after the sound's round trip. Telling stationary from moving obstacles by
successive readings is the sonar *PU*'s job (``yamabico.programs.sonar``).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from yamabico.sim.geometry import beam_range
from yamabico.sim.locomotion import ROBOT_RADIUS_M, US, Pose
from yamabico.sim.world import World

SPEED_OF_SOUND_MPS = 343.0  # [m/s] in air at 20 C


@dataclass(frozen=True, slots=True)
class Transducer:
    """One transducer: its name, its bit in a mask and its angle from the heading."""

    name: str
    bit: int
    angle: float  # [rad], counter-clockwise from the heading


#: The standard set: left, front, right and rear, in mask-bit order.
TRANSDUCERS: tuple[Transducer, ...] = (
    Transducer("left", 0, math.pi / 2),
    Transducer("front", 1, 0.0),
    Transducer("right", 2, -math.pi / 2),
    Transducer("rear", 3, math.pi),
)


@dataclass(frozen=True, slots=True)
class SonarModel:
    """The range finder's physics; defaults are the standard Yamabico 9 set-up."""

    half_width: float = math.radians(10.0)  # [rad] half of the beam's cone
    max_range: float = 4.0  # [m] farther echoes are too weak to hear
    noise_sd: float = 0.003  # [m] standard deviation of a reading
    mount_radius: float = ROBOT_RADIUS_M  # [m] transducers sit on the rim

    def listen_us(self) -> int:
        """The listening window: the round trip at maximum range [us]."""
        return round_trip_us(self.max_range)


@dataclass(frozen=True, slots=True)
class Reading:
    """One transducer's reading: where the beam started and what came back."""

    sensor: str
    x: float  # the beam's origin [m]
    y: float
    direction: float  # [rad]
    range: float | None  # [m] None when no echo
    echo_us: int  # the sound's round trip (the listening window when no echo)


def round_trip_us(range_m: float) -> int:
    """Time for sound to go out ``range_m`` and come back [us]."""
    return math.ceil(2.0 * range_m / SPEED_OF_SOUND_MPS * US)


def measure(
    world: World,
    pose: Pose,
    t_us: int,
    transducer: Transducer,
    model: SonarModel,
    rng: random.Random,
) -> Reading:
    """What ``transducer`` hears at ``t_us`` with the robot at ``pose``."""
    direction = pose.theta + transducer.angle
    ox = pose.x + model.mount_radius * math.cos(direction)
    oy = pose.y + model.mount_radius * math.sin(direction)
    true = beam_range(
        ox, oy, direction, model.half_width, world.walls, world.discs(t_us), model.max_range
    )
    if true is None:
        return Reading(transducer.name, ox, oy, direction, None, model.listen_us())
    noisy = max(0.0, true + rng.gauss(0.0, model.noise_sd)) if model.noise_sd > 0 else true
    if noisy > model.max_range:
        return Reading(transducer.name, ox, oy, direction, None, model.listen_us())
    return Reading(transducer.name, ox, oy, direction, noisy, round_trip_us(noisy))
