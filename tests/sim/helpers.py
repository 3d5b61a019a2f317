"""Run scenarios in memory and view their traces as the paper's messages."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from yamabico.sim import builtins
from yamabico.sim.build import Run, build
from yamabico.sim.channels import ListObserver
from yamabico.sim.scenario import Scenario, load_text
from yamabico.trace import ListSink
from yamabico.trace.events import Event, MsgSend


@dataclass
class Result:
    """A finished run: its events, its samples, its machine and world."""

    run: Run
    reason: str
    events: list[Event]
    obs: ListObserver

    def names(self) -> dict[tuple[str, int], str]:
        """Address -> process name (pid 0 is RCS)."""
        return {addr: name for name, addr in self.run.addresses.items()}

    def messages(
        self, src: str | None = None, dst: str | None = None
    ) -> list[tuple[int, str, str, bytes]]:
        """(t, src, dst, data) of every message, optionally filtered by process names."""
        names = self.names()
        out = []
        for e in self.events:
            if isinstance(e, MsgSend):
                s = names.get((e.src_pu, e.src_pid), "RCS")
                d = names.get((e.dst_pu, e.dst_pid), "?")
                if (src is None or s == src) and (dst is None or d == dst):
                    out.append((e.t, s, d, bytes.fromhex(e.data)))
        return out

    def poses(self) -> list[Any]:
        """The pose samples."""
        return self.obs.of("/sim/pose")

    def motions(self) -> list[Any]:
        """The motion samples."""
        return self.obs.of("/sim/motion")

    def pose_at(self, t_us: int) -> Any:
        """The last pose sample at or before ``t_us``."""
        return [p for p in self.poses() if p.t <= t_us][-1]

    def min_clearance(self) -> float:
        """The smallest distance from the robot's centre to a wall over all poses [m]."""
        assert self.run.world is not None
        return min(self.run.world.clearance(p.x, p.y) for p in self.poses())


def run_scenario(scenario: Scenario, seed: int = 0, duration_us: int | None = None) -> Result:
    """Run ``scenario`` into a list sink and a list observer."""
    sink, obs = ListSink(), ListObserver()
    run = build(scenario, seed, sink=sink, observer=obs)
    reason = run.machine.run(duration_us or scenario.duration_us)
    return Result(run, reason, sink.events, obs)


def run_builtin(name: str, seed: int = 0, **overrides: str) -> Result:
    """Run a built-in scenario, with extra TOML appended (e.g. process parameters)."""
    text = builtins.text(name) + "".join(f"\n{v}\n" for v in overrides.values())
    return run_scenario(load_text(text, f"built-in {name}", default_name=name), seed)


def deg(rad: float) -> float:
    """Radians to degrees in [-180, 180)."""
    return (math.degrees(rad) + 180.0) % 360.0 - 180.0
