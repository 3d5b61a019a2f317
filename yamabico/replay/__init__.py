"""Replay a recorded run in Rerun: the robot in its maze and the kernel on one clock.

It reads only the trace (``yamabico.trace``) and the verifier's findings
(``yamabico.verify``), like the verifier itself::

    from yamabico.replay import SaveTarget, replay_log
    result = replay_log("logs/maze-s0.mcap", SaveTarget(Path("maze.rrd")))

Entity paths: ``/world/{walls,exit,robot,trail,sonar,obstacles/<i>,motion}``,
``/rcs/<pu>/{occupancy,buffers}``, ``/rcs/<pu>/<process>/state``, ``/rcs/log``,
``/rcs/graph``, ``/verify/violations``, ``/verify/summary``; timelines ``sim_time``
(virtual time, a duration) and ``seq`` (the event sequence).

The names below are imported on first use, so that the audit's second process
(:mod:`yamabico.replay.worker`) starts without loading Rerun.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from yamabico.replay.core import ReplayResult, replay_events, replay_log
    from yamabico.replay.sink import Plan, SaveTarget, StreamTarget, Target, plan
    from yamabico.replay.viewer import serve_web

_WHERE = {
    "ReplayResult": "core",
    "replay_events": "core",
    "replay_log": "core",
    "Plan": "sink",
    "SaveTarget": "sink",
    "StreamTarget": "sink",
    "Target": "sink",
    "plan": "sink",
    "serve_web": "viewer",
}

__all__ = [
    "Plan",
    "ReplayResult",
    "SaveTarget",
    "StreamTarget",
    "Target",
    "plan",
    "replay_events",
    "replay_log",
    "serve_web",
]


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'yamabico.replay' has no attribute {name!r}")
    return getattr(importlib.import_module(f"yamabico.replay.{module}"), name)
