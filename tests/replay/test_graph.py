"""``/rcs/graph``: the verifier's networkx graph as Rerun graph nodes and edges."""

from __future__ import annotations

from pathlib import Path

import rerun as rr

from tests.replay.helpers import kernel_events, read_rrd, replay_to
from yamabico.replay.graph import GROUP_RADIUS, PU_SPACING, node_label
from yamabico.verify import build_graph


def test_the_graph_has_the_verifiers_nodes_and_one_edge_per_pair(tmp_path: Path) -> None:
    events = kernel_events(until_us=20_000)
    g = build_graph(events)
    path = tmp_path / "graph.rrd"
    result = replay_to(path, events, check=False)
    static = read_rrd(path).static["/rcs/graph"]
    ids = static["GraphNodes:node_ids"]
    assert sorted(ids) == sorted(g.nodes)
    pairs = sorted({(str(u), str(v)) for u, v, _ in g.edges(keys=True)})
    assert sorted((e["first"], e["second"]) for e in static["GraphEdges:edges"]) == pairs
    assert static["GraphEdges:graph_type"] == [rr.components.GraphType.Directed.value]
    assert (result.nodes, result.edges) == (len(ids), len(pairs))
    labels = dict(zip(ids, static["GraphNodes:labels"], strict=True))
    assert labels["brain/1"] == node_label(g.nodes["brain/1"])
    assert labels["brain/1"].startswith("brain/WALW (1) p20 ")
    assert labels["brain/0"] == "brain/RCS (0)"  # the job command's sender


def test_nodes_are_grouped_by_pu(tmp_path: Path) -> None:
    path = tmp_path / "graph.rrd"
    replay_to(path, kernel_events(until_us=20_000), check=False)
    static = read_rrd(path).static["/rcs/graph"]
    xs = dict(zip(static["GraphNodes:node_ids"], static["GraphNodes:positions"], strict=True))
    for node, (x, _) in xs.items():
        centre = 0.0 if node.startswith("brain/") else PU_SPACING
        assert abs(x - centre) <= GROUP_RADIUS + 1e-3
