"""What a patient report draws for a network of any size: which vessels are drawn one by one, which go
into the territory summaries, and the coordinates the network map is drawn from.

A network of at most MAX_SHOWN vessels (the thesis patients, a TopCoW circle) is drawn whole. A larger
one (a whole-brain tree) is drawn by:

1. the named circle-of-Willis vessels: for each circle name (the TopCoW labels of io/labelmap.py,
   TOPCOW_LABELS, and the geometry stage's A1/A2/P1/P2 names, geometry/labels.py), the vessel nearest
   an inlet (in vessels passed), the larger of equals. A vessel's circle name is its name without a
   piece number (R-ICA-2 -> R-ICA) when that is one, else its label, so a territory-labelled tree's
   first branch (label R-MCA) stands for it;
2. the N_LARGEST largest by mean radius;
3. then up to PER_NAME vessels of each circle name, nearest an inlet first (the pieces of a label in
   pieces, a territory's next branches);

until MAX_SHOWN are chosen. The others appear in the territory summaries and the linked CSV tables.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..anatomy import TOPCOW_LABELS
from ..io.network_json import lps_matrix

MAX_SHOWN = 24
N_LARGEST = 8
PER_NAME = 3
#: circle-of-Willis names: TopCoW labels and the segment names the geometry stage gives
CIRCLE_NAMES = tuple(TOPCOW_LABELS.values()) + tuple(f"{s}-{seg}" for s in "RL" for seg in ("A1", "A2", "P1", "P2"))


@dataclass(frozen=True)
class VesselSelection:
    """shown: drawn one by one, in the network's order; named: the circle-of-Willis vessels among them
    (in a whole network every vessel with a circle name; in a larger one each circle name's first,
    step 1), which wave intensity and the metric figures show; summarised: the rest."""

    shown: tuple[str, ...]
    named: tuple[str, ...]
    summarised: tuple[str, ...]

    @property
    def is_whole(self) -> bool:
        return not self.summarised


def circle_name(name: str, label: str) -> str | None:
    """The circle-of-Willis name a vessel stands for, or None."""
    root = re.sub(r"-\d+$", "", name or "")
    if root in CIRCLE_NAMES:
        return root
    return label if label in CIRCLE_NAMES else None


def inlet_distance(case) -> dict[str, int]:
    """Vessel name -> the number of vessels between it and the nearest inlet (0: it starts at an inlet)."""
    inlets = [b.node for b in case.inlets]
    at_node: dict[str, list] = {}
    for v in case.network.vessels:
        at_node.setdefault(v.from_node, []).append(v)
        at_node.setdefault(v.to_node, []).append(v)
    depth: dict[str, int] = {}
    frontier = list(dict.fromkeys(inlets))
    seen = set(frontier)
    d = 0
    while frontier:
        nxt = []
        for node in frontier:
            for v in at_node.get(node, ()):
                if v.name not in depth:
                    depth[v.name] = d
                    for m in (v.from_node, v.to_node):
                        if m not in seen:
                            seen.add(m)
                            nxt.append(m)
        frontier = nxt
        d += 1
    far = d + 1
    return {v.name: depth.get(v.name, far) for v in case.network.vessels}


def select_vessels(case, *, max_shown: int = MAX_SHOWN, n_largest: int = N_LARGEST,
                   per_name: int = PER_NAME) -> VesselSelection:
    """The vessels a report draws one by one (module docstring)."""
    vessels = list(case.network.vessels)
    order = {v.name: i for i, v in enumerate(vessels)}
    cname = {v.name: circle_name(v.name, v.label) for v in vessels}
    if len(vessels) <= max_shown:
        names = tuple(v.name for v in vessels)
        return VesselSelection(shown=names, named=tuple(n for n in names if cname[n]), summarised=())
    depth = inlet_distance(case)
    radius = {v.name: 0.5 * (v.r_proximal_cm + v.r_distal_cm) for v in vessels}
    by_name: dict[str, list[str]] = {}
    for v in sorted(vessels, key=lambda v: (depth[v.name], -radius[v.name], order[v.name])):
        if cname[v.name]:
            by_name.setdefault(cname[v.name], []).append(v.name)
    firsts = [group[0] for group in by_name.values()]
    largest = [v.name for v in sorted(vessels, key=lambda v: (-radius[v.name], order[v.name]))][:n_largest]
    more = sorted((n for group in by_name.values() for n in group[1:per_name]),
                  key=lambda n: (depth[n], -radius[n], order[n]))
    chosen = list(dict.fromkeys(firsts + largest + more))[:max_shown]
    shown = tuple(sorted(chosen, key=order.get))
    return VesselSelection(shown=shown, named=tuple(n for n in shown if n in set(firsts)),
                           summarised=tuple(v.name for v in vessels if v.name not in set(shown)))


def node_points(network: dict | None) -> dict[str, np.ndarray]:
    """Node id -> its xyz_mm in LPS mm (lps_matrix), for the nodes that have one."""
    m = lps_matrix(network)
    out = {}
    for n in (network or {}).get("nodes", ()):
        p = _points([n.get("xyz_mm"), n.get("xyz_mm")])
        if p is not None:
            out[n["id"]] = m @ p[0]
    return out


def vessel_polylines(case, network: dict | None) -> tuple[dict[str, np.ndarray] | None, str]:
    """(vessel name -> (n, 3) points in LPS mm, source) for the network map: each vessel's `centerline_mm`
    where network.json carries it, else the straight line between its nodes' `xyz_mm`; (None, 'none') when
    some vessel of the case has neither (a vessel table), so the report draws the schematic instead.
    source: 'centerlines', 'nodes' or 'centerlines and nodes'."""
    if not network:
        return None, "none"
    by_name = {v["name"]: v for v in network.get("vessels", ())}
    xyz = {n["id"]: n.get("xyz_mm") for n in network.get("nodes", ())}
    lines, kinds = {}, set()
    for v in case.network.vessels:
        entry = by_name.get(v.name, {})
        cl = _points(entry.get("centerline_mm"))
        # the vessel's own nodes in network.json: the case's may be a merged junction's (short_vessels.py)
        ends = _points([xyz.get(entry.get("from", v.from_node)), xyz.get(entry.get("to", v.to_node))])
        if cl is not None:
            lines[v.name] = cl
            kinds.add("centerlines")
        elif ends is not None:
            lines[v.name] = ends
            kinds.add("nodes")
        else:
            return None, "none"
    m = lps_matrix(network)
    return {k: v @ m.T for k, v in lines.items()}, " and ".join(k for k in ("centerlines", "nodes") if k in kinds)


def merged_polylines(case, network: dict | None) -> dict[str, np.ndarray]:
    """The vessels the case merged into their junctions (case metadata `short_vessels`, action 'merged':
    short_vessels.py), which the solver did not simulate, as polylines from network.json (their
    centerline, else the straight line between their original nodes; LPS mm), so that the map still shows
    them."""
    if not network:
        return {}
    by_name = {v["name"]: v for v in network.get("vessels", ())}
    xyz = {n["id"]: n.get("xyz_mm") for n in network.get("nodes", ())}
    out = {}
    for m in case.metadata.get("short_vessels") or ():
        if m.get("action") != "merged":
            continue
        line = _points(by_name.get(m.get("name"), {}).get("centerline_mm"))
        if line is None:
            line = _points([xyz.get(m.get("from")), xyz.get(m.get("to"))])
        if line is not None:
            out[m["name"]] = line @ lps_matrix(network).T
    return out


def _points(value) -> np.ndarray | None:
    """value as an (n >= 2, 3) array of finite coordinates, else None (missing, ragged or not numbers)."""
    if value is None:
        return None
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None
    return a if a.ndim == 2 and a.shape[0] >= 2 and a.shape[1] == 3 and np.isfinite(a).all() else None
