"""Centerline paths -> vessel graph with junction nodes (branch splitting), loops allowed.

VMTK's own branch extractor groups the lines of one single-source run, so it can only give a tree.
Here any set of paths (several VMTK runs from different sources, or lines read from a file) is
merged into one graph by the same idea (the maximum-inscribed-sphere tube of the lines already
accepted): a path point closer to an accepted line than half the local radius is the same vessel;
a stretch of path that leaves every accepted tube by more than one radius is a new vessel. The new
vessel's ends are moved back to where the path last (first) ran within 0.15 radii of the accepted
line, which is where the centerlines part at a junction; there the accepted vessel is split and a
junction node is made. A stretch that leaves and comes back closes a loop.

Afterwards junctions closer than one radius are merged (a trifurcation is one node, not two) and
pass-through nodes joining exactly two vessels are removed.
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np
from scipy.spatial import cKDTree

from .centerlines import resample


@dataclass
class Edge:
    a: int
    b: int
    xyz: np.ndarray
    r: np.ndarray

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.diff(self.xyz, axis=0), axis=1).sum())

    def arc(self) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(self.xyz, axis=0), axis=1))])


class CenterlineGraph:
    IN = 0.5  # a point within IN * r of an accepted line is on it
    OUT = 1.0  # a stretch must leave by OUT * r somewhere to be a vessel
    PART = 0.15  # ends of a new vessel: last/first point within PART * r
    SNAP = 1.0  # junctions within SNAP * r of a node use the node

    def __init__(self):
        self.nodes: dict[int, np.ndarray] = {}
        self.ends: set[int] = set()  # nodes made at path ends (seeds)
        self.loose: set[int] = set()  # path starts of loop-closure runs (not vessel ends)
        self.merged_from: dict[int, tuple[int, int]] = {}  # edge made by joining two at a pass-through
        self.edges: dict[int, Edge] = {}
        self._nid = 0
        self._eid = 0

    # ---------------------------------------------------------------- building
    def _node(self, xyz, end=False) -> int:
        n = self._nid
        self._nid += 1
        self.nodes[n] = np.asarray(xyz, float).copy()
        if end:
            self.ends.add(n)
        return n

    def _edge(self, a, b, xyz, r) -> int:
        e = self._eid
        self._eid += 1
        self.edges[e] = Edge(a, b, np.asarray(xyz, float), np.asarray(r, float))
        return e

    def degree(self, n) -> int:
        return sum((e.a == n) + (e.b == n) for e in self.edges.values())

    def node_radius(self, n) -> float:
        """The junction's inscribed sphere: the largest inscribed-sphere radius of the vessels at node n."""
        rs = [float(e.r[0]) for e in self.edges.values() if e.a == n]
        rs += [float(e.r[-1]) for e in self.edges.values() if e.b == n]
        return max(rs, default=0.0)

    def _stack(self):
        P, R, E, K = [], [], [], []
        for eid, e in self.edges.items():
            P.append(e.xyz)
            R.append(e.r)
            E.append(np.full(len(e.xyz), eid))
            K.append(np.arange(len(e.xyz)))
        return np.vstack(P), np.concatenate(R), np.concatenate(E), np.concatenate(K)

    def _find_node_near(self, xyz, dist, junctions_only=False):
        best, bd = None, dist
        for n, p in self.nodes.items():
            if junctions_only and n in self.ends:
                continue
            d = np.linalg.norm(p - xyz)
            if d < bd:
                best, bd = n, d
        return best

    def attach(self, xyz, rloc) -> int:
        """Node at the accepted line nearest to xyz: an existing node if within SNAP r, else split."""
        n = self._find_node_near(xyz, self.SNAP * rloc, junctions_only=True)
        if n is not None:
            return n
        P, R, E, K = self._stack()
        i = int(np.argmin(np.linalg.norm(P - xyz, axis=1)))
        eid, k = int(E[i]), int(K[i])
        e = self.edges[eid]
        s = e.arc()
        if s[k] < 0.5 * self.SNAP * rloc:
            return e.a
        if s[-1] - s[k] < 0.5 * self.SNAP * rloc:
            return e.b
        m = self._node(e.xyz[k])
        del self.edges[eid]
        self._edge(e.a, m, e.xyz[:k + 1], e.r[:k + 1])
        self._edge(m, e.b, e.xyz[k:], e.r[k:])
        return m

    def add_path(self, xyz: np.ndarray, r: np.ndarray, *, loose_start: bool = False) -> None:
        xyz, r = np.asarray(xyz, float), np.asarray(r, float)
        if not self.edges:
            self._edge(self._node(xyz[0], end=True), self._node(xyz[-1], end=True), xyz, r)
            return
        P, R, _, _ = self._stack()
        d, nn = cKDTree(P).query(xyz)
        rloc = np.maximum(R[nn], r)
        rloc = np.maximum(rloc, 1e-6)
        rel = d / rloc
        inside = rel < self.IN
        n = len(xyz)
        runs = []
        j = 0
        while j < n:
            if inside[j]:
                j += 1
                continue
            j1 = j
            while j < n and not inside[j]:
                j += 1
            runs.append((j1, j))
        pending = []
        for j1, j2 in runs:
            if rel[j1:j2].max() < self.OUT:
                continue
            pending.append((j1, j2))
        for j1, j2 in pending:
            # start
            if j1 == 0:
                start_pos, i0 = None, 0
            else:
                i0 = j1 - 1
                while i0 > 0 and rel[i0] > self.PART and inside[i0]:
                    i0 -= 1
                start_pos = P[nn[i0]]
            if j2 == n:
                end_pos, i3 = None, n - 1
            else:
                i3 = j2
                while i3 < n - 1 and rel[i3] > self.PART and inside[i3]:
                    i3 += 1
                end_pos = P[nn[i3]]
            if start_pos is None:
                a = self._node(xyz[0], end=True)
                if loose_start:
                    self.loose.add(a)
            else:
                a = self.attach(start_pos, rloc[i0])
            if end_pos is None:
                b = self._node(xyz[-1], end=True)
            else:
                b = self.attach(end_pos, rloc[i3])
            if a == b:
                continue
            seg_xyz = xyz[i0:i3 + 1].copy()
            seg_r = r[i0:i3 + 1].copy()
            seg_xyz[0] = self.nodes[a]
            seg_xyz[-1] = self.nodes[b]
            if len(seg_xyz) < 2:
                continue
            self._edge(a, b, seg_xyz, seg_r)

    # ---------------------------------------------------------------- tidying
    def merge_close_junctions(self, protect=lambda e: False) -> None:
        changed = True
        while changed:
            changed = False
            for eid, e in list(self.edges.items()):
                if e.a in self.ends or e.b in self.ends or e.a == e.b:
                    continue
                if protect(e):
                    continue
                if e.length < self.SNAP * float(np.median(e.r)):
                    self._collapse(eid)
                    changed = True
                    break

    def _collapse(self, eid) -> None:
        e = self.edges.pop(eid)
        keep, gone = e.a, e.b
        pos = 0.5 * (self.nodes[keep] + self.nodes[gone])
        self.nodes[keep] = pos
        for f in self.edges.values():
            if f.a in (keep, gone):
                f.a = keep
                f.xyz = np.vstack([pos, f.xyz[1:]])
            if f.b in (keep, gone):
                f.b = keep
                f.xyz = np.vstack([f.xyz[:-1], pos])
        del self.nodes[gone]

    def remove_pass_through(self, keep=frozenset()) -> None:
        """Join the two vessels at a node of degree 2 (not a seed end, not in `keep`)."""
        changed = True
        while changed:
            changed = False
            for n in list(self.nodes):
                if n in self.ends or n in keep:
                    continue
                inc = [eid for eid, e in self.edges.items() if n in (e.a, e.b)]
                if len(inc) == 0:
                    del self.nodes[n]
                    changed = True
                    break
                if len(inc) != 2 or inc[0] == inc[1]:
                    continue
                e1, e2 = self.edges[inc[0]], self.edges[inc[1]]
                x1, r1 = (e1.xyz, e1.r) if e1.b == n else (e1.xyz[::-1], e1.r[::-1])
                o1 = e1.a if e1.b == n else e1.b
                x2, r2 = (e2.xyz, e2.r) if e2.a == n else (e2.xyz[::-1], e2.r[::-1])
                o2 = e2.b if e2.a == n else e2.a
                if o1 == o2 == n:
                    continue
                del self.edges[inc[0]], self.edges[inc[1]]
                new = self._edge(o1, o2, np.vstack([x1, x2[1:]]), np.concatenate([r1, r2[1:]]))
                self.merged_from[new] = (inc[0], inc[1])
                del self.nodes[n]
                changed = True
                break

    def drop_loose_stubs(self) -> None:
        """Remove the short stub a loop-closure seed leaves where its two runs part."""
        for n in list(self.loose):
            if n in self.nodes and self.degree(n) == 1:
                eid = next(i for i, e in self.edges.items() if n in (e.a, e.b))
                del self.edges[eid]
                del self.nodes[n]
                self.ends.discard(n)
            elif n in self.nodes:
                self.ends.discard(n)
        self.loose.clear()

    def inherit(self, values: dict) -> dict:
        """Carry per-edge values (e.g. labels) over to edges joined at pass-through nodes."""
        out = dict(values)
        for new in sorted(self.merged_from):
            a, b = self.merged_from[new]
            if new not in out and (a in out or b in out):
                out[new] = out.get(a, out.get(b))
        return {eid: out[eid] for eid in self.edges if eid in out}

    def split_edge_at(self, eid: int, k: int) -> int:
        e = self.edges.pop(eid)
        m = self._node(e.xyz[k])
        self._edge(e.a, m, e.xyz[:k + 1], e.r[:k + 1])
        self._edge(m, e.b, e.xyz[k:], e.r[k:])
        return m

    def cycle_rank(self) -> int:
        """Independent loops: E - V + C."""
        g = nx.MultiGraph()
        g.add_nodes_from(self.nodes)
        for e in self.edges.values():
            g.add_edge(e.a, e.b)
        return g.number_of_edges() - g.number_of_nodes() + nx.number_connected_components(g)

    def points(self):
        """All edge points with their radius: (P, R)."""
        P, R, _, _ = self._stack()
        return P, R


def build_graph(paths, ds: float) -> CenterlineGraph:
    """The graph of centerline paths (each resampled to step ds, mm), merged in the order given."""
    g = CenterlineGraph()
    for p in paths:
        xyz, r = resample(p.xyz, p.r, ds)
        if len(xyz) >= 2:
            g.add_path(xyz, r)
    return g
