"""Real data through the geometry stage (files copied into tests/data/geometry/, see its README).

- TopCoW `topcow_ct_roi_003` (Yang et al. 2023, arXiv:2312.17670; CoWBenchmark/TopCoW_Eval_Metrics
  test assets): the expected vessels and their connections are read from the label map itself in
  the test (which labels are present, which touch), not from the code under test.
- VMTK carotid bifurcation surface and VMTK's own centerlines of it after vmtkbranchextractor
  (vmtk/vmtk-test-data): our three branches must agree with VMTK's groups within 10 % in radius.
"""

from __future__ import annotations

import json
from pathlib import Path

import networkx as nx
import numpy as np
import pytest

import vmtk  # noqa: E402,F401  (a missing geometry dependency must fail, not skip)
import SimpleITK as sitk  # noqa: E402
from scipy import ndimage  # noqa: E402

from cow_pipeline.anatomy import TOPCOW_LABELS  # noqa: E402
from cow_pipeline.anatomy.variant import variant_of_network  # noqa: E402
from cow_pipeline.geometry import pipeline, run_geometry  # noqa: E402
from cow_pipeline.io.labelmap import read_labelmap  # noqa: E402
from cow_pipeline.io.network_json import read_network_spec  # noqa: E402
from cow_pipeline.io.variant_json import read_variant  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "data" / "geometry"
TOPCOW = DATA / "topcow_ct_roi_003.nii.gz"
TOPCOW_MR = DATA / "topcow_mr_roi_003.nii.gz"
CAROTID = DATA / "aorta-surface-open-ends.stl"
CAROTID_CL = DATA / "aorta-centerline-branches.vtp"


@pytest.fixture(scope="module")
def topcow():
    return pipeline.from_labelmap(read_labelmap(TOPCOW))


def _label_truth():
    """Labels present and label pairs that touch (26-neighbourhood), straight from the image."""
    a = sitk.GetArrayFromImage(sitk.ReadImage(str(TOPCOW)))
    present = {int(v) for v in np.unique(a) if v}
    touch = set()
    for lab in present:
        grown = ndimage.binary_dilation(a == lab, structure=np.ones((3, 3, 3)))
        for o in np.unique(a[grown]):
            if o and o != lab:
                touch.add(frozenset((TOPCOW_LABELS[lab], TOPCOW_LABELS[int(o)])))
    return {TOPCOW_LABELS[v] for v in present}, touch


def test_topcow_every_label_becomes_a_vessel(topcow):
    present, _ = _label_truth()
    assert present == {"BA", "R-PCA", "L-PCA", "R-ICA", "R-MCA", "L-ICA", "L-MCA", "R-PComm", "L-PComm", "AComm",
                       "R-ACA", "L-ACA"}
    assert {v.label for v in topcow.vessels} == present
    names = {v.name for v in topcow.vessels}
    for want in ("R-MCA", "L-MCA", "R-A1", "R-A2", "L-A2", "AComm", "R-PComm", "L-PComm", "R-P1", "L-P1", "R-P2",
                 "L-P2", "BA"):
        assert want in names, (want, sorted(names))
    assert any(n.startswith("R-ICA") for n in names) and any(n.startswith("L-ICA") for n in names)


def test_topcow_connections_match_the_label_map(topcow):
    """Every pair of labels that touch in the image meets at a network node, and at every node each
    vessel's label touches (or equals) the label of another vessel there."""
    _, touch = _label_truth()
    at_node: dict[str, list] = {}
    for v in topcow.vessels:
        for n in (v.from_node, v.to_node):
            at_node.setdefault(n, []).append(v.label)
    shared = set()
    for labels in at_node.values():
        for a in labels:
            for b in labels:
                if a != b:
                    shared.add(frozenset((a, b)))
        if len(labels) > 1:
            for i, a in enumerate(labels):
                others = labels[:i] + labels[i + 1:]
                assert any(b == a or frozenset((a, b)) in touch for b in others), (a, labels)
    assert touch <= shared, touch - shared


def test_topcow_inlets_and_ring(topcow):
    """Inlets are both ICAs and the basilar; the ring through both PComms closes as a loop.

    In this segmentation the left ACA label touches only the AComm (no left A1: checked from the
    image in test_topcow_connections_match_the_label_map), so the anterior half of the circle is open
    and the only loops are the ones through the heart: with the three inlets joined to one upstream
    node the network has exactly the cycle rank of the image's label-contact graph joined the same way.
    """
    kinds = {n.id: n.kind for n in topcow.nodes}
    inlet_labels = sorted(v.label for v in topcow.vessels if kinds[v.from_node] == "inlet")
    assert inlet_labels == ["BA", "L-ICA", "R-ICA"]
    g = nx.MultiGraph()
    for v in topcow.vessels:
        g.add_edge(v.from_node, v.to_node, label=v.label)
    for n, k in kinds.items():
        if k == "inlet":
            g.add_edge("heart", n, label="heart")
    rank = g.number_of_edges() - g.number_of_nodes() + nx.number_connected_components(g)
    _, touch = _label_truth()
    h = nx.Graph()
    h.add_edges_from(tuple(p) for p in touch)
    h.add_edges_from(("heart", lab) for lab in ("R-ICA", "L-ICA", "BA"))
    assert rank == h.number_of_edges() - h.number_of_nodes() + nx.number_connected_components(h) == 2
    # the posterior ring: R-ICA -> R-PComm -> R-P1 -> BA -> L-P1 -> L-PComm -> L-ICA, all connected
    basis = nx.cycle_basis(nx.Graph(g))
    on_cycles = set()
    for cyc in basis:
        for u, w in zip(cyc, cyc[1:] + cyc[:1]):
            for d in g.get_edge_data(u, w, default={}).values():
                on_cycles.add(d["label"])
    assert {"R-PComm", "L-PComm", "R-PCA", "L-PCA", "BA", "R-ICA", "L-ICA"} <= on_cycles


def test_topcow_radii_physiological(topcow):
    """Issue 3: radii "about 0.5 to 2.5 mm". VMTK's maximum inscribed sphere radius must lie in
    [0.5, 2.5] mm, except for the left P1, which the image itself draws one voxel (0.504 mm) in radius
    (its local radius from the distance transform, read here): measured away from its junctions, its
    inscribed sphere, which reads low on a segmented surface (docs/geometry.md), must be within 5 % of
    the image's thinnest. The area-equivalent radius (what the network carries) is never smaller and,
    in an oval ICA, a little larger: "about" is read as 10 % either side, [0.45, 2.75] mm. The fitted
    end radii r_p, r_d of (2.11) are extrapolated past the junctions, so they are held to
    [0.3, 3.0] mm."""
    img = sitk.ReadImage(str(TOPCOW))
    a = sitk.GetArrayFromImage(img)
    edt = ndimage.distance_transform_edt(a > 0, sampling=img.GetSpacing()[::-1])
    l_p1 = _local_radii(a, edt, 3, start=1, stop=9)  # the L-PCA from the basilar to the L-PComm
    assert l_p1.min() == pytest.approx(img.GetSpacing()[0])
    low = {"L-P1": min(0.5, 0.95 * l_p1.min())}
    for v in topcow.vessels:
        assert low.get(v.name, 0.5) <= v.r_inscribed_mean_mm <= 2.5, (v.name, v.r_inscribed_mean_mm)
        assert 0.45 <= v.r_mean_mm <= 2.75, (v.name, v.r_mean_mm)
        for k in ("r_proximal_mm", "r_distal_mm"):
            assert 0.3 <= getattr(v, k) <= 3.0, (v.name, k, getattr(v, k))
        assert v.length_mm > 1.0


def test_topcow_run_geometry_writes_contract(tmp_path):
    """network.json, vessels.csv, qc.png and variant.json: the circle's variant from the label map is
    TopCoW's ground truth for case 003 (test_assets/edg_metrics/topcow_ct_003.yml: no left A1), and the
    traced network's vessels give the same entries."""
    out = tmp_path / "geometry"
    run_geometry(TOPCOW, out)
    variant = read_variant(out / "variant.json")
    assert (variant.source, variant.anterior_variant, variant.posterior_variant) == (
        "labelmap", "Var_Ant_0_1_0_1", "Var_Pos_1_1_1_1")
    assert variant.description == "no left A1"
    assert variant_of_network(read_network_spec(out / "network.json").vessels).entries == variant.entries
    net = json.loads((out / "network.json").read_text())
    assert {n["kind"] for n in net["nodes"]} == {"inlet", "outlet", "junction"}
    for v in net["vessels"]:
        assert set(v) >= {"name", "label", "from", "to", "length_mm", "r_proximal_mm", "r_distal_mm",
                          "taper_k_per_cm", "source"}
        L_cm = v["length_mm"] / 10
        assert v["taper_k_per_cm"] == pytest.approx(np.log(v["r_proximal_mm"] / v["r_distal_mm"]) / L_cm, abs=1e-4)
    rows = (out / "vessels.csv").read_text().strip().splitlines()
    assert len(rows) == len(net["vessels"]) + 1
    assert rows[0].split(",")[-2:] == ["tortuosity", "qc_flags"] and "r_median_mm" in rows[0].split(",")
    assert all(isinstance(v["qc_flags"], str) for v in net["vessels"])
    png = (out / "qc.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary files left


@pytest.fixture(scope="module")
def topcow_mr():
    with pytest.warns(UserWarning, match="3 separate systems"):
        return pipeline.from_labelmap(read_labelmap(TOPCOW_MR))


def test_topcow_mr_separate_systems_keep_their_inlets(topcow_mr):
    """The MRA segmentation of the same patient is in three face-connected parts (counted here from the
    image): the circle and two pieces of the ICAs (one touches the rest only at a voxel corner). Each
    is a system with its own inlet, names are unique over all of them, nothing is dropped."""
    a = sitk.GetArrayFromImage(sitk.ReadImage(str(TOPCOW_MR)))
    comp, n_comp = ndimage.label(a > 0)
    assert n_comp == 3
    pieces = [{TOPCOW_LABELS[int(v)] for v in np.unique(a[comp == c]) if v} for c in (1, 2, 3)]
    assert sorted(map(sorted, pieces)) == sorted(map(sorted, [{"L-ICA"}, {"R-ICA"}, set(TOPCOW_LABELS.values())
                                                             - {"A2-3rd"}]))
    res = topcow_mr
    assert not any("kept the largest" in w for w in res.warnings)
    names = [v.name for v in res.vessels]
    assert len(names) == len(set(names)), sorted(names)
    present = {TOPCOW_LABELS[int(v)] for v in np.unique(a) if v}
    assert {v.label for v in res.vessels} == present
    kinds = {n.id: n.kind for n in res.nodes}
    systems = {n.split("n")[0] for n in kinds}
    assert systems == {"s1", "s2", "s3"}
    inlets = {s_: sorted(v.label for v in res.vessels
                         if kinds[v.from_node] == "inlet" and v.from_node.startswith(s_ + "n")) for s_ in systems}
    assert inlets == {"s1": ["BA", "L-ICA", "R-ICA"], "s2": ["L-ICA"], "s3": ["R-ICA"]}
    assert {"R-ICA-1", "R-ICA-2", "R-ICA-3", "L-ICA-1", "L-ICA-2", "L-ICA-3"} <= set(names)


def _network_topology(res):
    """Label pairs that meet at a network node, and the cycle rank with the inlets joined to a heart."""
    at_node: dict[str, set] = {}
    for v in res.vessels:
        for n in (v.from_node, v.to_node):
            at_node.setdefault(n, set()).add(v.label)
    pairs = {frozenset((x, y)) for labels in at_node.values() for x in labels for y in labels if x != y}
    g = nx.MultiGraph()
    for v in res.vessels:
        g.add_edge(v.from_node, v.to_node)
    g.add_edges_from(("heart", n.id) for n in res.nodes if n.kind == "inlet")
    return pairs, g.number_of_edges() - g.number_of_nodes() + nx.number_connected_components(g)


def test_topcow_ct_and_mr_give_the_same_topology(topcow, topcow_mr):
    """CT and MR of one patient: the images have the same label contacts (read from both here); the
    two networks join every one of them, have the same loops (cycle rank 2 with the inlets joined)
    and the same inlets of the circle."""
    a_mr = sitk.GetArrayFromImage(sitk.ReadImage(str(TOPCOW_MR)))
    _, touch_ct = _label_truth()
    touch_mr = set()
    for lab in {int(v) for v in np.unique(a_mr) if v}:
        for o in np.unique(a_mr[ndimage.binary_dilation(a_mr == lab, structure=np.ones((3, 3, 3)))]):
            if o and o != lab:
                touch_mr.add(frozenset((TOPCOW_LABELS[lab], TOPCOW_LABELS[int(o)])))
    assert touch_ct == touch_mr
    pairs_ct, rank_ct = _network_topology(topcow)
    pairs_mr, rank_mr = _network_topology(topcow_mr)
    assert touch_ct <= pairs_ct and touch_mr <= pairs_mr
    assert pairs_ct & touch_ct == pairs_mr & touch_mr
    assert rank_ct == rank_mr == 2
    kinds = {n.id: n.kind for n in topcow_mr.nodes}
    circle = sorted(v.label for v in topcow_mr.vessels
                    if v.from_node.startswith("s1n") and kinds[v.from_node] == "inlet")
    kinds_ct = {n.id: n.kind for n in topcow.nodes}
    assert circle == sorted(v.label for v in topcow.vessels if kinds_ct[v.from_node] == "inlet")


CUBE = np.ones((3, 3, 3), bool)


def _steps(mask, seeds):
    """Geodesic distance in voxel steps (26-neighbourhood) inside mask from seeds; -1 unreachable."""
    d = np.full(mask.shape, -1, int)
    front = seeds & mask
    d[front] = 0
    k = 0
    while front.any():
        k += 1
        front = ndimage.binary_dilation(front, CUBE) & mask & (d < 0)
        d[front] = k
    return d


def _contact(a, label, other):
    """Voxels of `label` next to voxels of `other`."""
    return ndimage.binary_dilation(a == other, CUBE) & (a == label)


def _local_radii(a, edt, label, start, stop=None):
    """The label's radius along its length, from the image: the widest inscribed sphere (distance
    transform of the mask) among its voxels at each geodesic step from where it touches `start`, up to
    where it touches `stop` (or its far end)."""
    m = a == label
    d = _steps(m, _contact(a, label, start))
    last = d[_contact(a, label, stop) & (d >= 0)].min() if stop else d.max() + 1
    return np.array([edt[m & (d == k)].max() for k in range(last) if (m & (d == k)).any()])


def test_topcow_radius_qc_of_the_issue(topcow):
    """Issue 8: R-P1 ran from 0.42 mm at the basilar tip to 1.41 mm (k = -1.74 /cm) and the 3.5 mm AComm
    had r = 1.82 mm, wider than either A1, without a warning. What the image says (read here: radii
    along each label from the distance transform of the mask): R-P1's radius lies between 0.5 and 0.9 mm
    (voxel-quantised); the AComm label spans a single voxel step between the two ACA labels, so none of
    it lies outside the junctions, and its widest inscribed sphere exceeds the radius of both ACAs
    along their length. So R-P1 must stay within that range (half a 0.5 mm voxel either side) with a
    profile flag, and the AComm must be flagged as wider than the vessels it joins."""
    img = sitk.ReadImage(str(TOPCOW))
    a = sitk.GetArrayFromImage(img)
    edt = ndimage.distance_transform_edt(a > 0, sampling=img.GetSpacing()[::-1])
    by = {v.name: v for v in topcow.vessels}
    p1 = _local_radii(a, edt, 2, start=1, stop=8)  # R-PCA from the basilar to the R-PComm
    assert 0.45 <= p1.min() and p1.max() <= 0.95
    v = by["R-P1"]
    for k in ("r_proximal_mm", "r_distal_mm", "r_median_mm"):
        assert p1.min() - 0.25 <= getattr(v, k) <= p1.max() + 0.25, (k, getattr(v, k), p1)
    assert "profile_2x" in v.qc_flags.split(";")
    acomm = _local_radii(a, edt, 10, start=11, stop=12)
    assert len(acomm) == 1
    a1, l_aca = _local_radii(a, edt, 11, start=4, stop=10), _local_radii(a, edt, 12, start=10)
    assert acomm.max() > 1.1 * max(np.median(a1), np.median(l_aca))
    assert "comm_wider" in by["AComm"].qc_flags.split(";")
    assert any("implausible radius" in w and "R-P1" in w and "AComm" in w for w in topcow.warnings)


def test_topcow_implausible_radius_median_option(tmp_path, topcow):
    """`geometry_options: {implausible_radius: median}`: every flagged vessel gets r_p = r_d = its median
    radius and k = 0, and says so; unflagged vessels are as without the option. vessels.csv with the
    QC columns is read back by the vessel-table reader."""
    y = tmp_path / "patient.yaml"
    y.write_text("patient: p\ngeometry_options: {inlets: [R-ICA, L-ICA, BA], implausible_radius: median}\n")
    out = tmp_path / "g"
    with pytest.warns(UserWarning, match="replaced by their median radius"):
        run_geometry(TOPCOW, out, patient_yaml=y, qc=False)
    net = json.loads((out / "network.json").read_text())
    keep = {v.name: v for v in topcow.vessels}
    flagged = [v for v in net["vessels"] if v["qc_flags"]]
    assert {v["name"] for v in flagged} == {n for n, v in keep.items() if v.qc_flags}
    for v in net["vessels"]:
        k = keep[v["name"]]
        if v["qc_flags"]:
            assert v["qc_flags"] == k.qc_flags + ";radius_median"
            assert v["r_proximal_mm"] == v["r_distal_mm"] == pytest.approx(k.r_median_mm, abs=1e-6)
            assert v["taper_k_per_cm"] == 0.0
        else:
            assert v["r_proximal_mm"] == pytest.approx(k.r_proximal_mm, abs=1e-6)
            assert v["r_distal_mm"] == pytest.approx(k.r_distal_mm, abs=1e-6)
    spec = read_network_spec(out / "vessels.csv")
    assert [r.name for r in spec.vessels] == [v["name"] for v in net["vessels"]]
    by = {r.name: r for r in spec.vessels}
    assert by["AComm"].r_proximal_mm == pytest.approx(keep["AComm"].r_median_mm, abs=1e-5)  # 1e-6 cm


# ------------------------------------------------------------------------------------------ carotid
def _vmtk_groups():
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy

    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(str(CAROTID_CL))
    r.Update()
    p = r.GetOutput()
    rad = vtk_to_numpy(p.GetPointData().GetArray("MaximumInscribedSphereRadius"))
    pts = vtk_to_numpy(p.GetPoints().GetData())
    gid = vtk_to_numpy(p.GetCellData().GetArray("GroupIds"))
    blank = vtk_to_numpy(p.GetCellData().GetArray("Blanking"))
    groups = {}
    for c in range(p.GetNumberOfCells()):
        if blank[c]:
            continue
        ids = [p.GetCell(c).GetPointId(i) for i in range(p.GetCell(c).GetNumberOfPoints())]
        groups.setdefault(int(gid[c]), []).append((pts[ids], rad[ids]))
    out = {}
    for g, parts in groups.items():
        xyz, r = max(parts, key=lambda t: len(t[0]))  # one copy of a shared group
        out[g] = (xyz, float(np.mean(r)))
    return out


@pytest.mark.parametrize("source", ["surface", "centerlines"])
def test_carotid_three_branches_match_vmtk(source):
    if source == "surface":
        from cow_pipeline.io.surface import read_surface

        res = pipeline.from_surface(read_surface(CAROTID), source=str(CAROTID))
    else:
        from cow_pipeline.io.centerlines import read_centerline_polydata

        res = pipeline.from_centerlines(read_centerline_polydata(CAROTID_CL), source=str(CAROTID_CL),
                                        src_tag="centerlines")
    assert len(res.vessels) == 3
    kinds = sorted(n.kind for n in res.nodes)
    assert kinds == ["inlet", "junction", "outlet", "outlet"]
    ref = _vmtk_groups()
    assert len(ref) == 3
    for g, (xyz, r_ref) in ref.items():
        mid = xyz[len(xyz) // 2]
        v = min(res.vessels, key=lambda v: np.min(np.linalg.norm(v.centerline_mm - mid, axis=1)))
        r_ours = v.r_inscribed_mean_mm if v.r_inscribed_mean_mm is not None else v.r_mean_mm
        assert r_ours == pytest.approx(r_ref, rel=0.10), (g, v.name, r_ours, r_ref)
        assert v.r_mean_mm == pytest.approx(r_ref, rel=0.10), (g, v.name, v.r_mean_mm, r_ref)
    # the inlet is the common carotid, the widest end
    inlet = next(n.id for n in res.nodes if n.kind == "inlet")
    cca = next(v for v in res.vessels if v.from_node == inlet)
    assert cca.r_mean_mm == max(v.r_mean_mm for v in res.vessels)
