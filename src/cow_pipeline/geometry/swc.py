"""SWC tree (a whole-brain arterial tree, BraVa) -> the geometry stage's MeasuredNetwork (records.py).

The tree's own topology is used as it is (nothing is merged by proximity):

* **Duplicated points.** A point at the coordinates of its parent (BraVa's raw export starts a child
  branch with a copy of its branch point) is collapsed into the parent; its radius is kept as the
  child branch's radius at its start.
* **Vessels** are the runs of points between branch points and ends (a root with two children, where
  the tracing started in the middle of a trunk, is a point inside a vessel, not a node).
* **Territory codes.** The six non-zero `type` codes are mapped to R-/L-ACA, MCA, PCA from the
  points' centroids (`territory_codes`, docs/geometry.md "SWC"); a vessel's code is the most common
  code of its interior points (a branch point carries the code of the subtree that starts there).
* **Inlets** (`find_inlets`): the root trunk's end and every other end on code 0 that is large
  (its vessel's radius at least `TRUNK_RADIUS_FRACTION` of the root trunk's) and points inferiorly
  (its last `TRUNK_DIRECTION_MM` within 60 degrees of the inferior direction); or the points of
  patient.yaml `geometry_options.inlets`, each to its nearest end. Vessels are oriented away from
  the nearest inlet (path length), as the other inputs.
* **Labels and names**: codes 2..7 -> the territory's name (anatomy.TERRITORIES), the inlet trunks
  R-ICA / L-ICA / BA (the most medial of three or more is the basilar), other code-0 vessels "CoW";
  names are the label, numbered from the inlet where a label has several vessels (R-MCA-1, ...).
* **Radii** (`fit_taper`): BraVa's radii are quantised (BG0003: multiples of 0.31 mm, half its
  0.62 mm voxel; BG0002: runs of one averaged value), so a per-point profile jumps by a whole step
  (0.31 -> 0.62 mm is a factor 2). The taper r(x) = r_p exp(-k x) (thesis eq. 2.11) is fitted to
  ln r against arc length by weighted least squares with Huber weights; the weights are each
  point's share of the arc length times r^2 (a rounding error of fixed size in r is an error of
  size 1/r in ln r). r_proximal and r_distal are the fit at x = 0 and x = L; a vessel with fewer than
  `MIN_FIT_SAMPLES` radii, or whose radii cover less than half of it, gets their median and k = 0.
  Branch points' radii are not used (the junction region, as for the other inputs).
* **Radius QC** (radius_qc.py) compares quantities that do not follow the steps: `r_median_mm` is
  the fitted profile's median (its value at L/2); each radius is known to +-q/2 only (q the tree's
  radius resolution, `radius_step`), so the profile spread is the one the radii prove,
  (p95 - q/2) / (p5 + q/2), and radius_qc compares radii with that resolution.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import networkx as nx
import numpy as np

from ..anatomy import TERRITORIES
from ..anatomy.variant import UNNAMED_CIRCLE_LABEL
from ..errors import InputError
from ..io.swc import SwcTree
from .radius_qc import check as check_radii
from .measure import FIT_FRACTION, arc_length
from .records import INLET, JUNCTION, OUTLET, MeasuredNetwork, MeasuredVessel, NetworkNode

#: an end is an inflow trunk if its vessel's robust radius is at least this fraction of the root trunk's
#: (BraVa: the basilar 0.64-0.67, the other ICA 0.95-1.00; every other code-0 end at most 0.32)
TRUNK_RADIUS_FRACTION = 0.4
#: ... and its last TRUNK_DIRECTION_MM point within 60 degrees of the inferior direction (cos >= 0.5)
TRUNK_INFERIOR_COS = 0.5
TRUNK_DIRECTION_MM = 5.0
#: fewer radii than this along a vessel: no taper fit, their median
MIN_FIT_SAMPLES = 4
#: points closer than this to their parent are copies of it (BraVa's raw export)
DUPLICATE_MM = 1e-3
#: Huber's constant (95 % efficiency for normal errors)
HUBER_C = 1.345
#: the label of the other code-0 vessels (the circle and the cerebellar branches): no segment names, which the
#: circle's variant (anatomy/variant.py) must know to leave absences unassessed
CODE0_LABEL = UNNAMED_CIRCLE_LABEL


@dataclass
class Chain:
    """One vessel of the tree: `pts` point indices from one node to the other (duplicates removed),
    `samples` (position along `pts` in mm, radius) of its own radii."""

    pts: list[int]
    samples: list[tuple[float, float]] = field(default_factory=list)
    code: int = 0


@dataclass
class TaperFit:
    r_proximal_mm: float
    r_distal_mm: float
    k_per_mm: float
    kind: str  # "fit" or "median"


# ---------------------------------------------------------------------------- topology
def chains_of(tree: SwcTree) -> tuple[list[Chain], dict[int, int]]:
    """The vessels of the tree and each node's degree (point index -> number of vessels there).
    Points are in the file's order, but parents need not precede children."""
    n = len(tree.ids)
    par, xyz = tree.parent, tree.xyz
    dup = np.zeros(n, dtype=bool)
    has_par = par >= 0
    dup[has_par] = np.linalg.norm(xyz[has_par] - xyz[par[has_par]], axis=1) < DUPLICATE_MM
    rep = np.arange(n)

    def rep_of(i):
        j = i
        while dup[j]:
            j = int(par[j])
        return j

    for i in np.flatnonzero(dup):
        rep[i] = rep_of(i)
    adj: dict[int, list[int]] = {}
    start_r: dict[tuple[int, int], list[float]] = {}  # (node, first point) -> radii of the copies between
    for i in range(n):
        if par[i] < 0 or dup[i]:
            continue
        a = int(rep[par[i]])
        adj.setdefault(a, []).append(i)
        adj.setdefault(i, []).append(a)
        j = int(par[i])
        while dup[j]:  # the copies of the branch point on the way to i carry i's branch radius at its start
            start_r.setdefault((a, i), []).append(float(tree.radius[j]))
            j = int(par[j])
    if not adj:
        raise InputError(f"the tree has {n} point(s) at one place; a network needs at least two distinct points",
                         source=tree.source)
    deg = {k: len(v) for k, v in adj.items()}
    nodes = [k for k in adj if deg[k] != 2]
    if not nodes:  # cannot happen in a tree (it has leaves); kept for safety
        raise InputError("the tree has no ends", source=tree.source)
    done: set[tuple[int, int]] = set()
    chains = []
    for a in nodes:
        for b in adj[a]:
            if (a, b) in done:
                continue
            pts = [a, b]
            prev, cur = a, b
            while deg[cur] == 2:
                nxt = adj[cur][0] if adj[cur][0] != prev else adj[cur][1]
                prev, cur = cur, nxt
                pts.append(cur)
            done.add((a, b))
            done.add((pts[-1], pts[-2]))
            chains.append(_samples(tree, pts, deg, start_r, rep))
    return chains, deg


def _samples(tree: SwcTree, pts: list[int], deg: dict[int, int], start_r, rep) -> Chain:
    s = arc_length(tree.xyz[pts])
    smp = []
    for k, p in enumerate(pts):
        # a branch point's radius is measured in the junction, where several vessels meet: not this vessel's
        if deg[p] <= 2:
            smp.append((float(s[k]), float(tree.radius[p])))
    for k in range(len(pts) - 1):
        for a, b, pos in ((pts[k], pts[k + 1], s[k]), (pts[k + 1], pts[k], s[k + 1])):
            for rr in start_r.get((a, b), ()):
                smp.append((float(pos), rr))
    smp.sort()
    interior = [int(tree.types[p]) for p in pts[1:-1]]
    if interior:
        vals, counts = np.unique(interior, return_counts=True)
        code = int(vals[np.argmax(counts)])
    else:  # two points: a leaf carries its own code; a branch point the code of the subtree that starts
        # there, so between two branch points the vessel has the code of the one nearer the root
        a, b = pts[0], pts[-1]
        if deg[a] == 1 or deg[b] == 1:
            code = int(tree.types[a if deg[a] == 1 else b])
        else:
            upper = a if tree.parent[b] >= 0 and rep[tree.parent[b]] == a else b
            code = int(tree.types[upper])
    return Chain(pts=pts, samples=smp, code=code)


# ---------------------------------------------------------------------------- radii
def radius_step(radii: np.ndarray, xyz: np.ndarray | None = None) -> float:
    """The radius resolution q of a tree (mm; 0 for continuous radii). Each radius is then known to
    +-q/2 only.

    * The smallest radius, when at least 80 % of the radii are whole multiples of it (BraVa BG0003:
      0.31 mm, half its 0.62 mm voxel; 97 % of its radii).
    * Else the smallest radius, when at least 80 % of the coordinates (those under 100 mm, written to
      0.01 mm) lie on the lattice of that step within 0.006 mm (random values would in 4 % of cases):
      the tree was traced on a grid of that step, and a radius measured in that image is not resolved
      more finely, whatever its decimals (BG0002: every coordinate on the 0.31 mm lattice, radii
      averaged over runs of points).
    * Else the smallest difference between two distinct radii, when it is at least 5 % of the median
      radius (a step, not rounding noise) and 80 % of the radii are its multiples (radii that never
      reach the lowest step, e.g. 1.24, 1.55, 1.86, 2.17 mm).
    * Else 0."""
    r = np.asarray(radii, float)

    def on_lattice(v, q):
        m = v / q
        return float(np.mean(np.abs(m - np.round(m)) < 0.02)) >= 0.8

    q0 = float(r.min())
    if on_lattice(r, q0):
        return q0
    if xyz is not None:
        c = np.asarray(xyz, float).ravel()
        c = c[np.abs(c) < 100.0]
        if c.size and np.mean(np.abs(c / q0 - np.round(c / q0)) * q0 < 0.006) >= 0.8:
            return q0
    u = np.unique(np.round(r, 6))
    if u.size > 1:
        gap = float(np.min(np.diff(u)))
        if gap >= 0.05 * float(np.median(r)) and on_lattice(r, gap):
            return gap
    return 0.0


def _weights(x: np.ndarray) -> np.ndarray:
    """Each sample's share of the arc length its samples cover (trapezoid); equal if they coincide."""
    if x.size < 2 or np.ptp(x) <= 0:
        return np.ones_like(x)
    mid = np.concatenate([[x[0]], 0.5 * (x[1:] + x[:-1]), [x[-1]]])
    w = np.diff(mid)
    return np.maximum(w, 1e-3 * np.ptp(x))


def _huber_scale(e: np.ndarray, w0: np.ndarray) -> float:
    """1.4826 x the weighted median of |e| (the MAD of normal errors)."""
    order = np.argsort(np.abs(e))
    cw = np.cumsum(w0[order])
    return 1.4826 * float(np.abs(e)[order][min(np.searchsorted(cw, 0.5 * cw[-1]), len(e) - 1)])


def _huber_mean(r: np.ndarray, w0: np.ndarray) -> float:
    rc = float(np.median(r))
    for _ in range(6):
        e = r - rc
        s = _huber_scale(e, w0)
        hub = np.ones_like(e) if s <= 0 else np.minimum(1.0, HUBER_C * s / np.maximum(np.abs(e), 1e-12))
        rc = float(np.sum(w0 * hub * r) / np.sum(w0 * hub))
    return rc


def fit_taper(x, r, length_mm: float, resolution_mm: float = 0.0) -> TaperFit:
    """r(x) = r_p exp(-k x) fitted to ln r over the samples (x mm from the vessel's start, r mm).

    Weighted least squares of ln r = ln r_p - k x with weights w_i = (arc-length share) * r_i^2 (a
    rounding error of fixed size in r is an error of size 1/r in ln r), then Huber iterations
    (weights times min(1, c s / |e_i|), e_i = r_i - r_fit(x_i), s = 1.4826 * weighted median |e|).
    Radii in steps of q (resolution_mm) that all lie within one step of each other allow a constant
    radius: k = 0 and the Huber mean moved into [max - q/2, min + q/2] ("constant"). A slope within two
    standard errors of zero is no resolved taper either (quantised radii that alternate
    between two steps give one of either sign), nor is a widening one: the vessel gets the Huber mean
    radius and k = 0 ("constant"). The standard error counts the rounding: radii given in steps of q (resolution_mm)
    scatter by at least q / sqrt 12 about the true profile (uniform rounding error), however well a few
    of them line up. Fewer than MIN_FIT_SAMPLES samples, or samples over less than FIT_FRACTION of the
    vessel (a slope would be extrapolated over more than its own span): the median, k = 0 ("median")."""
    x = np.asarray(x, float)
    r = np.asarray(r, float)
    if x.size == 0:
        raise ValueError("no radius samples")
    if x.size < MIN_FIT_SAMPLES or np.ptp(x) < FIT_FRACTION * length_mm:
        rm = float(np.median(r))
        return TaperFit(rm, rm, 0.0, "median")
    w0 = _weights(x)
    w0 = w0 / w0.mean()
    if resolution_mm > 0 and np.ptp(r) <= resolution_mm * (1 + 1e-6):
        # every radius within one step of the others: a constant radius explains them all, no taper is
        # resolved; the radius is their Huber mean moved into [max - q/2, min + q/2], the radii every
        # rounded value allows (0.465 mm for a mix of 0.31 and 0.62)
        rc = _huber_mean(r, w0)
        rc = float(np.clip(rc, r.max() - resolution_mm / 2, r.min() + resolution_mm / 2))
        return TaperFit(rc, rc, 0.0, "constant")
    lr = np.log(r)
    A = np.column_stack([np.ones_like(x), x - x.mean()])
    w = w0 * r ** 2
    coef = np.zeros(2)
    for _ in range(6):
        sw = np.sqrt(w)
        coef, *_ = np.linalg.lstsq(A * sw[:, None], lr * sw, rcond=None)
        fit = np.exp(A @ coef)
        e = r - fit
        s = _huber_scale(e, w0)
        hub = np.ones_like(e) if s <= 0 else np.minimum(1.0, HUBER_C * s / np.maximum(np.abs(e), 1e-12))
        w = w0 * fit ** 2 * hub
    # standard error of the slope: sigma^2 (A^T W A)^-1 with sigma^2 from the weighted residuals of ln r
    res_l = lr - A @ coef
    sigma2 = max(float(np.sum(w * res_l ** 2) / max(x.size - 2, 1)), resolution_mm ** 2 / 12.0)
    cov = sigma2 * np.linalg.inv(A.T @ (A * w[:, None]))
    se = float(np.sqrt(max(cov[1, 1], 0.0)))
    if abs(coef[1]) <= 2.0 * se or coef[1] > 0:
        # no resolved taper, or one that widens downstream: arteries narrow from branch to branch (each
        # daughter of a bifurcation is narrower than its parent, Murray's law), and a widening fitted to a
        # few quantised radii is the rounding's, not the vessel's (BG0003 R-PCA-15: 0.31 / 0.62 mm steps
        # read as 0.21 -> 0.77 mm over 17 mm)
        rc = _huber_mean(r, w0)
        return TaperFit(rc, rc, 0.0, "constant")
    b0 = coef[0] - coef[1] * x.mean()
    return TaperFit(float(np.exp(b0)), float(np.exp(b0 + coef[1] * length_mm)), float(-coef[1]), "fit")


# ---------------------------------------------------------------------------- frame and territories
@dataclass
class Frame:
    """Anatomical directions of the file's frame (unit vectors in file coordinates) and the midline
    point; `codes` maps each territory code to its territory name; `table` rows (code, territory,
    centroid, points, length mm) for the docs and the log."""

    superior: np.ndarray
    anterior: np.ndarray
    right: np.ndarray
    midline: np.ndarray
    codes: dict[int, str]
    table: list[tuple]


def territory_codes(tree: SwcTree, chains: list[Chain], res: MeasuredNetwork | None = None) -> Frame | None:
    """Which code is which territory, from the coordinates alone (docs/geometry.md "SWC").

    superior = from the centroid of the code-0 points (the trunks and the circle, at the base of the
    brain) to the centroid of all territory points; MCA = the two codes with the longest vessels
    (Wright et al. 2013: PCA : ACA : MCA length about 1 : 2 : 4); of the other four, ACA = the two more
    superior (the ACA territory reaches the vertex, the PCA's is occipital and inferior temporal), PCA
    the other two; anterior = from the PCA pair towards the ACA pair (perpendicular to superior);
    right = anterior x superior, the right-handed rule every patient frame (RAS, LPS) obeys; in each
    pair the code further to the right is R-. None (and a warning) without exactly six codes besides 0."""
    types = tree.types
    codes = sorted(int(c) for c in np.unique(types) if c != 0)
    if len(codes) != 6 or not np.any(types == 0):
        if res is not None:
            res.warn(f"{tree.source}: type codes {sorted(int(c) for c in np.unique(types))}: a BraVa tree has "
                       "code 0 (trunks and circle) and six territory codes; no territory labels are given")
        return None
    cen = {c: tree.xyz[types == c].mean(axis=0) for c in codes}
    length = {c: 0.0 for c in codes}
    for ch in chains:
        if ch.code in length:
            length[ch.code] += float(arc_length(tree.xyz[ch.pts])[-1])
    c0 = tree.xyz[types == 0].mean(axis=0)
    sup = tree.xyz[types != 0].mean(axis=0) - c0
    sup /= np.linalg.norm(sup)
    mca = sorted(codes, key=lambda c: -length[c])[:2]
    rest = sorted((c for c in codes if c not in mca), key=lambda c: -float(cen[c] @ sup))
    aca, pca = rest[:2], rest[2:]
    ant = 0.5 * (cen[aca[0]] + cen[aca[1]]) - 0.5 * (cen[pca[0]] + cen[pca[1]])
    ant -= (ant @ sup) * sup
    ant /= np.linalg.norm(ant)
    right = np.cross(ant, sup)
    midline = 0.5 * (cen[mca[0]] + cen[mca[1]])
    names = {}
    for pair, terr in ((mca, "MCA"), (aca, "ACA"), (pca, "PCA")):
        a, b = sorted(pair, key=lambda c: -float((cen[c] - midline) @ right))
        names[a], names[b] = f"R-{terr}", f"L-{terr}"
    assert set(names.values()) == set(TERRITORIES)
    table = [(c, names[c], tuple(float(v) for v in cen[c]), int(np.sum(types == c)), length[c]) for c in codes]
    return Frame(superior=sup, anterior=ant, right=right, midline=midline, codes=names, table=table)


# ---------------------------------------------------------------------------- inlets
def _end_direction(tree, ch: Chain, end: int) -> np.ndarray:
    """Unit direction the vessel points in at `end`: from the point TRUNK_DIRECTION_MM before it."""
    pts = ch.pts if ch.pts[-1] == end else ch.pts[::-1]
    s = arc_length(tree.xyz[pts])
    k = int(np.searchsorted(s, s[-1] - TRUNK_DIRECTION_MM, side="right")) - 1
    d = tree.xyz[pts[-1]] - tree.xyz[pts[max(k, 0)]]
    return d / (np.linalg.norm(d) or 1.0)


def _robust_radius(ch: Chain) -> float:
    return float(np.median([r for _, r in ch.samples])) if ch.samples else float("nan")


def find_inlets(tree: SwcTree, chains, deg, frame: Frame | None, cfg_inlets, source: str) -> tuple[list[int], dict]:
    """Inlet end nodes (point indices) and, per end, why (for the log)."""
    ends = [k for k, d in deg.items() if d == 1]
    end_chain = {c.pts[0]: c for c in chains if deg[c.pts[0]] == 1}
    end_chain.update({c.pts[-1]: c for c in chains if deg[c.pts[-1]] == 1})
    if cfg_inlets and not all(isinstance(w, str) for w in cfg_inlets):
        out = []
        for i, want in enumerate(cfg_inlets):
            if isinstance(want, str) or not (isinstance(want, (list, tuple)) and len(want) == 3 and all(
                    isinstance(c, (int, float)) and not isinstance(c, bool) for c in want)):
                raise InputError(f"inlet {want!r}: an SWC tree takes inlets as [x, y, z] points in the file's "
                                 "coordinates (mm), each moved to its nearest end, or as trunk labels (R-ICA, L-ICA, "
                                 "BA) choosing among the automatic inlets, not both; without `inlets` the root trunk "
                                 "and the large inferior code-0 ends are the inlets", source=source,
                                 field=f"geometry_options.inlets[{i}]")
            p = np.asarray(want, float)
            e = min(ends, key=lambda k: float(np.linalg.norm(tree.xyz[k] - p)))
            if e in out:
                j = out.index(e)
                raise InputError(f"inlets {cfg_inlets[j]!r} and {want!r} are both nearest to the end at "
                                 f"{[round(float(c), 2) for c in tree.xyz[e]]} (id {tree.ids[e]}); give one point "
                                 "per inflow end", source=source, field=f"geometry_options.inlets[{i}]")
            out.append(e)
        return out, {e: "patient.yaml" for e in out}
    root = tree.root
    why: dict[int, str] = {}
    root_chain = None
    if deg[root] == 1:
        why[root] = "root"
        root_chain = end_chain[root]
    else:
        # the tracing started inside a trunk: the root's own trunk ends in the unbranched run from it
        for c in chains:
            if root in c.pts[1:-1]:
                root_chain = c
                leaves = [e for e in (c.pts[0], c.pts[-1]) if deg[e] == 1]
                if leaves:  # (both, only in a tree of one vessel: the end nearer the root)
                    k = c.pts.index(root)
                    e = min(leaves, key=lambda e: float(arc_length(tree.xyz[c.pts[:k + 1] if e == c.pts[0]
                                                                            else c.pts[k:]])[-1]))
                    why[e] = "root trunk"
    r_ref = _robust_radius(root_chain) if root_chain is not None else max(_robust_radius(c) for c in chains)
    inferior = -frame.superior if frame is not None else None
    for e in ends:
        ch = end_chain[e]
        if e in why or int(tree.types[e]) != 0 or ch.code != 0 or inferior is None:
            continue
        r_e = _robust_radius(ch)
        cos = float(_end_direction(tree, ch, e) @ inferior)
        if r_e >= TRUNK_RADIUS_FRACTION * r_ref and cos >= TRUNK_INFERIOR_COS:
            why[e] = f"trunk end (r {r_e:.2f} mm = {r_e / r_ref:.2f} of the root trunk's, cos to inferior {cos:.2f})"
    if not why:  # no code 0 and a root inside a branch: the root's side with the largest end
        e = max(ends, key=lambda k: _robust_radius(end_chain[k]))
        why[e] = "largest end"
    return list(why), why


def _inlet_labels(tree, inlets, end_chain, frame: Frame | None) -> dict[int, str]:
    """R-ICA / L-ICA / BA for the inlet ends: the most medial of three or more (or the more medial
    of two on one side) is the basilar; the others by side. The side is that of the trunk vessel's
    mean point (lateral offset from the midline between the MCA centroids)."""
    if frame is None:
        return {}
    off = {e: float((tree.xyz[end_chain[e].pts].mean(axis=0) - frame.midline) @ frame.right) for e in inlets}
    ba = None
    if len(inlets) >= 3:
        ba = min(inlets, key=lambda e: abs(off[e]))
    elif len(inlets) == 2 and np.sign(off[inlets[0]]) == np.sign(off[inlets[1]]):
        ba = min(inlets, key=lambda e: abs(off[e]))
    return {e: ("BA" if e == ba else ("R-ICA" if off[e] >= 0 else "L-ICA")) for e in inlets}


# ---------------------------------------------------------------------------- entry point
def from_swc(tree: SwcTree, *, cfg=None) -> MeasuredNetwork:
    """SWC tree -> MeasuredNetwork (nodes, vessels with measures, names, radius QC)."""
    cfg = cfg or {}
    source = tree.source
    res = MeasuredNetwork()
    t0 = time.perf_counter()
    chains, deg = chains_of(tree)
    frame = territory_codes(tree, chains, res)
    inlets, why = find_inlets(tree, chains, deg, frame, cfg.get("inlets"), source)
    end_chain = {c.pts[0]: c for c in chains if deg[c.pts[0]] == 1}
    end_chain.update({c.pts[-1]: c for c in chains if deg[c.pts[-1]] == 1})
    trunk_label = _inlet_labels(tree, inlets, end_chain, frame)
    inlets, trunk_label = _wanted_trunks(cfg.get("inlets"), inlets, trunk_label, source)
    g = nx.Graph()
    for i, c in enumerate(chains):
        g.add_edge(c.pts[0], c.pts[-1], weight=float(arc_length(tree.xyz[c.pts])[-1]), chain=i)
    dist = nx.multi_source_dijkstra_path_length(g, inlets)
    order = sorted(g.nodes, key=lambda n: (dist.get(n, 1e9), tuple(np.round(tree.xyz[n], 3))))
    nid = {n: f"n{k + 1}" for k, n in enumerate(order)}
    q = radius_step(tree.radius, tree.xyz)
    vessels = [_vessel(tree, c, dist, nid, frame, trunk_label, q) for c in chains]
    _name(vessels, cfg.get("names"), cfg.get("yaml") or source)
    inlet_set = set(inlets)
    res.nodes = [NetworkNode(id=nid[n], kind=INLET if n in inlet_set else (OUTLET if deg[n] == 1 else JUNCTION),
                             xyz_mm=tuple(float(v) for v in tree.xyz[n])) for n in order]
    res.vessels = vessels
    check_radii(res.vessels, replace_with_median=cfg.get("implausible_radius") == "median", source=source,
                    warn=res.warn, resolution_mm=q)
    _tree_info(res, tree, frame, q, [(e, nid[e], why.get(e, ""), trunk_label.get(e, ""), end_chain[e])
                                     for e in inlets])
    res.timings["network"] = res.timings["total"] = time.perf_counter() - t0
    return res


def _wanted_trunks(wanted, inlets: list[int], trunk_label: dict[int, str], source: str):
    """patient.yaml inlets given as trunk labels (R-ICA, L-ICA, BA): keep those automatic inlets, in
    that order; otherwise (points, or none) the inlets as found."""
    if not (wanted and all(isinstance(w, str) for w in wanted)):
        return inlets, trunk_label
    have = {lab_: e for e, lab_ in trunk_label.items()}
    for i, w in enumerate(wanted):
        if w not in have:
            raise InputError(f"no inlet trunk labelled {w!r} in this tree; its automatic inlets are "
                             f"{sorted(have) or 'unlabelled'} (or give [x, y, z] points)", source=source,
                             field=f"geometry_options.inlets[{i}]")
    inlets = list(dict.fromkeys(have[w] for w in wanted))
    return inlets, {e: trunk_label[e] for e in inlets}


def _vessel(tree: SwcTree, c: Chain, dist: dict, nid: dict, frame: Frame | None, trunk_label: dict,
            q: float) -> MeasuredVessel:
    """One chain oriented away from the nearest inlet, its taper fitted (fit_taper, within what the
    radii allow, each known to +-q/2), labelled by territory or trunk."""
    pts, samples = c.pts, c.samples
    xyz = tree.xyz[pts]
    L = float(arc_length(xyz)[-1])
    if dist.get(pts[-1], 0.0) < dist.get(pts[0], 0.0):
        pts, xyz = pts[::-1], xyz[::-1]
        samples = sorted((L - x, r) for x, r in samples)
    if not samples:  # two branch points and nothing between: the junction radii are all there is
        samples = [(0.0, float(tree.radius[pts[0]])), (L, float(tree.radius[pts[-1]]))]
    sx = np.array([x for x, _ in samples])
    sr = np.array([r for _, r in samples])
    fit = fit_taper(sx, sr, L, q)
    # the fit's ends stay within what the radii allow (each known to +-q/2): no extrapolation past them
    lo, hi = max(float(sr.min()) - q / 2, 0.5 * float(sr.min())), float(sr.max()) + q / 2
    rp, rd = (float(np.clip(v, lo, hi)) for v in (fit.r_proximal_mm, fit.r_distal_mm))
    territory = frame.codes.get(c.code, "") if frame is not None else ""
    if territory:
        label = territory
    elif frame is None and c.code != 0:
        label = f"type-{c.code}"
    else:
        label = CODE0_LABEL
    a, b = pts[0], pts[-1]
    if a in trunk_label and c.code == 0:
        label = trunk_label[a]
    p5, p95 = np.percentile(sr, [5, 95])
    chord = float(np.linalg.norm(xyz[-1] - xyz[0]))
    return MeasuredVessel(
        label=label, territory=territory, from_node=nid[a], to_node=nid[b],
        length_mm=L, r_proximal_mm=rp, r_distal_mm=rd, taper_k_per_cm=float(np.log(rp / rd) / (L / 10.0)),
        r_mean_mm=float(np.average(sr, weights=_weights(sx))),
        r_median_mm=float(np.sqrt(rp * rd)),  # the fitted profile's median: its value at L/2
        tortuosity=L / chord - 1.0 if chord > 0 else float("inf"),
        source="swc", dist_mm=float(dist.get(a, 0.0)), centerline_mm=xyz, radius_mm=sr, radius_x_mm=sx,
        radius_fit=fit.kind, profile_ratio=max(1.0, float((p95 - q / 2) / (p5 + q / 2))),
        measured_mm=float(np.ptp(sx)), type_code=c.code)


def _tree_info(res: MeasuredNetwork, tree: SwcTree, frame: Frame | None, q: float, inlets: list[tuple]) -> None:
    """res.info for the log and the QC figure: coordinates, radius step, the inlets ((point index, node
    id, why, trunk label, chain) each), the territory codes and the anatomical frame."""
    coords = "SWC file frame, mm" + (" (anatomical directions: frame)" if frame else "")
    res.info.update({"input": "swc", "coordinates": coords,
                     "swc_points": int(len(tree.ids)),
                     "radius_step_mm": q,
                     "inlets": [{"node": node, "id": int(tree.ids[e]), "why": why, "label": label,
                                 "xyz_mm": [float(v) for v in tree.xyz[e]], "r_mm": _robust_radius(ch)}
                                for e, node, why, label, ch in inlets]})
    if frame is not None:
        res.info["territory_codes"] = [{"code": c, "territory": t, "centroid_mm": [round(v, 1) for v in cen],
                                        "points": npt, "length_mm": round(ln, 1)}
                                       for c, t, cen, npt, ln in frame.table]
        res.info["frame"] = {"superior": frame.superior.round(3).tolist(), "anterior": frame.anterior.round(3).tolist(),
                             "right": frame.right.round(3).tolist()}


def _name(vessels: list[MeasuredVessel], names_map, source: str) -> None:
    """Unique names: the label, numbered from the inlet (by path distance) where a label has several
    vessels (R-MCA-1, R-MCA-2, ...); then patient.yaml `geometry_options.names`. Sorts the list by
    distance from the inlet."""
    vessels.sort(key=lambda v: (v.dist_mm, v.from_node, v.to_node))
    by_label: dict[str, list[MeasuredVessel]] = {}
    for v in vessels:
        by_label.setdefault(v.label, []).append(v)
    for lab_, vs in by_label.items():
        for i, v in enumerate(vs, 1):
            v.name = lab_ if len(vs) == 1 else f"{lab_}-{i}"
    if names_map:
        known = {v.name for v in vessels}
        unknown = sorted(set(names_map) - known)
        if unknown:
            raise InputError(f"no generated vessel called {unknown}; the generated names are R-ICA, CoW-1, "
                             "R-MCA-1, ... (network.json)", source=source, field="geometry_options.names")
        for v in vessels:
            v.name = str(names_map.get(v.name, v.name))
        if len({v.name for v in vessels}) != len(vessels):
            raise InputError("renaming gives two vessels one name", source=source, field="geometry_options.names")


# ---------------------------------------------------------------------------- QC figure
#: territory colours of the QC figure (matplotlib tab10: right side the darker of each pair's hue family)
TERRITORY_COLOURS = {"R-MCA": "#d62728", "L-MCA": "#ff7f0e", "R-ACA": "#1f77b4", "L-ACA": "#17becf",
                     "R-PCA": "#2ca02c", "L-PCA": "#bcbd22"}
TRUNK_COLOUR, COW_COLOUR = "#000000", "#7f7f7f"


def qc_png(res: MeasuredNetwork, out_png, *, title: str = "") -> str | None:
    """qc.png for a tree (no surface): three projections of the centerlines (from above, from the
    front, from the right), coloured by territory, width ~ radius, inlets marked with label and radius,
    QC-flagged vessels marked. Returns None, or why it could not be drawn (the stage goes on)."""
    try:
        import matplotlib  # deferred: matplotlib takes half a second to import, only the QC figure needs it

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt  # deferred: as matplotlib

        fr = res.info.get("frame")
        basis = (np.array([fr["right"], fr["anterior"], fr["superior"]]) if fr else np.eye(3))
        names = ("right", "anterior", "superior") if fr else ("x", "y", "z")
        views = ((0, 1, "from above"), (0, 2, "from the front"), (1, 2, "from the right"))
        fig, axes = plt.subplots(1, 3, figsize=(18, 6.5), dpi=100)
        flagged = [v for v in res.vessels if v.qc_flags]
        for ax, (i, j, what) in zip(axes, views):
            _draw_view(ax, res, basis, (i, j), flagged)
            ax.set_aspect("equal")
            ax.set_xlabel(f"{names[i]} (mm)")
            ax.set_ylabel(f"{names[j]} (mm)")
            ax.set_title(what, fontsize=10)
        fig.legend(handles=_legend(res), loc="lower center", ncol=5, fontsize=9, frameon=False)
        total = sum(float(v.length_mm) for v in res.vessels)
        fig.suptitle(f"{title}: {len(res.vessels)} vessels, {total / 1000:.2f} m, "
                     f"{sum(n.kind == OUTLET for n in res.nodes)} outlets, "
                     f"{sum(n.kind == INLET for n in res.nodes)} inlets, {len(flagged)} radius QC flags "
                     "(width ~ radius; right = anterior x superior, docs/geometry.md SWC)", fontsize=11)
        fig.tight_layout(rect=(0, 0.06, 1, 0.95))
        out_png = Path(out_png)
        tmp = out_png.with_name(f".{out_png.name}.tmp.png")
        fig.savefig(tmp)
        plt.close(fig)
        os.replace(tmp, out_png)
        return None
    except Exception as exc:  # noqa: BLE001 - the QC figure must never stop the stage
        return f"QC figure could not be drawn ({type(exc).__name__}: {exc})"


def _draw_view(ax, res: MeasuredNetwork, basis: np.ndarray, axes_ij: tuple[int, int], flagged) -> None:
    """One projection (coordinates `basis` @ xyz, axes i, j): centerlines by territory, width ~ radius,
    QC-flagged vessels and inlets marked."""
    i, j = axes_ij
    node_xyz = {n.id: np.asarray(n.xyz_mm, float) for n in res.nodes}
    for v in sorted(res.vessels, key=lambda v: v.r_mean_mm):
        p = np.asarray(v.centerline_mm, float) @ basis.T
        terr = v.territory or ""
        col = TERRITORY_COLOURS.get(terr, COW_COLOUR if v.label == CODE0_LABEL else TRUNK_COLOUR)
        ax.plot(p[:, i], p[:, j], color=col, lw=0.4 + 1.6 * float(v.r_mean_mm), solid_capstyle="round")
    for v in flagged:
        m = np.asarray(v.centerline_mm, float)[len(v.centerline_mm) // 2] @ basis.T
        ax.plot(m[i], m[j], "x", color="magenta", ms=8, mew=2)
        ax.annotate(v.name, (m[i], m[j]), fontsize=7, color="magenta")
    for n in res.nodes:
        if n.kind == INLET:
            p = node_xyz[n.id] @ basis.T
            ax.plot(p[i], p[j], "v", color="red", ms=9)
    for inl in res.info.get("inlets", []):
        p = np.asarray(inl["xyz_mm"], float) @ basis.T
        ax.annotate(f"{inl['label'] or inl['node']} r {inl['r_mm']:.2f}", (p[i], p[j]), fontsize=8,
                    color="red", xytext=(4, -10), textcoords="offset points")


def _legend(res: MeasuredNetwork) -> list:
    """Legend entries: each territory with its total vessel length (m), the rest, the markers."""
    from matplotlib.lines import Line2D  # deferred: matplotlib, only the QC figure needs it

    length = {}
    for v in res.vessels:
        k = v.territory or ("CoW" if v.label == CODE0_LABEL else "trunks (ICA, BA)")
        length[k] = length.get(k, 0.0) + float(v.length_mm)
    handles = [Line2D([], [], color=TERRITORY_COLOURS[t], lw=3, label=f"{t} ({length.get(t, 0) / 1000:.2f} m)")
               for t in TERRITORIES]
    cow_m = length.get("CoW", 0) / 1000
    handles += [Line2D([], [], color=COW_COLOUR, lw=3, label=f"CoW, other code 0 ({cow_m:.2f} m)"),
                Line2D([], [], color=TRUNK_COLOUR, lw=3, label="inlet trunks"),
                Line2D([], [], color="red", marker="v", ls="", label="inlets"),
                Line2D([], [], color="magenta", marker="x", ls="", label="radius QC flag")]
    return handles
