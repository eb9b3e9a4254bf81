"""The geometry stage: any input -> labelled vessel graph (nodes, vessels with measures).

Label map: components (small islands dropped with a warning, larger separate systems each with
their own inlet) -> surface -> automatic endpoints -> VMTK centerlines from every inlet -> graph ->
loops the surface has but the trees missed (surface genus) closed by extra VMTK runs seeded in the
uncovered vessel -> split at TopCoW label changes -> names, orientation, measures.
Surface: checks -> open ends (cap barycentres) or automatic endpoints -> the same.
Centerline files: lines -> the same graph merge. A vessel table passes through after checks.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import networkx as nx
import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..anatomy import TOPCOW_COMMUNICATING, TOPCOW_INLETS, TOPCOW_LABELS, topcow_name
from ..errors import InputError
from ..io.labelmap import LabelMap
from ..io.surface import points_array, triangles_array
from .labels import split_by_labels, topcow_names
from .radius_qc import check as check_radii
from .centerlines import Path, VmtkCenterlines, check_paths, resample
from .endpoints import Endpoint, find_endpoints, voxelize
from .graph import CenterlineGraph, build_graph
from .measure import junction_exit, measure
from .records import INLET, JUNCTION, OUTLET, MeasuredNetwork, MeasuredVessel, NetworkNode, quiet_vtk
from .sections import SectionSampler, section_radii
from .surface import boundary_loops, capped, check_surface, labelmap_to_surface


# ---------------------------------------------------------------------------- inlets
def _entry_end(endpoints, cand):
    """Of several ends with an inlet label (both ends of an ICA piece, an ICA branch stub), the most
    inferior one: the ICAs and the basilar artery bring blood up into the circle of Willis (LPS: z is
    superior)."""
    return min(cand, key=lambda i: (float(endpoints[i].xyz[2]), -endpoints[i].radius_mm, i))


def _choose_inlets(endpoints, cfg_inlets, lm_topcow: bool, component: int, source: str):
    """Indices of inlet endpoints in this component."""
    idx = [i for i, e in enumerate(endpoints) if e.component == component]
    if not idx:
        return []
    if cfg_inlets:
        out = []
        name_to_id = {v: k for k, v in TOPCOW_LABELS.items()}
        for want in cfg_inlets:
            if isinstance(want, str):
                if want not in name_to_id:
                    raise InputError(f"unknown inlet label '{want}'; accepted: {sorted(name_to_id)} or [x, y, z] "
                                     "points in LPS mm", source=source, field="geometry_options.inlets")
                cand = [i for i in idx if endpoints[i].label == name_to_id[want]]
                if cand:
                    out.append(_entry_end(endpoints, cand))
            else:
                p = np.asarray(want, float)
                if p.shape != (3,):
                    raise InputError(f"inlet {want!r} is not a label name or an [x, y, z] point", source=source,
                                     field="geometry_options.inlets")
                out.append(min(idx, key=lambda i: np.linalg.norm(endpoints[i].xyz - p)))
        out = list(dict.fromkeys(out))
        if out:
            return out
    if lm_topcow:
        out = []
        for lid in TOPCOW_INLETS:
            cand = [i for i in idx if endpoints[i].label == lid]
            if cand:
                out.append(_entry_end(endpoints, cand))
        if out:
            return out
    return [max(idx, key=lambda i: (endpoints[i].radius_mm, -i))]


# ---------------------------------------------------------------------------- centerlines
def _vmtk_graph(surface, seed_ids, inlet_idx, *, cap_center_ids, ds, genus, source, res, seed_xyz):
    """VMTK runs from each inlet, merged; then loop closure up to the surface genus."""
    vm = VmtkCenterlines(surface, cap_center_ids, source=source)
    paths: list[Path] = []
    for k, i in enumerate(inlet_idx):
        targets = [j for j in range(len(seed_ids)) if j != i]
        src = seed_ids[i]
        tg = [seed_ids[j] for j in targets]
        ps = vm.run(src, tg, append_end_points=True)
        if k == 0:
            check_paths(ps, expected=len(tg), source=source)
        paths.extend(sorted(ps, key=lambda p: -p.length) if k == 0 else ps)
    graph = build_graph(paths, ds)
    n_extra = 0
    if genus and genus > 0:
        # loop-closure runs take any surface point as source: on a capped surface (seeds given as cap
        # indices) they use a second VMTK instance addressed by point ids, cap centres as targets
        vm_pt, targets_pt = vm, list(seed_ids)
        if cap_center_ids:
            vm_pt, targets_pt = None, [cap_center_ids[j] for j in seed_ids]
        for _ in range(2 * genus + 2):
            if graph.cycle_rank() >= genus:
                break
            seed = _uncovered_seed(surface, graph)
            if seed is None:
                break
            if vm_pt is None:
                vm_pt = VmtkCenterlines(surface, None, source=source)
            extra = vm_pt.run(seed, targets_pt, append_end_points=False)
            extra = [p for p in extra if len(p.xyz) > 2]
            if not extra:
                break
            for p in extra:
                xyz, r = resample(p.xyz, p.r, ds)
                graph.add_path(xyz, r, loose_start=True)
            n_extra += 1
            graph.drop_loose_stubs()
            for n in list(graph.ends):
                if graph.degree(n) >= 2:
                    graph.ends.discard(n)
        if graph.cycle_rank() < genus:
            res.warn(f"{source}: the surface has {genus} loop(s) but only {graph.cycle_rank()} could be "
                     "traced as vessels; the network may miss a communicating artery")
    res.info.setdefault("loop_closure_runs", 0)
    res.info["loop_closure_runs"] += n_extra
    return graph


def _uncovered_seed(surface, graph):
    """Surface point id deepest in the part of the surface no centerline tube reaches."""
    S = points_array(surface)
    P, R = graph.points()
    d, nn = cKDTree(P).query(S)
    excess = d - 1.6 * R[nn]
    unc = excess > 0
    if unc.sum() < 10:
        return None
    tri = triangles_array(surface)
    m = unc[tri].all(axis=1)
    t = tri[m]
    if len(t) == 0:
        return None
    rows = np.concatenate([t[:, 0], t[:, 1], t[:, 2]])
    cols = np.concatenate([t[:, 1], t[:, 2], t[:, 0]])
    A = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(S), len(S)))
    ncomp, comp = connected_components(A, directed=False)
    members = np.unique(t)
    sizes = np.bincount(comp[members], minlength=ncomp)
    big = int(np.argmax(sizes))
    if sizes[big] < 10:
        return None
    cand = members[comp[members] == big]
    # the point farthest from the covered surface
    covered = np.flatnonzero(~unc)
    dc, _ = cKDTree(S[covered]).query(S[cand])
    return int(cand[int(np.argmax(dc))])


# ---------------------------------------------------------------------------- graph -> network
def _drop_stubs(graph: CenterlineGraph, keep: set, factor: float = 1.5) -> int:
    """Remove terminal vessels shorter than `factor` times the largest radius at the junction they
    leave: they do not stand out of the parent lumen (a wall bump, or a false end where the two
    fronts of a loop met). Inlets are kept."""
    n = 0
    changed = True
    while changed:
        changed = False
        for eid, e in list(graph.edges.items()):
            for end, other in ((e.a, e.b), (e.b, e.a)):
                if end in keep or graph.degree(end) != 1 or graph.degree(other) < 3:
                    continue
                r_j = max(float(np.median(f.r)) for f in graph.edges.values() if other in (f.a, f.b))
                if e.length < factor * r_j:
                    del graph.edges[eid]
                    del graph.nodes[end]
                    graph.ends.discard(end)
                    n += 1
                    changed = True
                    break
            if changed:
                break
    return n


def _label_boundaries(graph, labels_by_edge, lm) -> set:
    if lm is None or not lm.topcow:
        return set()
    keep = set()
    for n in graph.nodes:
        inc = {labels_by_edge.get(eid) for eid, e in graph.edges.items() if n in (e.a, e.b)}
        if len(inc) > 1:
            keep.add(n)
    return keep


def _junction_trims(graph: CenterlineGraph, closed_ends: bool) -> dict[tuple[int, int], float]:
    """(edge id, node) -> length left out of the radius measurement at that end: the junction region
    (measure.junction_exit) at a node shared with other vessels, one median radius at a closed end,
    nothing at an open (cut) end."""
    at_node: dict[int, list[tuple[int, np.ndarray, np.ndarray]]] = {}
    for eid, e in graph.edges.items():
        at_node.setdefault(e.a, []).append((eid, e.xyz, e.r))
        at_node.setdefault(e.b, []).append((eid, e.xyz[::-1], e.r[::-1]))
    trims = {}
    for n, inc in at_node.items():
        # the junction's inscribed sphere: the largest of the vessels' spheres at the node
        r_node = max(float(r[0]) for _, _, r in inc)
        for eid, xyz, r in inc:
            if len(inc) == 1:
                trims[(eid, n)] = float(np.median(r)) if closed_ends else 0.0
                continue
            others = [(x, rr) for j, x, rr in inc if j != eid]
            trims[(eid, n)] = junction_exit(xyz, r, graph.nodes[n], r_node, others)
    return trims


@dataclass
class Tracing:
    """How the vessels of a centerline graph are measured: the resampling step ds (mm), the `source`
    tag the vessels get, the label map that labels them (None: unlabelled), whether ends without a
    junction are closed (one radius left out of the measurement: surfaces whose ends were found by the
    endpoint search) and the surface the cross-sections are cut from (None: the inscribed-sphere radius
    is used)."""

    ds: float
    src_tag: str
    lm: LabelMap | None = None
    closed_ends: bool = True
    surface: object = None


def graph_to_network(graph: CenterlineGraph, inlet_xyz: list[np.ndarray], tracing: Tracing,
                     res: MeasuredNetwork) -> tuple[list[NetworkNode], list[MeasuredVessel]]:
    """Tidy the graph, find inlets, orient and measure every vessel. Vessels come back unnamed
    (`name_vessels` names them, over all systems of a label map at once)."""
    lm = tracing.lm
    labels_by_edge = _tidy_and_label(graph, lm, tracing.ds)
    end_nodes = [n for n in graph.nodes if graph.degree(n) == 1]
    inlets = []
    for p in inlet_xyz:  # inlets: the end nodes nearest the inlet seeds
        if end_nodes:
            n = min(end_nodes, key=lambda n: np.linalg.norm(graph.nodes[n] - p))
            if n not in inlets:
                inlets.append(n)
    n_stub = _drop_stubs(graph, keep=set(inlets))
    if n_stub:
        res.info["stubs_removed"] = res.info.get("stubs_removed", 0) + n_stub
        graph.remove_pass_through(keep=frozenset(_label_boundaries(graph, labels_by_edge, lm)))
        if lm is not None and lm.topcow:
            labels_by_edge = graph.inherit(labels_by_edge)  # joined edges had one label (boundaries kept)
    dist = _inlet_distances(graph, inlets)
    # node ids by distance from the inlets
    order = sorted(graph.nodes, key=lambda n: (dist.get(n, 1e9), tuple(np.round(graph.nodes[n], 3))))
    nid = {n: f"n{i + 1}" for i, n in enumerate(order)}
    vessels = _measure_vessels(graph, dist, nid, labels_by_edge, tracing)
    nodes = []
    inlet_set = set(inlets)
    for n in order:
        kind = INLET if n in inlet_set else (OUTLET if graph.degree(n) == 1 else JUNCTION)
        nodes.append(NetworkNode(id=nid[n], kind=kind, xyz_mm=tuple(float(c) for c in graph.nodes[n])))
    return nodes, vessels


def _tidy_and_label(graph: CenterlineGraph, lm: LabelMap | None, ds: float) -> dict[int, int]:
    """Junctions merged and pass-through nodes removed; with TopCoW labels, vessels split where the
    label changes (labels.split_by_labels; a communicating artery is never merged away). Returns edge
    id -> TopCoW label id ({} without labels)."""
    for n in list(graph.ends):
        if graph.degree(n) >= 2:
            graph.ends.discard(n)
    graph.remove_pass_through()
    if lm is None or not lm.topcow:
        graph.merge_close_junctions()
        graph.remove_pass_through()
        return {}
    comm = set(TOPCOW_COMMUNICATING)

    def protect(e):
        return int(np.bincount(lm.label_at(e.xyz)).argmax()) in comm

    graph.merge_close_junctions(protect=protect)
    graph.remove_pass_through()
    labels_by_edge = split_by_labels(graph, lm, ds)
    # a split whose two sides ended with one label (a protected comm run that its own re-labelling
    # gave back to the neighbour) is no label change: join it again
    graph.remove_pass_through(keep=frozenset(_label_boundaries(graph, labels_by_edge, lm)))
    return graph.inherit(labels_by_edge)


def _inlet_distances(graph: CenterlineGraph, inlets: list[int]) -> dict[int, float]:
    """Path length (mm) of every node from the nearest inlet; a part of the graph without an inlet
    gets its first end as one (appended to `inlets`)."""
    g = nx.Graph()
    g.add_nodes_from(graph.nodes)
    for e in graph.edges.values():
        w = e.length
        if g.has_edge(e.a, e.b):
            w = min(w, g.edges[e.a, e.b]["weight"])
        g.add_edge(e.a, e.b, weight=w)
    dist = {}
    for comp in nx.connected_components(g):
        srcs = [n for n in inlets if n in comp]
        if not srcs:
            ends_c = [n for n in comp if graph.degree(n) == 1] or list(comp)
            srcs = [ends_c[0]]
            inlets.append(srcs[0])
        dist.update(nx.multi_source_dijkstra_path_length(g, srcs))
    return dist


def _measure_vessels(graph: CenterlineGraph, dist: dict, nid: dict, labels_by_edge: dict,
                     tracing: Tracing) -> list[MeasuredVessel]:
    """Every edge oriented away from the inlets and measured (measure.measure) outside its junction
    regions: over the surface's cross-section radii where a surface is given, and over the inscribed
    radii (r_inscribed_mean_mm)."""
    sampler = SectionSampler(tracing.surface) if tracing.surface is not None else None
    trims = _junction_trims(graph, tracing.closed_ends)
    vessels = []
    for eid, e in graph.edges.items():
        xyz, r, a, b = e.xyz, e.r, e.a, e.b
        if dist.get(b, 0) < dist.get(a, 0):
            xyz, r, a, b = xyz[::-1], r[::-1], b, a
        trim_a, trim_b = trims[(eid, a)], trims[(eid, b)]
        r_insc = r
        if sampler is not None:
            r = section_radii(sampler, xyz, r_insc)
        m = measure(xyz, r, trim_start=trim_a, trim_end=trim_b)
        m_insc = measure(xyz, r_insc, trim_start=trim_a, trim_end=trim_b)
        label = topcow_name(labels_by_edge.get(eid, 0)) if labels_by_edge else ""
        vessels.append(MeasuredVessel(
            from_node=nid[a], to_node=nid[b], label=label, length_mm=m.length_mm, r_proximal_mm=m.r_proximal_mm,
            r_distal_mm=m.r_distal_mm, taper_k_per_cm=m.taper_k_per_cm, r_mean_mm=m.r_mean_mm,
            r_median_mm=m.r_median_mm, r_inscribed_mean_mm=m_insc.r_mean_mm, tortuosity=m.tortuosity,
            source=tracing.src_tag, dist_mm=dist.get(a, 0.0), centerline_mm=xyz, radius_mm=r,
            inscribed_radius_mm=r_insc, trim_mm=(trim_a, trim_b), measured_mm=m.measured_mm,
            profile_ratio=m.profile_ratio))
    return vessels


def name_vessels(vessels: list[MeasuredVessel], *, topcow: bool, names_map=None, source: str) -> None:
    """Unique names over every system: TopCoW anatomical names (labels.topcow_names), else V1, V2, ...
    by distance from the inlet (s1V1, s2V1, ... when there are several systems); then the
    patient.yaml renaming `geometry_options.names`. Sorts the list: system, distance, name."""
    if topcow:
        topcow_names(vessels)
    else:
        systems = {v.system for v in vessels}
        for s_ in sorted(systems):
            vs = sorted((v for v in vessels if v.system == s_), key=lambda v: (v.dist_mm, v.from_node, v.to_node))
            pre = f"s{s_ + 1}" if len(systems) > 1 else ""
            for i, v in enumerate(vs, 1):
                v.name = f"{pre}V{i}"
    if names_map:
        known = {v.name for v in vessels}
        unknown = sorted(set(names_map) - known)
        if unknown:
            raise InputError(f"no generated vessel called {unknown}; the generated names are {sorted(known)}",
                             source=source, field="geometry_options.names")
        for v in vessels:
            if v.name in names_map:
                v.name = str(names_map[v.name])
        seen = set()
        for v in vessels:
            if v.name in seen:
                raise InputError(f"renaming gives two vessels called '{v.name}'", source=source,
                                 field="geometry_options.names")
            seen.add(v.name)
    vessels.sort(key=lambda v: (v.system, v.dist_mm, v.name))


# ---------------------------------------------------------------------------- entry points
@dataclass
class LabelSystem:
    """One face-connected part of a label map: its labels (a LabelMap with the rest blanked), its
    checked surface and the surface's SurfaceInfo (genus, ...), and its automatic endpoints."""

    labels: LabelMap
    surface: object
    info: object
    endpoints: list[Endpoint]


def from_labelmap(lm: LabelMap, *, cfg=None, ds: float | None = None) -> MeasuredNetwork:
    """Label map -> network. Each face-connected part of the mask is a separate system with its own
    surface, inlet and network; the TopCoW names are given over all systems at once, so they are
    unique (a label in two pieces: R-ICA-1, R-ICA-2, ...)."""
    quiet_vtk()
    cfg = cfg or {}
    res = MeasuredNetwork()
    t0 = time.perf_counter()
    vox = float(np.min(lm.spacing))
    step = ds or max(0.05, min(0.2, 0.25 * vox))
    res.timings.update({"surface": 0.0, "endpoints": 0.0, "centerlines": 0.0, "network": 0.0})
    systems = _label_systems(lm, res)
    wanted = _inlets_per_system(cfg.get("inlets"), [s.endpoints for s in systems], lm.source)
    boundary_ends: list[tuple[str, np.ndarray, str]] = []  # (label, xyz, inlet|outlet) of the systems so far
    for si, system in enumerate(systems):
        nodes, vessels = _system_network(system, si, len(systems), wanted[si], boundary_ends, step, res)
        res.nodes += nodes
        res.vessels += vessels
        res.info.setdefault("genus", []).append(system.info.genus)
    name_vessels(res.vessels, topcow=lm.topcow, names_map=cfg.get("names"), source=cfg.get("yaml") or lm.source)
    res.surface = _append([s.surface for s in systems])
    _check_topcow(lm, res)
    check_radii(res.vessels, replace_with_median=cfg.get("implausible_radius") == "median", source=lm.source,
                    warn=res.warn)
    res.timings["total"] = time.perf_counter() - t0
    return res


def _label_systems(lm: LabelMap, res: MeasuredNetwork) -> list[LabelSystem]:
    """The separate systems of the mask, largest first (small islands dropped with a warning), each
    with its surface and endpoints."""
    mask = lm.labels > 0
    # face connectivity, as the surface: voxels that touch only at an edge or a corner give separate
    # surface pieces (marching cubes does not join them), and no lumen passes through a corner
    comp, ncomp = ndimage.label(mask)
    sizes = np.bincount(comp.ravel())[1:]
    keep = [i + 1 for i, s in enumerate(sizes) if s >= max(30, 0.02 * sizes.max())]
    dropped = [int(s) for i, s in enumerate(sizes) if i + 1 not in keep]
    keep.sort(key=lambda c: (-sizes[c - 1], c))  # s1 is the largest system
    if dropped:
        res.warn(f"{lm.source}: removed {len(dropped)} small island(s) of {sorted(dropped)} voxels")
    if len(keep) > 1:
        res.warn(f"{lm.source}: the vessels form {len(keep)} separate systems (voxels "
                 f"{[int(sizes[c - 1]) for c in keep]}; e.g. a missing PComm, or a label with a gap); "
                 "each gets its own inlet and network")
    systems = []
    for c in keep:
        sub = LabelMap(labels=np.where(comp == c, lm.labels, 0), spacing=lm.spacing, origin=lm.origin,
                       direction=lm.direction, source=lm.source, topcow=lm.topcow)
        t = time.perf_counter()
        surf, info = check_surface(labelmap_to_surface(sub), source=lm.source)
        res.timings["surface"] += time.perf_counter() - t
        t = time.perf_counter()
        eps = find_endpoints(surf, sub.labels > 0, sub.affine, labels=sub.labels)
        res.timings["endpoints"] += time.perf_counter() - t
        if len(eps) < 2:
            raise InputError(f"found {len(eps)} vessel end(s) in a system of {int(sizes[c - 1])} voxels of the "
                             "label map; a network needs at least an inlet and an outlet", source=lm.source)
        systems.append(LabelSystem(labels=sub, surface=surf, info=info, endpoints=eps))
    return systems


def _system_network(system: LabelSystem, si: int, n_systems: int, wanted, boundary_ends: list, step: float,
                    res: MeasuredNetwork) -> tuple[list[NetworkNode], list[MeasuredVessel]]:
    """The nodes and vessels of system `si` (ids prefixed s1, s2, ... when there are several systems);
    its inlet and outlet ends are appended to `boundary_ends` for the systems after it."""
    sub, eps = system.labels, system.endpoints
    inlet_idx = None
    if sub.topcow and not any(not isinstance(w, str) for w in (wanted or [])):
        inlet_idx = _continuation_inlets(eps, boundary_ends, wanted, sub.source)
    if inlet_idx is None:
        inlet_idx = _choose_inlets(eps, wanted, sub.topcow, 0, sub.source)
    t = time.perf_counter()
    graph = _vmtk_graph(system.surface, [e.point_id for e in eps], inlet_idx, cap_center_ids=None, ds=step,
                        genus=system.info.genus, source=sub.source, res=res, seed_xyz=[e.xyz for e in eps])
    res.timings["centerlines"] += time.perf_counter() - t
    t = time.perf_counter()
    tracing = Tracing(ds=step, src_tag="labelmap+vmtk", lm=sub, surface=system.surface)
    nodes, vessels = graph_to_network(graph, [eps[i].xyz for i in inlet_idx], tracing, res)
    res.timings["network"] += time.perf_counter() - t
    if n_systems > 1:
        pre = f"s{si + 1}"
        for n in nodes:
            n.id = f"{pre}{n.id}"
        for v in vessels:
            v.from_node, v.to_node = f"{pre}{v.from_node}", f"{pre}{v.to_node}"
    node_of = {n.id: n for n in nodes}
    for v in vessels:
        v.system = si
        for end in (v.from_node, v.to_node):
            if node_of[end].kind in (INLET, OUTLET):
                boundary_ends.append((v.label, np.asarray(node_of[end].xyz_mm), node_of[end].kind))
    return nodes, vessels


def _continuation_inlets(endpoints, boundary_ends, cfg_inlets, source):
    """Inlets of a system that continues a vessel of a larger system across a gap in the label map
    (an ICA or MCA label in two pieces). The end of this system nearest to a boundary end of the same
    label in the systems already built faces the gap, and blood crosses the gap: if that boundary end
    is an inlet (the distal ICA begins there), the facing end is this piece's outlet and its inlet is
    chosen among the others (anatomy.TOPCOW_INLETS ends first, the most inferior); if it is an outlet
    (the proximal MCA ends there), the facing end is this piece's inlet. None when no end of this system
    shares a label with a boundary end already built."""
    best = None
    for i, e in enumerate(endpoints):
        for label, xyz, kind in boundary_ends:
            if label and label == topcow_name(e.label):
                d = float(np.linalg.norm(e.xyz - xyz))
                if best is None or d < best[0]:
                    best = (d, i, kind)
    if best is None:
        return None
    _, facing, kind = best
    if kind == OUTLET:
        return [facing]
    rest = [e for i, e in enumerate(endpoints) if i != facing]
    chosen = _choose_inlets(rest, cfg_inlets, True, 0, source)
    return [i if i < facing else i + 1 for i in chosen]


def _finish(res: MeasuredNetwork, cfg: dict, source: str) -> None:
    """Names and radius QC of a single-system network (surface or centerline input)."""
    name_vessels(res.vessels, topcow=False, names_map=cfg.get("names"), source=cfg.get("yaml") or source)
    check_radii(res.vessels, replace_with_median=cfg.get("implausible_radius") == "median", source=source,
                    warn=res.warn)


def _inlets_per_system(cfg_inlets, endpoints_per_system, source):
    """patient.yaml inlets for each system: label names apply to every system; an [x, y, z] point
    belongs to the system with the end nearest to it."""
    out = [[] for _ in endpoints_per_system]
    if not cfg_inlets:
        return [None] * len(endpoints_per_system)
    for want in cfg_inlets:
        if isinstance(want, str):
            for o in out:
                o.append(want)
            continue
        if not (isinstance(want, (list, tuple)) and len(want) == 3
                and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in want)):
            raise InputError(f"inlet {want!r} is not a label name or an [x, y, z] point (LPS mm)", source=source,
                             field="geometry_options.inlets")
        p = np.asarray(want, float)
        d = [min(np.linalg.norm(e.xyz - p) for e in eps) for eps in endpoints_per_system]
        out[int(np.argmin(d))].append(want)
    return out


def _check_topcow(lm: LabelMap, res: MeasuredNetwork) -> None:
    if not lm.topcow:
        return
    present = set(np.unique(lm.labels[lm.labels > 0]).tolist())
    have = {v.label for v in res.vessels}
    for lid in sorted(present):
        name = TOPCOW_LABELS.get(lid)
        if name and name not in have:
            extra = " (a communicating artery: its loop is missing)" if lid in TOPCOW_COMMUNICATING else ""
            res.warn(f"{lm.source}: label {lid} ({name}) is in the label map but no vessel was traced "
                     f"through it{extra}")


def _append(surfaces):
    if len(surfaces) == 1:
        return surfaces[0]
    import vtk  # deferred: VTK takes a second to import; only a label map in several pieces needs it here

    ap = vtk.vtkAppendPolyData()
    for s in surfaces:
        ap.AddInputData(s)
    ap.Update()
    return ap.GetOutput()


def from_surface(poly, *, source: str, cfg=None, ds: float | None = None) -> MeasuredNetwork:
    """Lumen surface -> network: open ends (cap barycentres) or, on a closed surface, automatic
    endpoints; inlet = the configured point or the widest end."""
    quiet_vtk()
    cfg = cfg or {}
    res = MeasuredNetwork()
    t0 = time.perf_counter()
    poly, info = check_surface(poly, source=source)
    res.warnings += info.warnings
    loops = boundary_loops(poly)
    res.timings["surface"] = time.perf_counter() - t0
    t = time.perf_counter()
    rr = info.radius_estimate_mm
    step = ds or max(0.05, min(0.25, rr / 10))
    if loops:
        surf, cap_ids = capped(poly)
        eps = _cap_endpoints(surf, cap_ids, loops)
        seed_ids = [e.point_id for e in eps]  # indices into the cap list
        closed_ends = False
    else:
        surf, cap_ids = poly, None
        mask, aff = voxelize(poly, spacing_mm=max(rr / 5, 0.05))
        eps = find_endpoints(poly, mask, aff)
        seed_ids = [e.point_id for e in eps]
        closed_ends = True
    res.timings["endpoints"] = time.perf_counter() - t
    if len(eps) < 2:
        raise InputError(f"found {len(eps)} vessel end(s) on the surface; a network needs an inlet and an outlet "
                         "(a closed surface needs tube-like ends)", source=source)
    inlet_idx = _choose_inlets(eps, cfg.get("inlets"), False, 0, source)
    t = time.perf_counter()
    graph = _vmtk_graph(surf, seed_ids, inlet_idx, cap_center_ids=cap_ids, ds=step, genus=info.genus,
                        source=source, res=res, seed_xyz=[e.xyz for e in eps])
    res.timings["centerlines"] = time.perf_counter() - t
    t = time.perf_counter()
    tracing = Tracing(ds=step, src_tag="surface+vmtk", closed_ends=closed_ends, surface=poly)
    res.nodes, res.vessels = graph_to_network(graph, [eps[i].xyz for i in inlet_idx], tracing, res)
    _finish(res, cfg, source)
    res.timings["network"] = time.perf_counter() - t
    res.surface = poly
    res.timings["total"] = time.perf_counter() - t0
    res.info["genus"] = info.genus
    return res


def _cap_endpoints(surf, cap_ids, loops) -> list[Endpoint]:
    """One endpoint per open end: the cap centre matched to the loop, point_id = its index in the cap
    list, radius = the loop's mean distance from its barycentre."""
    eps = []
    for lp in loops:
        c = lp.mean(axis=0)
        rad = float(np.mean(np.linalg.norm(lp - c, axis=1)))
        # match the loop to its cap centre
        ci = min(range(len(cap_ids)), key=lambda i: np.linalg.norm(np.array(surf.GetPoint(cap_ids[i])) - c))
        eps.append(Endpoint(xyz=np.array(surf.GetPoint(cap_ids[ci])), point_id=ci, radius_mm=rad))
    eps.sort(key=lambda e: e.point_id)
    return eps


def from_centerlines(paths: list[Path], *, source: str, src_tag: str, cfg=None,
                     ds: float | None = None) -> MeasuredNetwork:
    """Centerlines read from a file (VMTK, Slicer): merged into a graph; inlet = largest radius end."""
    cfg = cfg or {}
    res = MeasuredNetwork()
    t0 = time.perf_counter()
    rmed = float(np.median(np.concatenate([p.r for p in paths])))
    step = ds or max(0.05, min(0.25, rmed / 10))
    # start with the longest line, so the first accepted line is a main trunk
    paths = sorted(paths, key=lambda p: -p.length)
    graph = build_graph(paths, step)
    ends = [n for n in graph.nodes if graph.degree(n) == 1]
    inl = cfg.get("inlets")
    if inl and not isinstance(inl[0], str):
        inlet_xyz = [np.asarray(p, float) for p in inl]
    else:
        def end_radius(n):
            for e in graph.edges.values():
                if e.a == n:
                    return float(np.median(e.r[: max(3, len(e.r) // 5)]))
                if e.b == n:
                    return float(np.median(e.r[-max(3, len(e.r) // 5):]))
            return 0.0
        inlet_xyz = [graph.nodes[max(ends, key=end_radius)]] if ends else []
    tracing = Tracing(ds=step, src_tag=src_tag, closed_ends=False)
    res.nodes, res.vessels = graph_to_network(graph, inlet_xyz, tracing, res)
    _finish(res, cfg, source)
    res.timings["network"] = time.perf_counter() - t0
    res.timings["total"] = time.perf_counter() - t0
    return res
