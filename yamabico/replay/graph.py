"""``/rcs/graph``: the process/message graph in Rerun's graph view.

The graph is the verifier's (:func:`yamabico.verify.build_graph`, a networkx
``MultiDiGraph``): processes (and RCS, pid 0, where it sent messages) as nodes,
message flows aggregated per sender, receiver and key, and the declared
parent→child relation. Rerun draws one edge per node pair, so the keyed edges
of a pair become one edge; the node labels carry name, pid, priority and
occupancy. Nodes are grouped by PU: each PU's processes sit on a small circle
of their own, the PUs side by side, in the order the trace declares them.
"""

from __future__ import annotations

import math
from typing import Any, Final

import networkx as nx
import rerun as rr

from yamabico.replay.columns import Recorder

ENTITY: Final = "/rcs/graph"
#: Distance between PU groups and radius of a group, in graph-view units.
PU_SPACING: Final = 400.0
GROUP_RADIUS: Final = 120.0
PU_COLORS: Final = (
    (88, 166, 255),
    (63, 185, 80),
    (210, 153, 34),
    (188, 140, 255),
    (255, 123, 114),
    (118, 227, 234),
)


def node_label(attrs: dict[str, Any]) -> str:
    """What a node shows: ``brain/WALW (1) p10 12.5%``."""
    text = f"{attrs.get('pu', '?')}/{attrs.get('name', '?')} ({attrs.get('pid', '?')})"
    if "priority" in attrs:
        text += f" p{attrs['priority']}"
    if "occupancy" in attrs:
        text += f" {100.0 * float(attrs['occupancy']):.1f}%"
    return text


def log_graph(recorder: Recorder, g: nx.MultiDiGraph, pus: list[str]) -> tuple[int, int]:
    """Log the graph as static nodes and edges; returns ``(nodes, edges)``."""
    order = list(pus)
    members: dict[str, list[str]] = {}
    for n, attrs in g.nodes(data=True):
        pu = str(attrs.get("pu", "?"))
        if pu not in order:
            order.append(pu)
        members.setdefault(pu, []).append(str(n))
    ids: list[str] = []
    labels: list[str] = []
    colors: list[tuple[int, int, int]] = []
    positions: list[tuple[float, float]] = []
    for i, pu in enumerate(order):
        group = sorted(members.get(pu, []), key=lambda n: int(g.nodes[n].get("pid", 0)))
        cx = i * PU_SPACING
        for j, n in enumerate(group):
            angle = 2.0 * math.pi * j / max(len(group), 1)
            radius = GROUP_RADIUS if len(group) > 1 else 0.0
            ids.append(n)
            labels.append(node_label(g.nodes[n]))
            colors.append(PU_COLORS[i % len(PU_COLORS)])
            positions.append((cx + radius * math.cos(angle), radius * math.sin(angle)))
    pairs: list[tuple[str, str]] = []
    seen: set[tuple[str, str]] = set()
    for u, v in sorted((str(u), str(v)) for u, v, _ in g.edges(keys=True)):
        if (u, v) not in seen:
            seen.add((u, v))
            pairs.append((u, v))
    archetypes: list[Any] = [
        rr.GraphNodes(ids, labels=labels, colors=colors, positions=positions, show_labels=True)
    ]
    if pairs:
        archetypes.append(rr.GraphEdges(pairs, graph_type="directed"))
    if ids:
        recorder.log_static(ENTITY, *archetypes)
    return len(ids), len(pairs)
