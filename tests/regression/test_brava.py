"""BraVa whole-brain arterial trees (Wright et al. 2013, NeuroImage 82:170; tests/data/brava/README.md)
through the SWC path of the geometry stage.

The expected numbers come from the files themselves, computed here without the code under test (the
points' parent links: segment lengths, ends, branch points), and from anatomy: the six territory
codes must land on the side of their own centroid, the ACA pair anterior and superior of the PCA
pair, the MCA pair lateral of both; the ICAs and the basilar artery are the inflow ends (BraVa cuts
the circle of Willis open, so two of the three inflow trunks end as leaves of the tree).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from cow_pipeline.anatomy import TERRITORIES
from cow_pipeline.geometry import run_geometry
from cow_pipeline.geometry.swc import from_swc
from cow_pipeline.io.network_json import read_network
from cow_pipeline.io.swc import read_swc

DATA = Path(__file__).resolve().parents[1] / "data" / "brava"
SUBJECTS = {"BG0003": DATA / "BG0003_ColorCoded.CNG.swc", "BG0002": DATA / "BG0002records.swc"}
#: docs/geometry.md "SWC": the code table worked out from the centroids (the same in both subjects)
CODE_TABLE = {2: "R-ACA", 3: "R-MCA", 4: "L-MCA", 5: "L-ACA", 6: "R-PCA", 7: "L-PCA"}


def _file_facts(path):
    """Straight from the columns: total segment length, ends and nodes of the tree (a point at its
    parent's coordinates is the same point)."""
    a = np.loadtxt(path, comments="#")
    ids, xyz, par = a[:, 0].astype(int), a[:, 2:5], a[:, 6].astype(int)
    idx = {i: k for k, i in enumerate(ids)}
    pk = np.array([idx.get(p, -1) for p in par])
    has = pk >= 0
    seg = np.linalg.norm(xyz[has] - xyz[pk[has]], axis=1)
    # undirected degree of each distinct point (copies merged into the point they copy)
    rep = np.arange(len(ids))
    for k in range(len(ids)):
        if pk[k] >= 0 and np.linalg.norm(xyz[k] - xyz[pk[k]]) == 0:
            rep[k] = rep[pk[k]]
    deg = np.zeros(len(ids), int)
    for k in range(len(ids)):
        if pk[k] >= 0 and rep[k] == k:
            deg[k] += 1
            deg[rep[pk[k]]] += 1
    nodes = int(np.sum((deg != 2) & (deg > 0)))
    return {"length_mm": float(seg.sum()), "ends": int(np.sum(deg == 1)), "vessels": nodes - 1,
            "xyz": xyz, "types": a[:, 1].astype(int)}


@pytest.fixture(scope="module", params=sorted(SUBJECTS))
def subject(request):
    path = SUBJECTS[request.param]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = from_swc(read_swc(path))
    return request.param, path, res, _file_facts(path)


def test_vessels_ends_and_length(subject):
    name, _, res, facts = subject
    assert len(res.vessels) == facts["vessels"]  # every run between branch points / ends, nothing merged
    ends = [n for n in res.nodes if n.kind in ("inlet", "outlet")]
    assert len(ends) == facts["ends"] and 107 <= len(ends) <= 111
    total = sum(v.length_mm for v in res.vessels)
    assert total == pytest.approx(facts["length_mm"], rel=1e-9)
    assert 7400.0 <= total <= 8000.0  # BraVa: about 7.5-7.9 m per subject
    assert len({v.name for v in res.vessels}) == len(res.vessels)


def test_inlets_are_the_root_trunk_and_the_other_two_trunks(subject):
    name, _, res, facts = subject
    inlets = res.info["inlets"]
    assert sorted(i["label"] for i in inlets) == ["BA", "L-ICA", "R-ICA"]
    assert [i["why"] for i in inlets][0] == "root trunk"  # BraVa's root lies inside the R-ICA
    r = {i["label"]: i["r_mm"] for i in inlets}
    assert r["BA"] < min(r["R-ICA"], r["L-ICA"]) and 1.0 <= r["BA"] <= 1.5 and 1.5 <= r["R-ICA"] <= 2.5
    # every inlet is a leaf of code 0 at the inferior edge of the tree
    xyz, sup = facts["xyz"], np.asarray(res.info["frame"]["superior"])
    lowest = float(np.min(xyz @ sup))
    for i in inlets:
        assert float(np.asarray(i["xyz_mm"]) @ sup) < lowest + 0.25 * float(np.ptp(xyz @ sup))
    kinds = {n.id: n.kind for n in res.nodes}
    for v in res.vessels:
        if v.label in ("R-ICA", "L-ICA", "BA"):
            assert kinds[v.from_node] == "inlet"


def test_territory_codes_from_the_coordinates(subject):
    name, _, res, facts = subject
    table = {row["code"]: row["territory"] for row in res.info["territory_codes"]}
    assert table == CODE_TABLE
    fr = res.info["frame"]
    right, ant, sup = (np.asarray(fr[k]) for k in ("right", "anterior", "superior"))
    cen = {t: facts["xyz"][facts["types"] == c].mean(axis=0) for c, t in table.items()}
    mid = 0.5 * (cen["R-MCA"] + cen["L-MCA"])
    for t in TERRITORIES:
        side = float((cen[t] - mid) @ right)
        assert (side > 0) == t.startswith("R-"), (t, side)
    for s in "RL":
        assert float(cen[f"{s}-ACA"] @ ant) > float(cen[f"{s}-PCA"] @ ant) + 40  # ACA anterior of PCA
        assert float(cen[f"{s}-ACA"] @ sup) > float(cen[f"{s}-PCA"] @ sup) + 15  # ... and superior
        lat = abs(float((cen[f"{s}-MCA"] - mid) @ right))
        assert lat > 2 * max(abs(float((cen[f"{s}-{t}"] - mid) @ right)) for t in ("ACA", "PCA"))
    # the vessel labels: all six territories, each vessel on its territory's side of the midline
    labels = {v.label for v in res.vessels}
    assert set(TERRITORIES) <= labels and {"R-ICA", "L-ICA", "BA", "CoW"} <= labels
    for v in res.vessels:
        if v.territory:
            assert v.territory == v.label
            side = float((np.mean(v.centerline_mm, axis=0) - mid) @ right)
            if abs(side) > 10.0:  # ACA branches cross the midline by a few mm
                assert (side > 0) == v.label.startswith("R-"), (v.name, side)
    # the inlet trunks' sides
    for i in res.info["inlets"]:
        off = float((np.asarray(i["xyz_mm"]) - mid) @ right)
        if i["label"] == "BA":
            assert abs(off) < 10.0
        else:
            assert (off > 0) == (i["label"] == "R-ICA")


def test_radii_and_qc(subject):
    """Radii stay within the file's radii (+- half its 0.31 mm step), and the QC flags only vessels
    that are implausible whatever the rounding (BG0003: L-ACA-6, 0.78 mm fed by an 8.5 mm vessel whose
    one radius is 0.31 mm)."""
    name, _, res, facts = subject
    q = res.info["radius_step_mm"]
    assert q == pytest.approx(0.31)
    for v in res.vessels:
        lo, hi = v.radius_mm.min() - q / 2, v.radius_mm.max() + q / 2
        assert lo - 1e-9 <= v.r_proximal_mm <= hi + 1e-9 and lo - 1e-9 <= v.r_distal_mm <= hi + 1e-9
    flagged = sorted(v.name for v in res.vessels if v.qc_flags)
    assert flagged == {"BG0003": ["L-ACA-6"], "BG0002": []}[name]


def test_stage_outputs(subject, tmp_path):
    name, path, res, _ = subject
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run_geometry(path, tmp_path)
    net = read_network(tmp_path / "network.json")
    assert len(net["vessels"]) == len(res.vessels)
    assert all(len(v["centerline_mm"]) >= 2 for v in net["vessels"])
    assert sum(n["kind"] == "inlet" for n in net["nodes"]) == 3
    assert (tmp_path / "qc.png").stat().st_size > 50_000
