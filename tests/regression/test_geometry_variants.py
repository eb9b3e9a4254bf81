"""Variant anatomies of the circle of Willis, built from the real TopCoW 003 label maps (CT and MR,
tests/data/geometry/, see its README) by deleting, thinning, cutting or relabelling labels, the way
other patients' segmentations differ: no PComm, a hypoplastic (thin) PComm, A1 or AComm, no A1, no
AComm, a fetal PCA (no P1), a third A2 (label 15), an ICA or MCA label in two pieces, and several
separate systems (the MR map without its PComms, the case of issue 8).

The truth is computed here from the edited label array with numpy/scipy, not by the code under test:
the face-connected components (the separate systems), the labels present in each, which labels touch
(one-voxel dilation, 26-neighbourhood), and the cycle rank of the label-contact graph with the inlet
labels joined to one upstream node. Each variant's network must have unique names, one system per
component with the labels of that component, the connections of the label contacts, that cycle
rank, inlets where blood enters (the ICA and basilar ends, one per system without them), and no
fabricated vessel (each runs through voxels of its own label, inside its own component).
"""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

import vmtk  # noqa: E402,F401  (a missing geometry dependency must fail, not skip)
from scipy import ndimage  # noqa: E402

from cow_pipeline.anatomy import TOPCOW_LABELS  # noqa: E402
from cow_pipeline.cases import build_cases  # noqa: E402
from cow_pipeline.geometry import pipeline  # noqa: E402
from cow_pipeline.io.labelmap import LabelMap, read_labelmap  # noqa: E402
from cow_pipeline.io.network_json import network_dict  # noqa: E402
from cow_pipeline.io.vessel_table import NetworkSpec  # noqa: E402
from cow_pipeline.boundaries.ends import systems  # noqa: E402
from cow_pipeline.physics.boundary import PressureSource  # noqa: E402
from cow_pipeline.solver.start import mean_flow  # noqa: E402

from tests.conftest import PATIENTS  # noqa: E402

from .test_geometry_real import CUBE, DATA, _contact, _steps  # noqa: E402

BA, R_PCA, L_PCA, R_ICA, R_MCA, L_ICA, L_MCA, R_PCOMM, L_PCOMM, ACOMM, R_ACA, L_ACA, A2_3RD = (
    1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 15)
INLET_LABELS = {"R-ICA", "L-ICA", "BA"}


# ------------------------------------------------------------------------------------------ label edits
def _zero(a, *labels):
    out = a.copy()
    out[np.isin(out, labels)] = 0
    return out


def _relabel(a, old, new):
    out = a.copy()
    out[out == old] = new
    return out


def _delete_between(a, label, start, stop):
    """Delete the stretch of `label` from where it touches `start` to where it touches `stop`
    (the P1 between the basilar and the PComm, the A1 between the ICA and the AComm)."""
    m = a == label
    d = _steps(m, _contact(a, label, start))
    first = d[_contact(a, label, stop) & (d >= 0)].min()
    out = a.copy()
    out[m & (d >= 0) & (d < first)] = 0
    return out


def _thin(a, label):
    """A hypoplastic vessel: the label's voxels that face the background are removed (one voxel off
    the radius); voxels that touch other labels stay, so the vessel stays attached."""
    out = a.copy()
    out[ndimage.binary_dilation(a == 0) & (a == label)] = 0
    return out


def _border(a):
    b = np.zeros(a.shape, bool)
    b[[0, -1]] = True
    b[:, [0, -1]] = True
    b[:, :, [0, -1]] = True
    return b


def _gap(a, label, seeds, at, width=2):
    """Cut `label` in two: a gap of `width` voxel steps at fraction `at` of its geodesic length from
    `seeds` (to the farthest voxel)."""
    m = a == label
    d = _steps(m, seeds & m)
    k = int(at * d.max())
    out = a.copy()
    out[m & (d >= k) & (d < k + width)] = 0
    return out


def _gap_before(a, label, seeds, stop, width=2):
    """Cut `label` halfway between seeds and where it touches `stop` (the ICA between the image
    border and the PComm)."""
    m = a == label
    d = _steps(m, seeds & m)
    k = d[_contact(a, label, stop) & (d >= 0)].min() // 2
    out = a.copy()
    out[m & (d >= k) & (d < k + width)] = 0
    return out


VARIANTS = {
    # name: (map, edit, names the network must have, names it must not have)
    "mr_no_pcomms": ("mr", lambda a: _zero(a, R_PCOMM, L_PCOMM), {"R-PCA", "L-PCA", "BA", "AComm"},
                     {"R-P1", "L-P1", "R-P2", "L-P2"}),
    "ct_no_r_pcomm": ("ct", lambda a: _zero(a, R_PCOMM), {"R-PCA", "L-P1", "L-P2", "L-PComm"}, {"R-P1", "R-P2"}),
    "ct_thin_r_pcomm": ("ct", lambda a: _thin(a, R_PCOMM), {"R-PComm", "R-P1", "R-P2"}, set()),
    "ct_no_r_a1": ("ct", lambda a: _delete_between(a, R_ACA, R_ICA, ACOMM), {"R-A2", "L-A2", "AComm"}, {"R-A1"}),
    "ct_thin_r_a1": ("ct", lambda a: _thin(a, R_ACA), {"R-A1", "R-A2", "AComm"}, set()),
    "ct_no_acomm": ("ct", lambda a: _zero(a, ACOMM), {"R-ACA", "L-ACA"}, {"AComm", "R-A1", "R-A2"}),
    "ct_thin_acomm": ("ct", lambda a: _thin(a, ACOMM), {"AComm", "R-A1", "R-A2", "L-A2"}, set()),
    "ct_fetal_r_pca": ("ct", lambda a: _delete_between(a, R_PCA, BA, R_PCOMM), {"R-PComm", "R-P2", "L-P1"},
                       {"R-P1"}),
    "ct_third_a2": ("ct", lambda a: _relabel(a, L_ACA, A2_3RD), {"A2-3rd", "AComm", "R-A1"}, set()),
    "mr_l_mca_in_two": ("mr", lambda a: _gap(a, L_MCA, _contact(a, L_MCA, L_ICA), 0.3), {"L-MCA-1", "L-MCA-2"},
                        {"L-MCA"}),
    "ct_r_ica_in_two": ("ct", lambda a: _gap_before(a, R_ICA, _border(a), R_PCOMM), {"R-ICA-1", "R-ICA-3"},
                        {"R-ICA"}),
}


@pytest.fixture(scope="module")
def maps():
    return {"ct": read_labelmap(DATA / "topcow_ct_roi_003.nii.gz"),
            "mr": read_labelmap(DATA / "topcow_mr_roi_003.nii.gz")}


# ------------------------------------------------------------------------------------------ truth
def _truth(a):
    """Per face-connected component: labels present, touching label pairs, cycle rank with heart."""
    comp, n = ndimage.label(a > 0)
    sizes = np.bincount(comp.ravel())[1:]
    out = []
    for c in range(1, n + 1):
        sub = np.where(comp == c, a, 0)
        present = {TOPCOW_LABELS[int(v)] for v in np.unique(sub) if v}
        touch = set()
        for lab in np.unique(sub[sub > 0]):
            for o in np.unique(sub[ndimage.binary_dilation(sub == lab, CUBE)]):
                if o and o != lab:
                    touch.add(frozenset((TOPCOW_LABELS[int(lab)], TOPCOW_LABELS[int(o)])))
        out.append({"id": c, "size": int(sizes[c - 1]), "labels": present, "touch": touch})
    # cycle rank of all components' label graphs, the inlet labels (or one label of a component
    # without any) joined to one heart node
    h = nx.MultiGraph()
    for t in out:
        h.add_nodes_from((t["id"], lab) for lab in t["labels"])
        h.add_edges_from(((t["id"], x), (t["id"], y)) for x, y in map(tuple, t["touch"]))
        ins = sorted(t["labels"] & INLET_LABELS) or [sorted(t["labels"])[0]]
        h.add_edges_from(("heart", (t["id"], lab)) for lab in ins)
    rank = h.number_of_edges() - h.number_of_nodes() + nx.number_connected_components(h)
    return comp, out, rank


def _voxel(lm, xyz):
    """Nearest voxel index (z, y, x) of LPS points, from the map's own affine."""
    ijk = np.linalg.solve(lm.direction @ np.diag(lm.spacing), (np.atleast_2d(xyz) - lm.origin).T).T
    ijk = np.clip(np.rint(ijk).astype(int), 0, np.array(lm.labels.shape[::-1]) - 1)
    return ijk[:, 2], ijk[:, 1], ijk[:, 0]


def _own_label_run_mm(lm, a, v):
    """Longest stretch (mm) of a vessel's centerline that runs within one voxel of its own label."""
    lid = next(k for k, name in TOPCOW_LABELS.items() if name == v.label)
    inside = ndimage.binary_dilation(a == lid, CUBE)[_voxel(lm, v.centerline_mm)]
    step = np.linalg.norm(np.diff(v.centerline_mm, axis=0), axis=1)
    best = run = 0.0
    for ok, ds in zip(inside[1:] & inside[:-1], step):
        run = run + ds if ok else 0.0
        best = max(best, run)
    return best


def check_variant(lm, a, res, must, must_not):
    comp, truth, rank = _truth(a)
    assert min(t["size"] for t in truth) >= 0.02 * max(t["size"] for t in truth)  # no island the stage drops
    names = [v.name for v in res.vessels]
    assert len(names) == len(set(names)), sorted(names)
    assert must <= set(names), (must - set(names), sorted(names))
    assert not must_not & set(names), (must_not & set(names), sorted(names))
    # systems: node ids s1n.., s2n.. (one system: n..)
    system_of = {n.id: (n.id.split("n")[0] or "s1") for n in res.nodes}
    systems = sorted(set(system_of.values()))
    assert len(systems) == len(truth), (systems, [t["labels"] for t in truth])
    kinds = {n.id: n.kind for n in res.nodes}
    matched = set()
    for s_ in systems:
        vs = [v for v in res.vessels if system_of[v.from_node] == s_]
        # the component the system runs through (every centerline point of every vessel)
        ids = np.concatenate([comp[_voxel(lm, v.centerline_mm)] for v in vs])
        ids = ids[ids > 0]  # a centerline end point on the wall may round to a background voxel
        c = int(ids[0])
        assert (ids == c).all(), (s_, np.bincount(ids))
        t = next(t for t in truth if t["id"] == c)
        matched.add(c)
        assert {v.label for v in vs} == t["labels"], (s_, {v.label for v in vs}, t["labels"])
        for v in vs:
            run = _own_label_run_mm(lm, a, v)
            assert run >= 0.5 * v.length_mm, (v.name, run, v.length_mm)
        # connections: every touching label pair meets at a node; at every node each label touches
        # (or equals) the label of another vessel there
        at_node: dict[str, list[str]] = {}
        for v in vs:
            for n in (v.from_node, v.to_node):
                at_node.setdefault(n, []).append(v.label)
        shared = set()
        for labels in at_node.values():
            shared |= {frozenset((x, y)) for x in labels for y in labels if x != y}
            if len(labels) > 1:
                for i, x in enumerate(labels):
                    others = labels[:i] + labels[i + 1:]
                    assert any(y == x or frozenset((x, y)) in t["touch"] for y in others), (s_, x, labels)
        assert t["touch"] <= shared, (s_, t["touch"] - shared)
        # inlets: the ICA and basilar ends of the system, else exactly one
        inlet_labels = sorted(v.label for v in vs if kinds[v.from_node] == "inlet")
        expect = sorted(t["labels"] & INLET_LABELS)
        if expect:
            assert inlet_labels == expect, (s_, inlet_labels, expect)
        else:
            assert len(inlet_labels) == 1, (s_, inlet_labels)
    assert matched == {t["id"] for t in truth}
    g = nx.MultiGraph()
    for v in res.vessels:
        g.add_edge(v.from_node, v.to_node)
    g.add_edges_from(("heart", n) for n, k in kinds.items() if k == "inlet")
    assert g.number_of_edges() - g.number_of_nodes() + nx.number_connected_components(g) == rank


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_variant_anatomy(maps, variant):
    which, edit, must, must_not = VARIANTS[variant]
    base = maps[which]
    a = edit(base.labels)
    assert not np.array_equal(a, base.labels)
    lm = LabelMap(labels=a, spacing=base.spacing, origin=base.origin, direction=base.direction, source=variant,
                  topcow=True)
    res = pipeline.from_labelmap(lm)
    check_variant(lm, a, res, must, must_not)
    # the network the stage writes passes its own contract check (issue 8 stopped here, exit 2,
    # "duplicate vessel name")
    net = network_dict(res.node_rows(), res.vessel_rows(), source=variant)
    assert [v["name"] for v in net["vessels"]] == [v.name for v in res.vessels]
    if variant not in NO_INLET_LABEL:
        check_bundled_set_up_runs(which, net)


# variants with a separate system that no inflow trunk (R-ICA, L-ICA, BA) feeds: the distal L-MCA piece;
# the CT patient's left ACA (it has no left A1) cut off by a missing AComm; the anterior complex cut off by a
# missing right A1 (the CT has no left A1). Where their blood comes from is not in the image: the set-up must
# say so and carry no flow there (test below)
NO_INLET_LABEL = {"mr_l_mca_in_two": "L-MCA-2", "ct_no_acomm": "L-ACA", "ct_no_r_a1": "R-A2"}


# the bundled TopCoW patients' set-up, as written, with no edit: flows that follow territory demand
BUNDLED = {"ct": PATIENTS / "topcow_ct_roi_003" / "patient.yaml", "mr": PATIENTS / "topcow_mr_roi_003" / "patient.yaml"}


def check_bundled_set_up_runs(which, net):
    """Every inlet of an inflow trunk is a pressure source; in every separate system the sources' inflow (the
    mean model the solver starts from) is its own outlets' demand, and each territory with an outlet draws
    Zarrinkoob's share of 717 ml/min where a trunk reaches it."""
    case = build_cases(BUNDLED[which], network_spec=NetworkSpec.from_network_dict(net))[0]
    d = case.metadata["demand"]
    kinds = {n["id"]: n["kind"] for n in net["nodes"]}
    label_at = {v["from"]: v["label"] for v in net["vessels"]}
    sources = {b.node for b in case.boundaries if isinstance(b, PressureSource)}
    assert sources == {n for n, k in kinds.items() if k == "inlet" and label_at[n] in INLET_LABELS}
    system = systems(case.network)
    flow = mean_flow(case)
    drawn, fed = {}, {}
    for o in d["outlets"]:
        drawn[system[o["node"]]] = drawn.get(system[o["node"]], 0.0) + flow.q_ml_s[o["vessel"]]
    for r in d["inlets"]:
        fed[system[r["node"]]] = fed.get(system[r["node"]], 0.0) + r["expected_ml_s"]
    assert fed == pytest.approx({k: q for k, q in drawn.items() if k in fed}, rel=1e-9, abs=1e-12)
    for t in d["territories"]:
        if t["status"] == "met":
            share = {"MCA": 0.21, "ACA": 0.12, "PCA": 0.08}[t["territory"][2:]]
            assert t["demand_ml_s"] == pytest.approx(share * 717 / 60, rel=1e-12), t


@pytest.mark.parametrize("variant", sorted(NO_INLET_LABEL))
def test_a_piece_no_trunk_feeds_is_named_and_carries_no_flow(maps, variant):
    """A separate system that no inflow trunk feeds: the bundled set-up cannot know where its blood comes
    from, so the piece is held at the mean pressure with no flow and named (a territory it alone reaches is
    'not reached'), not given a flow of its own."""
    which, edit, _, _ = VARIANTS[variant]
    base = maps[which]
    lm = LabelMap(labels=edit(base.labels), spacing=base.spacing, origin=base.origin, direction=base.direction,
                  source=variant, topcow=True)
    res = pipeline.from_labelmap(lm)
    net = network_dict(res.node_rows(), res.vessel_rows(), source=variant)
    case = build_cases(BUNDLED[which], network_spec=NetworkSpec.from_network_dict(net))[0]
    d = case.metadata["demand"]
    cut = next(u for u in d["unperfused"] if NO_INLET_LABEL[variant] in u["vessels"])
    assert "no inflow trunk" in cut["reason"]
    flow = mean_flow(case)
    assert max(abs(flow.q_ml_s[v]) for v in cut["vessels"]) < 1e-9
