"""A network's boundary ends, the facts every boundary rule starts from: where blood enters (inlet nodes),
the vessel and its radius at each end, and the separate systems a segmentation in pieces falls into."""

from __future__ import annotations

from ..errors import InputError


def inlet_nodes(network) -> list[str]:
    """The network's inlet nodes: boundary nodes (one vessel end) where their vessel starts. The geometry
    stage orients every vessel away from the inlets (docs/geometry.md), and hand-written tables run from
    the heart's side, so the from-node of a terminal vessel is where blood enters."""
    return [n for n, ends in network.incidence().items() if len(ends) == 1 and ends[0][1] == 0]


def boundary_nodes(network) -> list[str]:
    """Every node with one vessel end, in the network's order."""
    return [n for n, ends in network.incidence().items() if len(ends) == 1]


def end_vessel(network, node, *, src=None, field=None):
    """(vessel, end) of the single vessel end at a boundary node (end 0: the vessel starts there)."""
    ends = network.incidence().get(node, [])
    if len(ends) != 1:
        raise InputError(f"node '{node}' is not a boundary node (it has {len(ends)} vessel ends)", source=src,
                         field=field)
    (vi, e), = ends
    return network.vessels[vi], e


def end_radius_cm(network, node, *, src=None, field=None) -> float:
    """Undeformed radius of the single vessel end at a boundary node [cm]."""
    v, e = end_vessel(network, node, src=src, field=field)
    return float(v.r0_cm(v.length_cm if e == 1 else 0.0))


def systems(network) -> dict[str, int]:
    """node -> the index of its connected system (vessels joined at nodes), numbered in the network's order."""
    adj: dict[str, set] = {n: set() for n in network.nodes}
    for v in network.vessels:
        adj[v.from_node].add(v.to_node)
        adj[v.to_node].add(v.from_node)
    out: dict[str, int] = {}
    for start in adj:
        if start in out:
            continue
        k = len(set(out.values()))
        out[start], stack = k, [start]
        while stack:
            for m in adj[stack.pop()]:
                if m not in out:
                    out[m] = k
                    stack.append(m)
    return out
