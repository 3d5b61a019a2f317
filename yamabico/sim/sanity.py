"""Why a scenario that parses cannot work: checked before running, from its text alone.

``yamabico record`` and ``yamabico scenarios --check FILE`` print each finding as a
warning (``--strict`` makes it an error). A finding is not a mistake of the file's
syntax (the loader refuses those) but of what it describes:

* the robot starts outside the walls (beyond the box they span);
* the exit cannot be reached from the start: the walls close it off for the
  robot's disc (decided geometrically, :mod:`yamabico.sim.reach`, not by running);
* a PU whose buffer pool is 0 bytes hosts processes that send: "Each message buffer
  is allocated by RCS if requested", and here none can be, so every send fails
  with ``ENOBUF``.
"""

from __future__ import annotations

from yamabico.sim.build import RELAY, ROBOT
from yamabico.sim.reach import reach
from yamabico.sim.scenario import Scenario


def _m(v: float) -> str:
    return f"{v:g}"


def check_scenario(sc: Scenario) -> list[str]:
    """Every finding about ``sc``, one sentence each (empty when it can work)."""
    found: list[str] = []
    world, start = sc.world, sc.start
    if world is not None and start is not None:
        x0, y0, x1, y1 = world.bounds()
        if world.walls and not (x0 <= start.x <= x1 and y0 <= start.y <= y1):
            found.append(
                f"the robot starts at ({_m(start.x)}, {_m(start.y)}), outside the walls "
                f"(they span x {_m(x0)}..{_m(x1)}, y {_m(y0)}..{_m(y1)} m)"
            )
        if world.exit is not None:
            r = reach(world.walls, (start.x, start.y), sc.robot_radius, world.exit)
            if not r.exit_reachable:
                e = world.exit
                found.append(
                    f"the exit at ({_m(e.x)}, {_m(e.y)}) cannot be reached from the start: "
                    f"the walls close it off for a robot of radius {_m(sc.robot_radius)} m"
                )
    placement = RELAY if sc.demo == "relay" else ROBOT
    for pu, config in sc.pus.items():
        senders = [name for name, (where, *_rest) in placement.items() if where == pu]
        if config.pool_bytes == 0 and senders:
            verb = "sends" if len(senders) == 1 else "send"
            found.append(
                f"pus.{pu}.pool_bytes = 0, but {', '.join(senders)} {verb} from {pu}: "
                "every send will fail with ENOBUF"
            )
    return found
