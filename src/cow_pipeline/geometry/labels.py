"""Vessel labels: TopCoW classes per centerline point, split at label changes, anatomical names.

Names for the circle of Willis: R-ICA, R-MCA, R-A1 and R-A2 (the ACA label before and after the
AComm junction), AComm, R-PComm, R-P1 and R-P2 (the PCA before and after the PComm junction), BA,
and the same with L-; A2-3rd for label 15. A segment that has no comm junction keeps its label's
name (R-PCA without a PComm, R-ACA without an AComm); one that reaches its comm junction but not its
parent is distal (an absent A1: R-A2; a fetal PCA without P1: R-P2). A name that still spans
several vessels is numbered from the inlet side, over all separate systems of the label map (the
largest system first), so names stay unique: R-ICA-1, R-ICA-2, ... Without TopCoW labels vessels
are named V1, V2, ... in order of distance from the inlet, which is stable run to run.
"""

from __future__ import annotations

import networkx as nx
import numpy as np

from ..anatomy import TOPCOW_SEGMENTS
from .records import MeasuredVessel


def point_labels(lm, xyz: np.ndarray, min_run: int) -> np.ndarray:
    """Label per point with runs shorter than `min_run` points absorbed by their neighbours."""
    lab = lm.label_at(xyz)
    # absorb background and short runs
    changed = True
    while changed:
        changed = False
        runs = _runs(lab)
        if len(runs) <= 1:
            break
        for i, (a, b, v) in enumerate(runs):
            if v == 0 or b - a < min_run:
                left = runs[i - 1] if i > 0 else None
                right = runs[i + 1] if i + 1 < len(runs) else None
                cand = [c for c in (left, right) if c is not None]
                best = max(cand, key=lambda c: (c[2] != 0, c[1] - c[0]))
                if best[2] == v:
                    continue
                lab[a:b] = best[2]
                changed = True
                break
    return lab


def _runs(lab):
    out = []
    a = 0
    for i in range(1, len(lab) + 1):
        if i == len(lab) or lab[i] != lab[a]:
            out.append((a, i, int(lab[a])))
            a = i
    return out


def split_by_labels(graph, lm, ds: float, *, overflow: float = 3.0, protect=(8, 9, 10)) -> dict[int, int]:
    """Split graph edges where the TopCoW label changes; returns edge id -> label.

    Segmentations rarely put a label boundary exactly at the branch point: the ICA label often runs a
    few millimetres into the MCA and ACA, the PCA label into the PComm. A label run at an edge end that
    touches a junction (three or more vessels) and reaches less than `overflow` local radii beyond the
    junction's inscribed sphere (graph.node_radius) is given to its neighbour (never a communicating
    artery's run, `protect`: a short AComm is still the AComm); the remaining changes (e.g. PComm ->
    P2 of a fetal PCA, where there is no junction) become nodes.
    """
    labels: dict[int, int] = {}
    todo = sorted(graph.edges)
    while todo:
        eid = todo.pop(0)
        e = graph.edges[eid]
        min_run = max(3, int(round(max(1.0, float(np.median(e.r))) / ds)))
        lab = point_labels(lm, e.xyz, min_run)
        for _ in range(4):
            runs = _runs(lab)
            if len(runs) <= 1:
                break
            changed = False
            for end_i, node in ((0, e.a), (len(runs) - 1, e.b)):
                a, b, v = runs[end_i]
                seg_len = float(np.linalg.norm(np.diff(e.xyz[a:b + 1], axis=0), axis=1).sum())
                if (graph.degree(node) >= 3 and v not in protect
                        and seg_len < graph.node_radius(node) + overflow * float(np.median(e.r[a:b]))):
                    nb = runs[1] if end_i == 0 else runs[-2]
                    lab[a:b] = nb[2]
                    changed = True
                    break
            if not changed:
                break
        runs = _runs(lab)
        if len(runs) <= 1:
            labels[eid] = int(runs[0][2]) if runs else 0
            continue
        k = runs[1][0]
        graph.split_edge_at(eid, k)
        todo.extend(sorted(i for i in graph.edges if i not in labels and i not in todo))
    return labels


def topcow_names(vessels: list[MeasuredVessel]) -> None:
    """Set the name of every vessel from its TopCoW label (vessels with from_node, to_node, label, system,
    dist_mm): the ACA and PCA labels split into their segments at the communicating artery
    (anatomy.TOPCOW_SEGMENTS), every other label its own name, numbered where it spans several vessels."""
    by_label: dict[str, list[MeasuredVessel]] = {}
    for v in vessels:
        by_label.setdefault(v.label, []).append(v)

    def node_of(label_a, label_b):
        """Nodes shared by a vessel of label_a and one of label_b."""
        na = {n for v in by_label.get(label_a, []) for n in (v.from_node, v.to_node)}
        nb = {n for v in by_label.get(label_b, []) for n in (v.from_node, v.to_node)}
        return na & nb

    named = set()
    for seg_label, comm, start_label, p1, p2 in TOPCOW_SEGMENTS:
        segs = by_label.get(seg_label, [])
        if not segs:
            continue
        comm_nodes = node_of(seg_label, comm)
        start_nodes = node_of(seg_label, start_label)
        if comm_nodes and not start_nodes:
            _number(segs, p2)  # no first segment (e.g. absent A1, fetal PCA): all distal
        elif not comm_nodes or not start_nodes:
            _number(segs, seg_label)
        else:
            proximal = _between(segs, start_nodes, comm_nodes)
            _number([v for v in segs if id(v) in proximal], p1)
            _number([v for v in segs if id(v) not in proximal], p2)
        named.update(id(v) for v in segs)
    for label, vs in by_label.items():
        todo = [v for v in vs if id(v) not in named]
        if todo:
            _number(todo, label if label else "V")


def _between(segs: list[MeasuredVessel], start_nodes: set, comm_nodes: set) -> set[int]:
    """ids of the vessels on the shortest paths (vessel count) from a start node to a comm node."""
    g = nx.Graph()
    for v in segs:
        g.add_edge(v.from_node, v.to_node, v=v)
    proximal = set()
    for s in start_nodes:
        for c in comm_nodes:
            if s in g and c in g and nx.has_path(g, s, c):
                path = nx.shortest_path(g, s, c)
                for u, w in zip(path[:-1], path[1:]):
                    proximal.add(id(g.edges[u, w]["v"]))
    return proximal


def _number(vs: list[MeasuredVessel], base: str) -> None:
    vs.sort(key=lambda v: (v.system, v.dist_mm, v.from_node, v.to_node))
    if len(vs) == 1:
        vs[0].name = base
    else:
        for i, v in enumerate(vs, 1):
            v.name = f"{base}-{i}"
