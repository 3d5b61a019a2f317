"""The scenario form of a fuzzed machine: a kernel-only machine of generated programs.

A generated machine is written out as TOML so that a counterexample can be
re-run from its log (``yamabico reproduce``) or from the file beside it::

    [kernel]
    form = "fuzz-1"          # marks this form; the simulator's scenarios have none
    name = "counterexample-1a2b3c4d5e6f"
    until_us = 10000000
    max_events = 5000        # optional: the run's event budget

    [[pu]]
    name = "pu0"
    pool_bytes = 256
    devices = ["echo"]
    costs = { switch_us = 0 }   # optional CostModel fields that differ from the defaults

    [[link]]
    a = "pu0"
    b = "pu1"
    per_msg_us = 300
    per_byte_us = 20

    [[process]]
    pu = "pu0"
    pid = 3
    name = "p3"
    priority = 7
    children = [["pu0", 5]]
    servers = [["pu1", 2]]
    ops = [["send", ["pu0", 5], 3, 1], ["wait"], ["compute", 120],
           ["alarm", 500, 1, 0], ["io", "echo", 4], ["send", "sender", 0, 0],
           ["send", "self", 1, 9], ["sleep", 2000], ["fault"]]

    [[job]]
    t_us = 1500
    to = ["pu0", 3]
    data = "00"               # hex: the paper's <0> start
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

from yamabico.errors import MachineError, ScenarioError
from yamabico.fuzz.ops import (
    ECHO_DEVICE,
    Op,
    OpAlarm,
    OpCompute,
    OpFault,
    OpIo,
    OpSend,
    OpSleep,
    OpWait,
    Target,
    echo_device,
    fuzz_program,
)
from yamabico.kernel import CostModel, Machine
from yamabico.trace.events import Address
from yamabico.trace.sink import Sink

FORM: Final = "fuzz-1"
DEFAULT_UNTIL_US: Final = 10_000_000  # 10 s of virtual time: fuzzed runs end idle long before
_COST_FIELDS: Final = tuple(f.name for f in dataclasses.fields(CostModel))


@dataclass(frozen=True, slots=True)
class PuSpec:
    """A processing unit: its buffer pool, devices and non-default SVC costs."""

    name: str
    pool_bytes: int = 2048
    devices: tuple[str, ...] = ()
    costs: tuple[tuple[str, int], ...] = ()  # (CostModel field, us), sorted by field


@dataclass(frozen=True, slots=True)
class LinkSpec:
    """A serial line between two PUs."""

    a: str
    b: str
    per_msg_us: int = 500
    per_byte_us: int = 100


@dataclass(frozen=True, slots=True)
class ProcessSpec:
    """A process of the generated machine and its instruction list."""

    pu: str
    pid: int
    name: str
    priority: int
    children: tuple[Address, ...] = ()
    servers: tuple[Address, ...] = ()
    ops: tuple[Op, ...] = ()

    @property
    def address(self) -> Address:
        """The process's address ``(pu, pid)``."""
        return (self.pu, self.pid)


@dataclass(frozen=True, slots=True)
class JobSpec:
    """A job command: RCS sends ``data`` to ``to`` at ``t_us`` ("wake up")."""

    t_us: int
    to: Address
    data: bytes = b"\x00"


@dataclass(frozen=True, slots=True)
class FuzzScenario:
    """A whole generated machine: everything a run depends on besides the seed."""

    pus: tuple[PuSpec, ...]
    processes: tuple[ProcessSpec, ...]
    links: tuple[LinkSpec, ...] = ()
    jobs: tuple[JobSpec, ...] = ()
    name: str = "fuzz"
    until_us: int = DEFAULT_UNTIL_US
    max_events: int | None = None

    def renamed(self, name: str) -> FuzzScenario:
        """The same machine under another name."""
        return dataclasses.replace(self, name=name)


# -- building a machine ---------------------------------------------------------------


def build_machine(scenario: FuzzScenario, *, seed: int = 0, sink: Sink | None = None) -> Machine:
    """Build the Machine a fuzz scenario describes (not yet run)."""
    m = Machine(seed=seed, sink=sink)
    for pu in scenario.pus:
        m.add_pu(pu.name, pool_bytes=pu.pool_bytes, costs=CostModel(**dict(pu.costs)))
        for device in pu.devices:
            m.add_device(pu.name, device, echo_device)
    for link in scenario.links:
        m.add_link(link.a, link.b, per_msg_us=link.per_msg_us, per_byte_us=link.per_byte_us)
    for p in scenario.processes:
        m.add_process(
            p.pu,
            p.pid,
            p.name,
            fuzz_program,
            priority=p.priority,
            children=p.children,
            servers=p.servers,
            params={"ops": p.ops},
        )
    for job in scenario.jobs:
        m.job(job.t_us, job.to, job.data)
    return m


# -- writing ----------------------------------------------------------------------------


def _toml(value: object) -> str:
    """One TOML value of the few types this form uses."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string of printable text is a TOML basic string
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    raise TypeError(f"no TOML form for {value!r}")


def op_to_data(op: Op) -> list[object]:
    """The TOML array of one op."""
    if isinstance(op, OpWait):
        return ["wait"]
    if isinstance(op, OpSleep):
        return ["sleep", op.us]
    if isinstance(op, OpSend):
        dst: object = op.dst if isinstance(op.dst, str) else list(op.dst)
        return ["send", dst, op.length, op.key]
    if isinstance(op, OpCompute):
        return ["compute", op.us]
    if isinstance(op, OpAlarm):
        return ["alarm", op.us, op.length, op.key]
    if isinstance(op, OpIo):
        return ["io", op.device, op.length]
    return ["fault"]


def to_toml(scenario: FuzzScenario) -> str:
    """The scenario text that rebuilds ``scenario`` exactly."""
    out = [
        "# A kernel-only machine of generated programs (yamabico fuzz).",
        "# Re-run: yamabico reproduce LOG, or build it with yamabico.fuzz.scenario.",
        "[kernel]",
        f"form = {_toml(FORM)}",
        f"name = {_toml(scenario.name)}",
        f"until_us = {scenario.until_us}",
    ]
    if scenario.max_events is not None:
        out.append(f"max_events = {scenario.max_events}")
    for pu in scenario.pus:
        out += ["", "[[pu]]", f"name = {_toml(pu.name)}", f"pool_bytes = {pu.pool_bytes}"]
        if pu.devices:
            out.append(f"devices = {_toml(pu.devices)}")
        if pu.costs:
            out.append("costs = { " + ", ".join(f"{k} = {v}" for k, v in pu.costs) + " }")
    for link in scenario.links:
        out += [
            "",
            "[[link]]",
            f"a = {_toml(link.a)}",
            f"b = {_toml(link.b)}",
            f"per_msg_us = {link.per_msg_us}",
            f"per_byte_us = {link.per_byte_us}",
        ]
    for p in scenario.processes:
        out += [
            "",
            "[[process]]",
            f"pu = {_toml(p.pu)}",
            f"pid = {p.pid}",
            f"name = {_toml(p.name)}",
            f"priority = {p.priority}",
            f"children = {_toml([list(a) for a in p.children])}",
            f"servers = {_toml([list(a) for a in p.servers])}",
        ]
        if p.ops:
            out.append("ops = [")
            out += [f"  {_toml(op_to_data(op))}," for op in p.ops]
            out.append("]")
        else:
            out.append("ops = []")
    for job in scenario.jobs:
        out += [
            "",
            "[[job]]",
            f"t_us = {job.t_us}",
            f"to = {_toml(list(job.to))}",
            f"data = {_toml(job.data.hex())}",
        ]
    return "\n".join(out) + "\n"


# -- reading ------------------------------------------------------------------------------


def is_fuzz_scenario(text: str) -> bool:
    """True when ``text`` is a scenario of this form (``[kernel] form = "fuzz-1"``)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return False
    kernel = doc.get("kernel")
    return isinstance(kernel, dict) and kernel.get("form") == FORM


class _Where:
    """Builds errors that say where in the scenario the problem is."""

    def __init__(self, where: str) -> None:
        self.where = where

    def fail(self, what: str) -> ScenarioError:
        return ScenarioError(f"fuzz scenario, {self.where}: {what}")

    def int_(self, table: Mapping[str, Any], key: str, default: int | None = None) -> int:
        value = table.get(key, default)
        if not isinstance(value, int) or isinstance(value, bool):
            raise self.fail(f"{key} must be a whole number, not {value!r}")
        return value

    def str_(self, table: Mapping[str, Any], key: str, default: str | None = None) -> str:
        value = table.get(key, default)
        if not isinstance(value, str) or not value:
            raise self.fail(f"{key} must be a non-empty string, not {value!r}")
        return value

    def address(self, value: object) -> Address:
        if (
            isinstance(value, list)
            and len(value) == 2
            and isinstance(value[0], str)
            and isinstance(value[1], int)
            and not isinstance(value[1], bool)
        ):
            return (value[0], value[1])
        raise self.fail(f"an address is [pu, pid], not {value!r}")

    def addresses(self, table: Mapping[str, Any], key: str) -> tuple[Address, ...]:
        value = table.get(key, [])
        if not isinstance(value, list):
            raise self.fail(f"{key} must be a list of [pu, pid]")
        return tuple(self.address(v) for v in value)

    def tables(self, doc: Mapping[str, Any], key: str) -> list[dict[str, Any]]:
        value = doc.get(key, [])
        if not isinstance(value, list) or not all(isinstance(t, dict) for t in value):
            raise self.fail(f"[[{key}]] must be an array of tables")
        return value


def op_from_data(data: object, where: str = "op") -> Op:
    """Parse one op's TOML array (see the module docstring)."""
    w = _Where(where)
    if not isinstance(data, list) or not data or not isinstance(data[0], str):
        raise w.fail(f"an op is an array whose first item is its name, not {data!r}")
    name, args = data[0], data[1:]
    ints = [a for a in args if isinstance(a, int) and not isinstance(a, bool)]
    shapes = {"wait": 0, "fault": 0, "compute": 1, "sleep": 1, "alarm": 3}
    if name in shapes and len(args) == shapes[name] == len(ints):
        if name == "wait":
            return OpWait()
        if name == "fault":
            return OpFault()
        if name == "compute":
            return OpCompute(ints[0])
        if name == "sleep":
            return OpSleep(ints[0])
        return OpAlarm(ints[0], ints[1], ints[2])
    if name == "send" and len(args) == 3 and args[1:] == ints:
        dst: Target = args[0] if args[0] in ("self", "sender") else w.address(args[0])
        return OpSend(dst, args[1], args[2])
    if name == "io" and len(args) == 2 and isinstance(args[0], str) and len(ints) == 1:
        return OpIo(args[0], args[1])
    raise w.fail(f"malformed op {data!r}")


def parse_scenario(text: str) -> FuzzScenario:
    """Parse a fuzz scenario; ScenarioError (one line) when it is malformed."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"fuzz scenario is not valid TOML: {exc}") from None
    top = _Where("[kernel]")
    kernel = doc.get("kernel")
    if not isinstance(kernel, dict) or kernel.get("form") != FORM:
        raise top.fail(f'a fuzz scenario starts with [kernel] form = "{FORM}"')
    max_events = kernel.get("max_events")
    if max_events is not None:
        max_events = top.int_(kernel, "max_events")
    pus = []
    for i, t in enumerate(top.tables(doc, "pu")):
        w = _Where(f"[[pu]] #{i + 1}")
        devices = t.get("devices", [])
        if not isinstance(devices, list) or not all(d == ECHO_DEVICE for d in devices):
            raise w.fail(f'devices may only name "{ECHO_DEVICE}", not {devices!r}')
        costs = t.get("costs", {})
        if not isinstance(costs, dict) or not set(costs) <= set(_COST_FIELDS):
            raise w.fail(f"costs may set only {', '.join(_COST_FIELDS)}")
        pus.append(
            PuSpec(
                w.str_(t, "name"),
                w.int_(t, "pool_bytes", 2048),
                tuple(devices),
                tuple(sorted((k, w.int_(costs, k)) for k in costs)),
            )
        )
    links = []
    for i, t in enumerate(top.tables(doc, "link")):
        w = _Where(f"[[link]] #{i + 1}")
        links.append(
            LinkSpec(
                w.str_(t, "a"),
                w.str_(t, "b"),
                w.int_(t, "per_msg_us", 500),
                w.int_(t, "per_byte_us", 100),
            )
        )
    processes = []
    for i, t in enumerate(top.tables(doc, "process")):
        w = _Where(f"[[process]] #{i + 1}")
        raw_ops = t.get("ops", [])
        if not isinstance(raw_ops, list):
            raise w.fail("ops must be an array of ops")
        processes.append(
            ProcessSpec(
                w.str_(t, "pu"),
                w.int_(t, "pid"),
                w.str_(t, "name"),
                w.int_(t, "priority"),
                w.addresses(t, "children"),
                w.addresses(t, "servers"),
                tuple(op_from_data(o, f"{w.where} op {j + 1}") for j, o in enumerate(raw_ops)),
            )
        )
    jobs = []
    for i, t in enumerate(top.tables(doc, "job")):
        w = _Where(f"[[job]] #{i + 1}")
        hex_data = t.get("data", "00")
        try:
            data = bytes.fromhex(hex_data) if isinstance(hex_data, str) else None
        except ValueError:
            data = None
        if data is None or len(data) > 255:
            raise w.fail('data must be hex of at most 255 bytes, like "00" (the key 0: start)')
        jobs.append(JobSpec(w.int_(t, "t_us"), w.address(t.get("to")), data))
    return FuzzScenario(
        pus=tuple(pus),
        processes=tuple(processes),
        links=tuple(links),
        jobs=tuple(jobs),
        name=top.str_(kernel, "name", "fuzz"),
        until_us=top.int_(kernel, "until_us", DEFAULT_UNTIL_US),
        max_events=max_events,
    )


def check_buildable(scenario: FuzzScenario) -> None:
    """Raise ScenarioError when the kernel would refuse the machine (bad pid, PU, ...)."""
    try:
        build_machine(scenario)
    except (MachineError, ValueError, TypeError) as exc:
        raise ScenarioError(f"fuzz scenario {scenario.name!r}: {exc}") from None


def process_count(scenario: FuzzScenario) -> int:
    """How many processes the machine has (the size of a counterexample)."""
    return len(scenario.processes)


def total_ops(scenario: FuzzScenario) -> int:
    """How many instructions all programs hold together."""
    return sum(len(p.ops) for p in scenario.processes)


def addresses(scenario: FuzzScenario) -> Sequence[Address]:
    """Every process address, in declaration order."""
    return [p.address for p in scenario.processes]
