"""The declared hierarchy of processes: parent -> child, from ``proc.children``.

"In our programming, a task is divided into one main process and several
subprocesses." "P is called a parent of P1_ and P1 a child of P." A child may
have several parents (FLW "can be called by any process and works under any
parent"); what cannot be is a process that is its own ancestor.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import networkx as nx

from yamabico.trace.events import Address
from yamabico.verify import invariants as inv

if TYPE_CHECKING:
    from yamabico.verify.checker import Checker


def declared_hierarchy(c: Checker) -> nx.DiGraph:
    """The parent -> child graph of the declared processes; nodes are ``(pu, pid)``."""
    g = nx.DiGraph()
    for unit in c.pus.values():
        for p in unit.procs.values():
            g.add_node((p.pu, p.pid), seq=p.seq)
    for unit in c.pus.values():
        for p in unit.procs.values():
            for child in p.children:
                g.add_edge((p.pu, p.pid), child)
    return g


def _name(a: Address) -> str:
    return f"{a[0]}/{a[1]}"


def acyclic(c: Checker) -> bool:
    """True when no declared process is its own ancestor (a depth-first search, no graph).

    The common answer, found without building the networkx graph that ``check`` needs
    only to name the cycles of a hierarchy that has some.
    """
    children = {(p.pu, p.pid): p.children for u in c.pus.values() for p in u.procs.values()}
    done: set[Address] = set()
    for root in children:
        if root in done:
            continue
        path = {root}
        stack = [(root, iter(children[root]))]
        while stack:
            node, rest = stack[-1]
            for child in rest:
                if child in path:
                    return False
                if child not in done and child in children:
                    path.add(child)
                    stack.append((child, iter(children[child])))
                    break
            else:
                stack.pop()
                path.discard(node)
                done.add(node)
    return True


def check(c: Checker) -> None:
    """Report one violation per strongly connected knot of the hierarchy (a cycle)."""
    if acyclic(c):
        return
    g = declared_hierarchy(c)
    knots: list[tuple[int, list[Address]]] = []
    for component in nx.strongly_connected_components(g):
        nodes = sorted(component)
        if len(nodes) == 1 and not g.has_edge(nodes[0], nodes[0]):
            continue
        cycle = [u for u, _ in nx.find_cycle(g.subgraph(nodes), source=nodes[0])]
        # The cycle is closed by the last of its processes to be declared.
        seq = max(int(g.nodes[a].get("seq", -1)) for a in cycle)
        knots.append((seq, cycle))
    t0 = c.t_first or 0
    for seq, cycle in sorted(knots):
        closer = max(cycle, key=lambda a: int(g.nodes[a].get("seq", -1)))
        loop = " -> ".join(_name(a) for a in [*cycle, cycle[0]])
        c.fail(
            inv.HIERARCHY_ACYCLIC,
            seq,
            t0,
            closer[0],
            closer[1],
            f"the declared parent -> child relation has a cycle: {loop}",
        )
