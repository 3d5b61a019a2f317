"""Scenario files: TOML, with a pinned world part and optional tables.

The pinned part (users write their own mazes with it)::

    name = "maze"
    [run]
    duration_s = 900          # simulated seconds before the run stops
    [world]
    walls = [[0, 0, 10, 0], [10, 0, 10, 10]]   # segments [x1, y1, x2, y2] in metres
    exit = [9.0, 9.0, 0.6]    # optional circle [x, y, r]
    [robot]
    start = [1.0, 1.0, 90]    # x, y in metres, heading in degrees (0 = +x, counter-clockwise)

Optional tables, whose defaults are the standard Yamabico 9 set-up (``ROBOT_PUS``,
``ROBOT_LINKS``, ``ROBOT_PROCESSES``, ``ROBOT_JOBS`` and ``SonarConfig`` below):
``description``; ``[run] pose_hz, start_time``; ``[[world.obstacles]]`` (``radius``, ``path``,
``speed``, ``start_s``, ``mode``); ``[robot] radius_m, speed_mps``; ``[sonar]
cycle_ms, half_width_deg, max_range_m, noise_m``; ``[pus.NAME] pool_bytes,
clock_mhz``; ``[links.A-B] per_msg_us (or a range [lo, hi]),
per_byte_us``; ``[processes.NAME] priority,
params``; ``[[jobs]] t_s, process, data``; ``[timing.NAME]`` and ``[[timing.chains]]``
(``yamabico timing``, docs/timing.md); ``[[properties]] name, text, description``
(docs/properties.md); ``[faults]`` and ``[explore]`` (``yamabico.sim.faults``,
docs/scenarios.md). A
scenario without a world runs a kernel-only demo: ``[kernel] demo = "relay"``.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from yamabico.errors import ScenarioError
from yamabico.sim.faults import Faults, faults_table, schedule_table, span
from yamabico.sim.geometry import Circle
from yamabico.sim.locomotion import ROBOT_RADIUS_M, WALK_SPEED_MPS, Pose
from yamabico.sim.starttime import DEFAULT_START_TIME_NS, start_time_ns
from yamabico.sim.timingtable import ChainConfig, TimingConfig, timing_table
from yamabico.sim.tomlcheck import Checker, Key, kind
from yamabico.sim.world import MovingObstacle, World, walls_from_lists

US = 1_000_000
DEMOS = ("relay",)


@dataclass(frozen=True, slots=True)
class PuConfig:
    """A processing unit: its buffer pool and its clock (costs scale with 1/clock)."""

    pool_bytes: int
    clock_mhz: float = 1.0


@dataclass(frozen=True, slots=True)
class LinkConfig:
    """A serial line between two PUs."""

    per_msg_us: int = 500
    per_byte_us: int = 1040  # 9600 baud, 8 data bits, start and stop bits
    per_msg_max_us: int = 0  # > per_msg_us: ``per_msg_us = [lo, hi]``, chosen per message


@dataclass(frozen=True, slots=True)
class ProcessConfig:
    """A process's priority and parameters."""

    priority: int
    params: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class Job:
    """A job command: RCS sends ``data`` to ``process`` at ``t_us``."""

    t_us: int
    process: str
    data: bytes


@dataclass(frozen=True, slots=True)
class SonarConfig:
    """The range finder."""

    cycle_ms: int = 200
    half_width_deg: float = 10.0
    max_range_m: float = 4.0
    noise_m: float = 0.003
    echo_delay_us: tuple[int, int] = (0, 0)  # an extra delay of the echo interrupt, chosen


@dataclass(frozen=True, slots=True)
class Scenario:
    """A loaded, checked scenario."""

    name: str
    text: str
    source: str  # the file it came from (or "built-in NAME")
    description: str = ""
    duration_us: int = 900 * US
    pose_hz: float = 10.0
    start_time_ns: int = DEFAULT_START_TIME_NS  # where t = 0 falls on MCAP's clock
    world: World | None = None
    start: Pose | None = None
    robot_radius: float = ROBOT_RADIUS_M
    speed_mps: float = WALK_SPEED_MPS
    sonar: SonarConfig = SonarConfig()
    pus: Mapping[str, PuConfig] = field(default_factory=dict)
    links: Mapping[str, LinkConfig] = field(default_factory=dict)
    processes: Mapping[str, ProcessConfig] = field(default_factory=dict)
    jobs: tuple[Job, ...] = ()
    demo: str | None = None
    #: ``[[properties]]``: (name, text, description) of each; docs/properties.md.
    properties: tuple[tuple[str, str, str], ...] = ()
    timing: Mapping[str, TimingConfig] = field(default_factory=dict)
    chains: tuple[ChainConfig, ...] = ()
    faults: Faults = field(default_factory=Faults)
    schedule: tuple[tuple[int, int], ...] | None = None  # [explore] schedule: replay it


#: The standard Yamabico 9 set-up.
ROBOT_PUS: dict[str, PuConfig] = {
    "brain": PuConfig(2048),
    "sonar": PuConfig(1024),
    "leg": PuConfig(1024),
}
ROBOT_LINKS: dict[str, LinkConfig] = {"brain-sonar": LinkConfig(), "brain-leg": LinkConfig()}
ROBOT_PROCESSES: dict[str, ProcessConfig] = {
    "WALW": ProcessConfig(20),
    "FLW": ProcessConfig(30),
    "CD": ProcessConfig(35),
    "MF": ProcessConfig(40),
    "SONAR": ProcessConfig(50),
    "LEG": ProcessConfig(50),
}
ROBOT_JOBS = (Job(0, "WALW", b"\x00"),)
RELAY_PUS: dict[str, PuConfig] = {"brain": PuConfig(2048), "io": PuConfig(1024)}
RELAY_LINKS: dict[str, LinkConfig] = {"brain-io": LinkConfig()}
RELAY_PROCESSES: dict[str, ProcessConfig] = {
    "PARENT": ProcessConfig(10),
    "LOCAL": ProcessConfig(20),
    "REMOTE": ProcessConfig(20),
}
RELAY_JOBS = (Job(0, "PARENT", b"\x00"),)

_TOP = (
    "name",
    "description",
    "run",
    "world",
    "robot",
    "sonar",
    "pus",
    "links",
    "processes",
    "jobs",
    "kernel",
    "properties",
    "timing",
    "faults",
    "explore",
)
_TABLES: dict[str, tuple[str, ...]] = {
    "run": ("duration_s", "pose_hz", "start_time"),
    "world": ("walls", "exit", "obstacles"),
    "robot": ("start", "radius_m", "speed_mps"),
    "sonar": ("cycle_ms", "half_width_deg", "max_range_m", "noise_m", "echo_delay_us"),
    "kernel": ("demo",),
    "obstacle": ("radius", "path", "speed", "start_s", "mode"),
    "pu": ("pool_bytes", "clock_mhz"),
    "link": ("per_msg_us", "per_byte_us"),
    "process": ("priority", "params"),
    "job": ("t_s", "process", "data"),
    "property": ("name", "text", "description"),
}


def load_text(text: str, source: str, default_name: str = "scenario") -> Scenario:
    """Parse and check a scenario; raises ScenarioError naming ``source``, key and line."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        at = re.search(r"at line (\d+)", str(exc))
        where = f"{source}:{at.group(1)}" if at else source
        raise ScenarioError(f"{where}: not valid TOML: {exc}") from None
    c = Checker(source, text)
    c.table(raw, (), _TOP)
    name = c.string(raw.get("name", default_name), ("name",))
    if not re.fullmatch(r"[A-Za-z0-9_.\-]+", name):
        raise c.fail(("name",), "use letters, digits, '-', '_' or '.' only (it names the log)")
    kw: dict[str, Any] = {"name": name, "text": text, "source": source}
    kw["description"] = c.string(raw.get("description", ""), ("description",))
    run = c.table(raw.get("run", {}), ("run",), _TABLES["run"])
    if "duration_s" in run:
        kw["duration_us"] = round(
            c.number(run["duration_s"], ("run", "duration_s"), positive=True) * US
        )
    if "pose_hz" in run:
        kw["pose_hz"] = c.number(run["pose_hz"], ("run", "pose_hz"), positive=True)
    if "start_time" in run:
        kw["start_time_ns"] = start_time_ns(c, run["start_time"], ("run", "start_time"))
    kernel = c.table(raw.get("kernel", {}), ("kernel",), _TABLES["kernel"])
    demo = kernel.get("demo")
    if demo is not None:
        demo = c.string(demo, ("kernel", "demo"))
        if demo not in DEMOS:
            raise c.fail(("kernel", "demo"), f"unknown demo {demo!r}; known: {', '.join(DEMOS)}")
        for robot_only in ("world", "robot", "sonar"):
            if robot_only in raw:
                raise c.fail((robot_only,), "a kernel demo has no world: remove this table")
        kw["demo"] = demo
        pus, links, procs, jobs = RELAY_PUS, RELAY_LINKS, RELAY_PROCESSES, RELAY_JOBS
    else:
        if "world" not in raw:
            raise c.fail((), 'missing [world] (or [kernel] demo = "relay" for a kernel-only run)')
        if "robot" not in raw:
            raise c.fail((), "missing [robot] with start = [x, y, heading_deg]")
        _robot_part(c, raw, kw)
        pus, links, procs, jobs = ROBOT_PUS, ROBOT_LINKS, ROBOT_PROCESSES, ROBOT_JOBS
    kw["pus"] = _named(c, raw, "pus", "pu", pus, _pu)
    kw["links"] = _named(c, raw, "links", "link", links, _link)
    kw["processes"] = _named(c, raw, "processes", "process", procs, _process)
    kw["jobs"] = _jobs(c, raw, procs) if "jobs" in raw else jobs
    if "properties" in raw:
        kw["properties"] = _properties(c, raw["properties"])
    if "timing" in raw:
        kw["timing"], kw["chains"] = timing_table(c, raw["timing"], kw["processes"])
    if "faults" in raw:
        kw["faults"] = faults_table(
            c, raw["faults"], tuple(kw["pus"]), tuple(kw["links"]), tuple(kw["processes"])
        )
    if "explore" in raw:
        kw["schedule"] = schedule_table(c, raw["explore"])
    return Scenario(**kw)


def _properties(c: Checker, rows: Any) -> tuple[tuple[str, str, str], ...]:
    """The ``[[properties]]`` tables' shape; their text is checked by ``yamabico.props``
    when a command uses them (``record``, ``verify``)."""
    if not isinstance(rows, list):
        raise c.fail(("properties",), "must be an array of tables [[properties]]")
    out: list[tuple[str, str, str]] = []
    for i, row in enumerate(rows):
        key: Key = ("properties", i)
        p = c.table(row, key, _TABLES["property"])
        for need in ("name", "text"):
            if need not in p:
                raise c.fail(key, f"missing {need}")
        name = c.string(p["name"], (*key, "name"))
        if any(name == n for n, _, _ in out):
            raise c.fail((*key, "name"), f"property {name!r} is given twice")
        text = c.string(p["text"], (*key, "text"))
        out.append((name, text, c.string(p.get("description", ""), (*key, "description"))))
    return tuple(out)


def _robot_part(c: Checker, raw: dict[str, Any], kw: dict[str, Any]) -> None:
    world = c.table(raw["world"], ("world",), _TABLES["world"])
    if "walls" not in world:
        raise c.fail(("world",), "missing walls = [[x1, y1, x2, y2], ...]")
    rows = world["walls"]
    if not isinstance(rows, list):
        raise c.fail(("world", "walls"), "must be an array of [x1, y1, x2, y2]")
    walls = walls_from_lists(
        [c.numbers(r, ("world", "walls", i), 4, "[x1, y1, x2, y2]") for i, r in enumerate(rows)]
    )
    exit_circle = None
    if "exit" in world:
        x, y, r = c.numbers(world["exit"], ("world", "exit"), 3, "[x, y, r]")
        if r <= 0:
            raise c.fail(("world", "exit"), f"the radius must be > 0, not {r}")
        exit_circle = Circle(x, y, r)
    obstacles = []
    rows = world.get("obstacles", [])
    if not isinstance(rows, list):
        raise c.fail(("world", "obstacles"), "must be an array of tables [[world.obstacles]]")
    for i, row in enumerate(rows):
        key: Key = ("world", "obstacles", i)
        o = c.table(row, key, _TABLES["obstacle"])
        for need in ("radius", "path"):
            if need not in o:
                raise c.fail(key, f"missing {need}")
        path = o["path"]
        if not isinstance(path, list) or not path:
            raise c.fail((*key, "path"), "must be an array of [x, y] points")
        points = tuple(
            tuple(c.numbers(pt, (*key, "path", j), 2, "[x, y]")) for j, pt in enumerate(path)
        )
        mode = c.string(o.get("mode", "once"), (*key, "mode"))
        if mode not in ("once", "bounce"):
            raise c.fail((*key, "mode"), f"must be 'once' or 'bounce', not {mode!r}")
        obstacles.append(
            MovingObstacle(
                radius=c.number(o["radius"], (*key, "radius"), positive=True),
                path=points,  # type: ignore[arg-type]
                speed=c.number(o.get("speed", 0.0), (*key, "speed"), nonneg=True),
                start_s=c.number(o.get("start_s", 0.0), (*key, "start_s"), nonneg=True),
                mode=mode,
            )
        )
    robot = c.table(raw["robot"], ("robot",), _TABLES["robot"])
    if "start" not in robot:
        raise c.fail(("robot",), "missing start = [x, y, heading_deg]")
    x, y, heading = c.numbers(robot["start"], ("robot", "start"), 3, "[x, y, heading_deg]")
    radius = c.number(robot.get("radius_m", ROBOT_RADIUS_M), ("robot", "radius_m"), positive=True)
    kw["speed_mps"] = c.number(
        robot.get("speed_mps", WALK_SPEED_MPS), ("robot", "speed_mps"), positive=True
    )
    w = World(walls, exit_circle, tuple(obstacles))
    if w.clearance(x, y) <= radius:
        raise c.fail(("robot", "start"), f"the robot (radius {radius} m) would touch a wall there")
    if exit_circle is not None and exit_circle.contains(x, y):
        raise c.fail(("robot", "start"), "the robot starts inside the exit circle")
    kw.update(world=w, start=Pose(x, y, math.radians(heading)), robot_radius=radius)
    sonar = c.table(raw.get("sonar", {}), ("sonar",), _TABLES["sonar"])
    d = SonarConfig()
    half = c.number(
        sonar.get("half_width_deg", d.half_width_deg), ("sonar", "half_width_deg"), positive=True
    )
    if half >= 90:
        raise c.fail(("sonar", "half_width_deg"), f"must be < 90, not {half}")
    kw["sonar"] = SonarConfig(
        cycle_ms=c.integer(sonar.get("cycle_ms", d.cycle_ms), ("sonar", "cycle_ms"), 10, 60000),
        half_width_deg=half,
        max_range_m=c.number(
            sonar.get("max_range_m", d.max_range_m), ("sonar", "max_range_m"), positive=True
        ),
        noise_m=c.number(sonar.get("noise_m", d.noise_m), ("sonar", "noise_m"), nonneg=True),
        echo_delay_us=span(c, sonar.get("echo_delay_us", 0), ("sonar", "echo_delay_us"), 0, 10**7),
    )


def _named(
    c: Checker,
    raw: dict[str, Any],
    table: str,
    kind: str,
    defaults: Mapping[str, Any],
    make: Callable[[Checker, dict[str, Any], Key, Any], Any],
) -> dict[str, Any]:
    given = c.table(raw.get(table, {}), (table,), tuple(defaults))
    out = dict(defaults)
    for name, value in given.items():
        key: Key = (table, name)
        out[name] = make(c, c.table(value, key, _TABLES[kind]), key, defaults[name])
    return out


def _pu(c: Checker, t: dict[str, Any], key: Key, d: PuConfig) -> PuConfig:
    return PuConfig(
        pool_bytes=c.integer(t.get("pool_bytes", d.pool_bytes), (*key, "pool_bytes"), 0, 1 << 20),
        clock_mhz=c.number(t.get("clock_mhz", d.clock_mhz), (*key, "clock_mhz"), positive=True),
    )


def _link(c: Checker, t: dict[str, Any], key: Key, d: LinkConfig) -> LinkConfig:
    lo, hi = span(c, t.get("per_msg_us", d.per_msg_us), (*key, "per_msg_us"), 0, 10**9)
    return LinkConfig(
        per_msg_us=lo,
        per_msg_max_us=hi if hi > lo else 0,
        per_byte_us=c.integer(t.get("per_byte_us", d.per_byte_us), (*key, "per_byte_us"), 0, 10**9),
    )


def _process(c: Checker, t: dict[str, Any], key: Key, d: ProcessConfig) -> ProcessConfig:
    params = t.get("params", dict(d.params))
    if not isinstance(params, dict):
        raise c.fail((*key, "params"), f"must be a table, not {kind(params)}")
    return ProcessConfig(
        priority=c.integer(t.get("priority", d.priority), (*key, "priority"), 0, 255),
        params={**d.params, **params},
    )


def _jobs(c: Checker, raw: dict[str, Any], procs: Mapping[str, ProcessConfig]) -> tuple[Job, ...]:
    rows = raw["jobs"]
    if not isinstance(rows, list):
        raise c.fail(("jobs",), "must be an array of tables [[jobs]]")
    out = []
    for i, row in enumerate(rows):
        key: Key = ("jobs", i)
        j = c.table(row, key, _TABLES["job"])
        for need in ("t_s", "process"):
            if need not in j:
                raise c.fail(key, f"missing {need}")
        t_us = round(c.number(j["t_s"], (*key, "t_s"), nonneg=True) * US)
        proc = c.string(j["process"], (*key, "process"))
        if proc not in procs:
            close = difflib.get_close_matches(proc, list(procs), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else f"; known: {', '.join(procs)}"
            raise c.fail((*key, "process"), f"no process {proc!r}{hint}")
        data = j.get("data", [0])
        if isinstance(data, str):
            try:
                payload = bytes.fromhex(data)
            except ValueError:
                raise c.fail((*key, "data"), 'a string must be hex bytes, e.g. "00"') from None
        elif isinstance(data, list):
            payload = bytes(c.integer(b, (*key, "data", k), 0, 255) for k, b in enumerate(data))
        else:
            raise c.fail((*key, "data"), "must be an array of bytes [0, ...] or a hex string")
        if len(payload) > 255:
            raise c.fail((*key, "data"), f"is {len(payload)} bytes; a message is at most 255")
        out.append(Job(t_us, proc, payload))
    return tuple(out)


def load_file(path: str | Path) -> Scenario:
    """Load a scenario file; a missing or unreadable file is a ScenarioError."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(f"{p}: no such scenario file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{p}: cannot read it ({exc})") from None
    return load_text(text, str(p), default_name=p.stem)
