"""The robot's hardware as devices of the kernel's ``sonar`` and ``leg`` PUs.

Processes reach the world only through the ``Io`` SVC on these devices (whose
exchanges the trace records) and the interrupts the devices post back as RCS
messages, so every interaction with the world is in the trace. The device
registers are documented in :mod:`yamabico.programs.protocol`.

The leg device knows the exact pose (:class:`Body`): each command starts a new
analytic motion; the device schedules its end, the first contact with a wall
or an obstacle (the robot stops there and the leg gets a contact interrupt)
and the moment the centre enters the exit circle (the run ends, reason "exit").
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

from yamabico.kernel import Choice, DeviceCall, IoResult, Machine
from yamabico.kernel.choice import DELAY, FAULT, choose, span_values
from yamabico.programs import protocol as p
from yamabico.sim.channels import (
    MOTION,
    OBSTACLES,
    POSE,
    SONAR,
    MotionSample,
    Observer,
    ObstacleSample,
    PoseSample,
    SonarSample,
)
from yamabico.sim.faults import SonarFaults
from yamabico.sim.geometry import first_entry, wrap_angle
from yamabico.sim.locomotion import (
    HALT,
    ROBOT_RADIUS_M,
    US,
    Motion,
    Pose,
    contact_time_us,
    path_of,
    pose_at,
    straight,
    turn,
)
from yamabico.sim.sonar import TRANSDUCERS, Reading, SonarModel, measure, round_trip_us
from yamabico.sim.world import World

OBSTACLE_STEP_US = 5_000  # [us] sampling of the distance to moving obstacles
OBSTACLE_HORIZON_US = 5_000_000  # [us] how far ahead an endless walk is checked


class _NoObserver:
    def sample(self, topic: str, t_us: int, obj: object) -> None:
        pass


@dataclass(slots=True)
class Body:
    """The robot's exact state: the motion it executes since ``t0_us`` from ``pose0``."""

    t0_us: int
    pose0: Pose
    motion: Motion = HALT
    radius: float = ROBOT_RADIUS_M

    def pose(self, t_us: int) -> Pose:
        """The exact pose at ``t_us`` (>= ``t0_us``)."""
        return pose_at(self.pose0, self.motion, t_us - self.t0_us)


class LegDevice:
    """The locomotion system's motor controller (``Io("leg", ...)``)."""

    def __init__(
        self, machine: Machine, world: World, body: Body, observer: Observer | None = None
    ) -> None:
        self.m = machine
        self.world = world
        self.body = body
        self.obs: Observer = observer or _NoObserver()
        self.token = 0
        self.caller: tuple[str, int] | None = None

    def __call__(self, call: DeviceCall) -> IoResult:
        """Execute one motor command."""
        data = call.data
        if not data:
            return IoResult("EINVAL")
        op = data[0]
        self.caller = (call.pu, call.pid)
        if op == p.DEV_HALT:
            self._start(call.t_us, HALT)
        elif op == p.DEV_STRAIGHT and len(data) >= 7:
            v = p.get_u16(data, 1) / 1000.0
            length_mm = int.from_bytes(data[3:7], "big")
            self._start(call.t_us, straight(v, None if length_mm == 0 else length_mm / 1000.0))
        elif op == p.DEV_TURN and len(data) >= 7:
            angle = math.radians(p.get_s16(data, 1) / 10.0)
            radius = p.get_u16(data, 3) / 1000.0
            v = p.get_u16(data, 5) / 1000.0
            self._start(call.t_us, turn(angle, radius, v))
        else:
            return IoResult("EINVAL")
        return IoResult("ok")

    def _start(self, t_us: int, motion: Motion) -> None:
        pose = self.body.pose(t_us)
        self.body.t0_us, self.body.pose0, self.body.motion = t_us, pose, motion
        self.token += 1
        self._record(t_us, motion.kind, motion)
        if motion is HALT:
            return
        token = self.token
        end = None if motion.duration_us is None else t_us + motion.duration_us
        hit = contact_time_us(pose, motion, self.world.walls, self.body.radius)
        contact = None if hit is None else t_us + hit
        if self.world.obstacles:
            horizon = t_us + OBSTACLE_HORIZON_US if end is None else end
            limit = min(x for x in (horizon, contact) if x is not None)
            near = self._obstacle_contact(t_us, limit)
            if near is not None:
                contact = near
            elif end is None and (contact is None or contact > horizon):
                self.m.call_at(horizon, lambda: self._recheck(token))
        if contact is not None and (end is None or contact < end):
            self.m.call_at(contact, lambda: self._finish(token, "contact", p.IRQ_CONTACT))
            stop_at: int | None = contact
        else:
            if end is not None:
                self.m.call_at(end, lambda: self._finish(token, "done", p.IRQ_DONE))
            stop_at = end
        self._arm_exit(token, pose, motion, t_us, stop_at)

    def _arm_exit(
        self, token: int, pose: Pose, motion: Motion, t_us: int, stop: int | None
    ) -> None:
        target = self.world.exit
        path = path_of(pose, motion)
        if target is None or path is None:
            return
        s = first_entry(path, target)
        if s is None:
            return
        t_in = t_us + math.ceil(s / motion.v * US)
        if stop is None or t_in <= stop:
            self.m.call_at(t_in, lambda: self._exit(token))

    def _exit(self, token: int) -> None:
        if token != self.token:
            return
        t = self.m.now_us
        pose = self.body.pose(t)
        self.obs.sample(
            POSE, t, PoseSample(t=t, x=pose.x, y=pose.y, theta=pose.theta, cause="exit")
        )
        self.m.stop("exit")

    def _recheck(self, token: int) -> None:
        """An endless walk among moving obstacles: look the next horizon ahead."""
        if token != self.token:
            return
        t = self.m.now_us
        near = self._obstacle_contact(t, t + OBSTACLE_HORIZON_US)
        if near is not None:
            self.m.call_at(near, lambda: self._finish(token, "contact", p.IRQ_CONTACT))
        else:
            self.m.call_at(t + OBSTACLE_HORIZON_US, lambda: self._recheck(token))

    def _obstacle_contact(self, t_from: int, t_to: int) -> int | None:
        """First time in [t_from, t_to] the robot touches a moving obstacle (sampled)."""

        def touching(t: int) -> bool:
            pose = self.body.pose(t)
            return any(
                math.hypot(pose.x - c.x, pose.y - c.y) <= c.r + self.body.radius
                for c in self.world.discs(t)
            )

        if touching(t_from):
            return None  # already touching: it is the obstacle's doing, not this command's
        prev = t_from
        t = t_from
        while t < t_to:
            t = min(t + OBSTACLE_STEP_US, t_to)
            if touching(t):
                lo, hi = prev, t  # lo free, hi touching
                while hi - lo > 1:
                    mid = (lo + hi) // 2
                    if touching(mid):
                        hi = mid
                    else:
                        lo = mid
                return lo
            prev = t
        return None

    def _finish(self, token: int, how: str, irq: int) -> None:
        if token != self.token:
            return  # superseded by a later command
        t = self.m.now_us
        pose = self.body.pose(t)
        self.body.t0_us, self.body.pose0, self.body.motion = t, pose, HALT
        self.token += 1
        self._record(t, how, HALT)
        if self.caller is not None:
            self.m.post(self.caller, bytes([irq]))

    def _record(self, t: int, command: str, motion: Motion) -> None:
        pose = self.body.pose(t)
        self.obs.sample(
            MOTION,
            t,
            MotionSample(
                t=t,
                command=command,
                v=motion.v,
                omega=motion.omega,
                duration_us=motion.duration_us,
                x=pose.x,
                y=pose.y,
                theta=pose.theta,
            ),
        )
        self.obs.sample(
            POSE, t, PoseSample(t=t, x=pose.x, y=pose.y, theta=pose.theta, cause="motion")
        )


class SonarDevice:
    """The ultrasonic transducers' driver (``Io("sonar", <0 mask>)``: fire)."""

    def __init__(
        self,
        machine: Machine,
        world: World,
        body: Body,
        model: SonarModel,
        observer: Observer | None = None,
    ) -> None:
        self.m = machine
        self.world = world
        self.body = body
        self.model = model
        self.obs: Observer = observer or _NoObserver()
        self.busy = False
        self.faults = SonarFaults()  # declared by [faults.sonar]: asked per reading
        self.echo_delay_us = (0, 0)  # declared by [sonar] echo_delay_us: asked per firing

    def __call__(self, call: DeviceCall) -> IoResult:
        """Fire the transducers of a mask; the echoes come back as an interrupt."""
        data = call.data
        if len(data) < 2 or data[0] != p.DEV_FIRE or data[1] & ~p.ALL or not data[1]:
            return IoResult("EINVAL")
        if self.busy:
            return IoResult("EBUSY")
        mask = data[1]
        t = call.t_us
        pose = self.body.pose(t)
        ranges: list[int] = []
        last = 0
        for tr in TRANSDUCERS:
            if not mask & (1 << tr.bit):
                continue
            r = self._faulty(measure(self.world, pose, t, tr, self.model, self.m.rng))
            ranges.append(p.mm(r.range))
            last = max(last, r.echo_us)
            self.obs.sample(
                SONAR,
                t,
                SonarSample(
                    t=t,
                    sensor=r.sensor,
                    range=r.range,
                    x=r.x,
                    y=r.y,
                    direction=wrap_angle(r.direction),
                    half_width=self.model.half_width,
                    t_echo=t + r.echo_us,
                ),
            )
        irq = bytes([p.IRQ_ECHO, mask]) + b"".join(p.u16(r) for r in ranges)
        caller = (call.pu, call.pid)
        self.busy = True

        def echo() -> None:
            self.busy = False
            self.m.post(caller, irq)

        lo, hi = self.echo_delay_us
        if hi > lo:
            values = span_values(lo, hi)
            choice = Choice(DELAY, "sonar echo delay", tuple(map(str, values)), values)
            last += values[choose(self.m, choice)]
        elif lo:
            last += lo
        self.m.call_at(t + last, echo)
        return IoResult("ok")

    def _faulty(self, r: Reading) -> Reading:
        """A reading as the declared faults leave it: lost, or a ghost echo."""
        f = self.faults
        if f.no_echo and choose(
            self.m, Choice(FAULT, "sonar no echo", ("none", "lost"), prob=f.no_echo)
        ):
            return dataclasses.replace(r, range=None, echo_us=self.model.listen_us())
        if f.wrong_range and r.range is not None:
            choice = Choice(FAULT, "sonar wrong range", ("none", "wrong"), prob=f.wrong_range)
            if choose(self.m, choice):
                wrong = r.range * f.wrong_factor
                return dataclasses.replace(r, range=wrong, echo_us=round_trip_us(wrong))
        return r


class PoseTicker:
    """Samples the pose (and the obstacles) at a fixed rate; calls ``on_tick`` each time."""

    def __init__(
        self,
        machine: Machine,
        world: World,
        body: Body,
        period_us: int,
        observer: Observer | None = None,
        on_tick: Callable[[int], None] | None = None,
    ) -> None:
        self.m = machine
        self.world = world
        self.body = body
        self.period_us = period_us
        self.obs: Observer = observer or _NoObserver()
        self.on_tick = on_tick
        machine.call_at(0, self._tick)

    def _tick(self) -> None:
        t = self.m.now_us
        pose = self.body.pose(t)
        self.obs.sample(POSE, t, PoseSample(t=t, x=pose.x, y=pose.y, theta=pose.theta))
        if self.world.obstacles:
            centres = [[c.x, c.y] for c in self.world.discs(t)]
            self.obs.sample(OBSTACLES, t, ObstacleSample(t=t, centres=centres))
        if self.on_tick is not None:
            self.on_tick(t)
        self.m.call_at(t + self.period_us, self._tick)
