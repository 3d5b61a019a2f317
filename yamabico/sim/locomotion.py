"""Analytic locomotion: straight segments and circular arcs at a set speed.

The Yamabico locomotion system accepts motion commands such as "go straight",
"stop" and "turn by an angle along a curve". Each command is a :class:`Motion`
of constant linear speed ``v`` and turn rate ``omega``, so the pose at any time
is exact (closed form), never integrated with a step error. Speeds change
instantly (the 1983 robot walked slowly enough for that to be a fair model).

The robot is a disc of radius :data:`ROBOT_RADIUS_M`; it never passes through a
wall: :func:`contact_time_us` finds where a motion would first touch one, and the
leg device stops it there and reports an abnormal stop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from yamabico.sim.geometry import Path, Segment, first_contact, wrap_angle

ROBOT_RADIUS_M = 0.20  # [m] Yamabico 9 as a disc: about 40 cm across
WALK_SPEED_MPS = 0.30  # [m/s] the standard walking speed
SPIN_RATE_RPS = math.radians(90.0)  # [rad/s] turning on the spot
US = 1_000_000  # microseconds per second


@dataclass(frozen=True, slots=True)
class Pose:
    """Where the robot's centre is and where it heads: x, y [m], theta [rad]."""

    x: float
    y: float
    theta: float


@dataclass(frozen=True, slots=True)
class Motion:
    """One locomotion command as executed: speed, turn rate and duration.

    ``duration_us`` is None for an endless straight walk ("go straight" until
    another command comes). ``kind`` names the command for the motion channel.
    """

    kind: str  # "straight", "turn", "halt"
    v: float  # [m/s]
    omega: float  # [rad/s], positive = counter-clockwise (left)
    duration_us: int | None


HALT = Motion("halt", 0.0, 0.0, None)


def pose_at(pose: Pose, motion: Motion, dt_us: int) -> Pose:
    """The pose ``dt_us`` after starting ``motion`` at ``pose`` (clamped to its end)."""
    if motion.duration_us is not None:
        dt_us = min(dt_us, motion.duration_us)
    dt = max(dt_us, 0) / US
    v, w = motion.v, motion.omega
    if w == 0.0:
        return Pose(
            pose.x + v * dt * math.cos(pose.theta),
            pose.y + v * dt * math.sin(pose.theta),
            pose.theta,
        )
    th1 = pose.theta + w * dt
    if v == 0.0:
        return Pose(pose.x, pose.y, wrap_angle(th1))
    k = v / w
    return Pose(
        pose.x + k * (math.sin(th1) - math.sin(pose.theta)),
        pose.y - k * (math.cos(th1) - math.cos(pose.theta)),
        wrap_angle(th1),
    )


def straight(v_mps: float, length_m: float | None) -> Motion:
    """Go straight at ``v_mps``: for ``length_m`` metres, or endlessly when None."""
    if length_m is None or v_mps <= 0.0:
        return Motion("straight", max(v_mps, 0.0), 0.0, None if length_m is None else 0)
    return Motion("straight", v_mps, 0.0, max(1, round(length_m / v_mps * US)))


def turn(
    angle_rad: float, radius_m: float, v_mps: float, spin_rps: float = SPIN_RATE_RPS
) -> Motion:
    """Change the heading by ``angle_rad`` along an arc of ``radius_m`` (0: on the spot).

    The duration is rounded to whole microseconds and the turn rate adjusted so
    that the heading changes by exactly ``angle_rad``.
    """
    if angle_rad == 0.0:
        return Motion("turn", 0.0, 0.0, 0)
    if radius_m <= 0.0 or v_mps <= 0.0:
        duration = max(1, round(abs(angle_rad) / spin_rps * US))
        return Motion("turn", 0.0, angle_rad / (duration / US), duration)
    duration = max(1, round(abs(angle_rad) * radius_m / v_mps * US))
    omega = angle_rad / (duration / US)
    return Motion("turn", abs(omega) * radius_m, omega, duration)


def path_of(pose: Pose, motion: Motion) -> Path | None:
    """The centre's path during ``motion`` from ``pose``; None when it does not move."""
    if motion.v == 0.0:
        return None
    length = math.inf if motion.duration_us is None else motion.v * motion.duration_us / US
    if motion.omega == 0.0:
        return Path(pose.x, pose.y, pose.theta, length)
    return Path(
        pose.x,
        pose.y,
        pose.theta,
        length,
        radius=motion.v / abs(motion.omega),
        sigma=1 if motion.omega > 0 else -1,
    )


def contact_time_us(
    pose: Pose, motion: Motion, walls: Sequence[Segment], radius_m: float = ROBOT_RADIUS_M
) -> int | None:
    """When (after the start, whole us, rounded down) the disc would touch a wall."""
    path = path_of(pose, motion)
    if path is None:
        return None
    s = first_contact(path, radius_m, walls)
    if s is None:
        return None
    return math.floor(s / motion.v * US)
