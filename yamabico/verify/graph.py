"""The process/message graph of a run, built with networkx, and its writers.

Nodes are processes ``"pu/pid"`` (PU, pid, name, priority, occupancy) plus one
``"pu/0"`` node per PU whose RCS sent messages (alarms, job commands, devices).
Edges of a :class:`networkx.MultiDiGraph` are keyed: ``"key=<k>"`` aggregates the
messages from one sender to one receiver with key ``k`` (``"key=none"`` for
empty messages), and ``"child"`` is a declared parent -> child relation.

Latency is from ``msg_send`` to ``msg_receive``. Its median is exact for up to
:data:`RESERVOIR` received messages per edge; beyond that it is the median of a
uniform reservoir sample of that size (deterministic: seeded per graph).
"""

from __future__ import annotations

import json
import os
import random
from collections.abc import Iterable
from pathlib import Path
from typing import Any, Final

import networkx as nx

from yamabico.errors import YamabicoError
from yamabico.outputs import atomic_path
from yamabico.trace.events import RUNNING, Event, Fault, MsgReceive, MsgSend, Proc, RunEnd, State

RESERVOIR: Final = 10_000  # latencies kept per edge for the median
SUFFIXES: Final = (".graphml", ".dot", ".json")


class GraphFormatError(YamabicoError):
    """The output path of a graph has a suffix no writer knows."""


def node_id(pu: str, pid: int) -> str:
    """The graph's name of the process (or RCS, pid 0) at ``(pu, pid)``."""
    return f"{pu}/{pid}"


class _Edge:
    __slots__ = ("bytes", "count", "lat_max", "lat_min", "received", "sample")

    def __init__(self) -> None:
        self.count = 0
        self.bytes = 0
        self.received = 0
        self.lat_min = 0
        self.lat_max = 0
        self.sample: list[int] = []


def _median(values: list[int]) -> float:
    ordered = sorted(values)
    n = len(ordered)
    mid = n // 2
    return float(ordered[mid]) if n % 2 else (ordered[mid - 1] + ordered[mid]) / 2


def build_graph(events: Iterable[Event]) -> nx.MultiDiGraph:
    """Build the process/message graph of a trace in one streaming pass."""
    rng = random.Random(0)
    nodes: dict[str, dict[str, Any]] = {}
    children: list[tuple[str, str]] = []
    edges: dict[tuple[str, str, str], _Edge] = {}
    open_msgs: dict[int, tuple[int, _Edge]] = {}
    run_since: dict[str, int] = {}
    run_us: dict[str, int] = {}
    t_first: int | None = None
    t_last = 0
    for ev in events:
        if t_first is None:
            t_first = ev.t
        t_last = ev.t
        if isinstance(ev, State):
            n = node_id(ev.pu, ev.pid)
            if ev.to == RUNNING:
                run_since[n] = ev.t
            elif ev.from_ == RUNNING and n in run_since:
                run_us[n] = run_us.get(n, 0) + ev.t - run_since.pop(n)
        elif isinstance(ev, MsgSend):
            src, dst = node_id(ev.src_pu, ev.src_pid), node_id(ev.dst_pu, ev.dst_pid)
            for pu, pid, n in ((ev.src_pu, ev.src_pid, src), (ev.dst_pu, ev.dst_pid, dst)):
                if n not in nodes:
                    nodes[n] = _rcs_node(pu, pid)
            key = "key=none" if ev.key is None else f"key={ev.key}"
            e = edges.get((src, dst, key))
            if e is None:
                e = edges[(src, dst, key)] = _Edge()
            e.count += 1
            e.bytes += ev.len
            open_msgs[ev.msg] = (ev.t, e)
        elif isinstance(ev, MsgReceive):
            sent = open_msgs.pop(ev.msg, None)
            if sent is not None:
                _add_latency(sent[1], ev.t - sent[0], rng)
        elif isinstance(ev, Proc):
            n = node_id(ev.pu, ev.pid)
            nodes[n] = {
                "kind": "process",
                "pu": ev.pu,
                "pid": ev.pid,
                "name": ev.name,
                "priority": ev.priority,
                "program": ev.program,
            }
            children.extend((n, node_id(pu, pid)) for pu, pid in ev.children)
        elif isinstance(ev, RunEnd):
            t_last = max(ev.t, ev.t_end)
        elif isinstance(ev, Fault):
            n = node_id(ev.pu, ev.pid)
            if n in run_since:
                run_us[n] = run_us.get(n, 0) + ev.t - run_since.pop(n)
    for n, since in run_since.items():
        run_us[n] = run_us.get(n, 0) + t_last - since
    duration = t_last - (t_first or 0)
    g = nx.MultiDiGraph(duration_us=duration)
    for n, attrs in nodes.items():
        if attrs["kind"] == "process":
            busy = run_us.get(n, 0)
            attrs["running_us"] = busy
            attrs["occupancy"] = busy / duration if duration > 0 else 0.0
        g.add_node(n, **attrs)
    for parent, child in children:
        if child not in g:
            pu, _, num = child.rpartition("/")
            g.add_node(child, kind="undeclared", pu=pu, pid=int(num), name="?")
        g.add_edge(parent, child, key="child", kind="child")
    for (src, dst, key), e in sorted(edges.items()):
        attrs = {
            "kind": "message",
            "count": e.count,
            "bytes": e.bytes,
            "received": e.received,
        }
        attrs["msg_key"] = -1 if key == "key=none" else int(key[4:])
        if e.received:
            attrs["latency_min_us"] = e.lat_min
            attrs["latency_median_us"] = _median(e.sample)
            attrs["latency_max_us"] = e.lat_max
        g.add_edge(src, dst, key=key, **attrs)
    return g


def _rcs_node(pu: str, pid: int) -> dict[str, Any]:
    if pid == 0:
        return {"kind": "rcs", "pu": pu, "pid": 0, "name": "RCS"}
    return {"kind": "undeclared", "pu": pu, "pid": pid, "name": "?"}


def _add_latency(e: _Edge, latency: int, rng: random.Random) -> None:
    if e.received == 0:
        e.lat_min = e.lat_max = latency
    else:
        e.lat_min = min(e.lat_min, latency)
        e.lat_max = max(e.lat_max, latency)
    e.received += 1
    if len(e.sample) < RESERVOIR:
        e.sample.append(latency)
    else:  # Algorithm R: each latency stays in the sample with probability RESERVOIR/n
        j = rng.randrange(e.received)
        if j < RESERVOIR:
            e.sample[j] = latency


def check_suffix(path: str | os.PathLike[str]) -> str:
    """The output format named by ``path``'s suffix; raise for an unknown one."""
    suffix = Path(path).suffix.lower()
    if suffix not in SUFFIXES:
        raise GraphFormatError(
            f"cannot write a graph to {os.fspath(path)!r}: use a .graphml, .dot or .json path"
        )
    return suffix


def write_graph(g: nx.MultiDiGraph, path: str | os.PathLike[str]) -> None:
    """Write ``g`` as GraphML, DOT or node-link JSON, by the suffix of ``path``."""
    suffix = check_suffix(path)
    # Through a temporary file beside ``path``: a failure leaves no half graph.
    with atomic_path(path) as tmp:
        if suffix == ".graphml":
            nx.write_graphml(g, os.fspath(tmp))
        elif suffix == ".dot":
            tmp.write_text(to_dot(g), encoding="utf-8")
        else:
            data = nx.node_link_data(g, edges="edges")
            tmp.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")


def _quote(value: object) -> str:
    text = str(value).replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{text}"'


def to_dot(g: nx.MultiDiGraph) -> str:
    """The graph in Graphviz DOT (a small writer: no pydot needed)."""
    lines = ["digraph yamabico {", "  node [shape=box];"]
    for n, attrs in g.nodes(data=True):
        label = f"{attrs.get('name', '?')}\n{n}"
        if "priority" in attrs:
            label += f" p={attrs['priority']}"
        if "occupancy" in attrs:
            label += f" {100 * attrs['occupancy']:.1f}%"
        fields = [f"label={_quote(label)}"]
        fields += [f"{k}={_quote(v)}" for k, v in sorted(attrs.items())]
        lines.append(f"  {_quote(n)} [{', '.join(fields)}];")
    for u, v, key, attrs in g.edges(keys=True, data=True):
        if attrs.get("kind") == "child":
            fields = ["style=dashed", 'label="child"']
        else:
            count = attrs.get("count", 0)
            fields = [f"label={_quote(f'{key} x{count}')}"]
        fields.append(f"key={_quote(key)}")
        fields += [f"{k}={_quote(a)}" for k, a in sorted(attrs.items())]
        lines.append(f"  {_quote(u)} -> {_quote(v)} [{', '.join(fields)}];")
    lines.append("}")
    return "\n".join(lines) + "\n"
