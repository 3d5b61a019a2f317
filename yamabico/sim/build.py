"""Build a Machine from a scenario: PUs, links, processes, devices and job commands.

The robot (the standard Yamabico 9 set-up) has three PUs joined by serial lines:

======= ====================================== =============================
PU      processes (pid)                        devices
======= ====================================== =============================
brain   WALW 1, FLW 2, MF 3, CD 4
sonar   SONAR 1                                ``sonar`` (the transducers)
leg     LEG 1                                  ``leg`` (the motor controller)
======= ====================================== =============================

WALW's children are FLW and MF, FLW's child is CD (the paper's Figure 5); each
knows the sonar and/or leg process beforehand (``servers``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from yamabico.kernel import Choice, Chooser, CostModel, Machine, Program
from yamabico.kernel.choice import FAULT, ScheduleChooser, choose
from yamabico.programs import cd, flw, leg, mf, relay_child, relay_parent, sonar, walw
from yamabico.sim.channels import WORLD, Observer, WorldInfo
from yamabico.sim.devices import Body, LegDevice, PoseTicker, SonarDevice
from yamabico.sim.faults import INJECTED_PREFIX, faulting_at
from yamabico.sim.scenario import Scenario
from yamabico.sim.sonar import TRANSDUCERS, SonarModel
from yamabico.sim.world import World
from yamabico.trace.events import Address
from yamabico.trace.sink import Sink

#: name -> (pu, pid, program, children, servers)
ROBOT: dict[str, tuple[str, int, Program, tuple[str, ...], tuple[str, ...]]] = {
    "WALW": ("brain", 1, walw, ("FLW", "MF"), ("SONAR", "LEG")),
    "FLW": ("brain", 2, flw, ("CD",), ("SONAR",)),
    "MF": ("brain", 3, mf, (), ("SONAR",)),
    "CD": ("brain", 4, cd, (), ("LEG",)),
    "SONAR": ("sonar", 1, sonar, (), ()),
    "LEG": ("leg", 1, leg, (), ()),
}
RELAY: dict[str, tuple[str, int, Program, tuple[str, ...], tuple[str, ...]]] = {
    "PARENT": ("brain", 1, relay_parent, ("REMOTE", "LOCAL"), ()),
    "LOCAL": ("brain", 2, relay_child, (), ()),
    "REMOTE": ("io", 1, relay_child, (), ()),
}


@dataclass(slots=True)
class Run:
    """A machine built from a scenario, with its world (None for a kernel demo)."""

    machine: Machine
    scenario: Scenario
    addresses: dict[str, Address]
    world: World | None = None
    body: Body | None = None

    def run(self, *, max_events: int | None = None) -> str:
        """Run to the scenario's duration (or exit); returns the run_end reason."""
        return self.machine.run(self.scenario.duration_us, max_events=max_events)


def scaled_costs(clock_mhz: float) -> CostModel:
    """The 6809 cost model for a PU clocked at ``clock_mhz`` (1 MHz: the defaults)."""
    base = CostModel()
    fields = {
        f.name: max(
            1 if f.name != "switch_us" and f.name != "send_per_byte_us" else 0,
            round(getattr(base, f.name) / clock_mhz),
        )
        for f in dataclasses.fields(base)
    }
    return CostModel(**fields)


def _robot_params(s: Scenario) -> dict[str, dict[str, Any]]:
    """Process parameters that follow from the robot and the sonar of the scenario."""
    speed_cm_s = max(1, round(s.speed_mps * 100))
    return {
        "WALW": {"speed_cm_s": speed_cm_s, "mount_cm": s.robot_radius * 100},
        "FLW": {
            "speed_cm_s": speed_cm_s,
            "cycle_ms": s.sonar.cycle_ms,
            "beam_deg": s.sonar.half_width_deg,  # FLW's `back` needs the beam's half-width
            "mount_cm": s.robot_radius * 100,  # and where the transducers sit
        },
        "CD": {"speed_cm_s": speed_cm_s},
        "MF": {},
        "SONAR": {
            "cycle_ms": s.sonar.cycle_ms,
            "speed_mps": s.speed_mps,
            "max_range_m": s.sonar.max_range_m,
        },
        "LEG": {},
    }


def build(
    scenario: Scenario,
    seed: int = 0,
    sink: Sink | None = None,
    observer: Observer | None = None,
    on_tick: Callable[[int], None] | None = None,
    chooser: Chooser | None = None,
) -> Run:
    """Wire a Machine for ``scenario``: PUs, links, processes, devices, jobs, pose ticks.

    ``chooser`` takes the scenario's declared choices (``yamabico explore``); without
    one, a scenario's ``[explore] schedule`` is replayed, and otherwise every choice
    is the default (no chooser at all: the plain loop).
    """
    m = Machine(seed=seed, sink=sink)
    if chooser is None and scenario.schedule is not None:
        chooser = ScheduleChooser(scenario.schedule)
    m.chooser = chooser
    faults = scenario.faults
    for name, unit in scenario.pus.items():
        pool = unit.pool_bytes
        if name in faults.small_pools:
            small, p = faults.small_pools[name]
            if choose(m, Choice(FAULT, f"pool {name}", ("none", "smaller"), prob=p)):
                pool = small
        m.add_pu(name, pool_bytes=pool, costs=scaled_costs(unit.clock_mhz))
    for name, link in scenario.links.items():
        a, b = name.split("-", 1)
        m.add_link(a, b, per_msg_us=link.per_msg_us, per_byte_us=link.per_byte_us)
        stall_us, stall_p = faults.link_stalls.get(name, (0, 0.0))
        for direction in m.links[-1][1:]:
            direction.per_msg_max_us = link.per_msg_max_us
            direction.stall_us, direction.stall_p = stall_us, stall_p
    table = RELAY if scenario.demo == "relay" else ROBOT
    derived: Mapping[str, dict[str, Any]] = {} if scenario.demo else _robot_params(scenario)
    addresses = {name: (pu, pid) for name, (pu, pid, *_rest) in table.items()}
    for name, (pu, pid, program, children, servers) in table.items():
        cfg = scenario.processes[name]
        if name in faults.process_faults:
            program = _faulting(m, name, program, *faults.process_faults[name])
        m.add_process(
            pu,
            pid,
            name,
            program,
            priority=cfg.priority,
            children=[addresses[c] for c in children],
            servers=[addresses[s] for s in servers],
            params={**derived.get(name, {}), **cfg.params},
        )
    run = Run(m, scenario, addresses)
    if scenario.world is not None and scenario.start is not None:
        world = scenario.world
        body = Body(0, scenario.start, radius=scenario.robot_radius)
        model = SonarModel(
            half_width=math.radians(scenario.sonar.half_width_deg),
            max_range=scenario.sonar.max_range_m,
            noise_sd=scenario.sonar.noise_m,
            mount_radius=scenario.robot_radius,
        )
        m.add_device("leg", "leg", LegDevice(m, world, body, observer))
        sonar_device = SonarDevice(m, world, body, model, observer)
        sonar_device.faults = faults.sonar
        sonar_device.echo_delay_us = scenario.sonar.echo_delay_us
        m.add_device("sonar", "sonar", sonar_device)
        if observer is not None:
            observer.sample(WORLD, 0, world_info(world, scenario.robot_radius))
        PoseTicker(m, world, body, round(1_000_000 / scenario.pose_hz), observer, on_tick)
        run.world, run.body = world, body
    elif on_tick is not None:
        _ticks(m, round(1_000_000 / scenario.pose_hz), on_tick)
    for job in scenario.jobs:
        m.job(job.t_us, addresses[job.process], job.data)
    for name, (at_us, p) in faults.pu_halts.items():
        _halt(m, name, at_us, p)
    return run


def _faulting(m: Machine, name: str, program: Program, n: int, p: float) -> Program:
    """``[faults.processes.NAME] svc = n``: the process crashes at its n-th SVC."""
    choice = Choice(FAULT, f"process {name} svc {n}", ("none", "fault"), prob=p)
    wrapped: Program = faulting_at(program, n, lambda: choose(m, choice))
    return wrapped


def _halt(m: Machine, pu: str, at_us: int, p: float) -> None:
    """``[faults.pus.NAME] halt_s``: every process of the PU faults then (it stops)."""
    choice = Choice(FAULT, f"halt {pu}", ("none", "halt"), prob=p)

    def halt() -> None:
        if not choose(m, choice):
            return
        unit = m.pus[pu]
        for proc in unit.procs.values():
            if not proc.faulted:
                m.fault(proc, unit, f"{INJECTED_PREFIX}: PU {pu} halted")

    m.call_at(at_us, halt)


def world_info(world: World, robot_radius: float) -> WorldInfo:
    """The ``/sim/world`` message."""
    return WorldInfo(
        t=0,
        walls=[[s.x1, s.y1, s.x2, s.y2] for s in world.walls],
        exit=None if world.exit is None else [world.exit.x, world.exit.y, world.exit.r],
        robot_radius=robot_radius,
        obstacles=[
            {
                "radius": o.radius,
                "path": [list(pt) for pt in o.path],
                "speed": o.speed,
                "start_s": o.start_s,
                "mode": o.mode,
            }
            for o in world.obstacles
        ],
        transducers=[t.name for t in TRANSDUCERS],
    )


def _ticks(m: Machine, period_us: int, on_tick: Callable[[int], None]) -> None:
    def tick() -> None:
        on_tick(m.now_us)
        m.call_at(m.now_us + period_us, tick)

    m.call_at(0, tick)
