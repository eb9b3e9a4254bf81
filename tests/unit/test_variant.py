"""The circle's variant in TopCoW's schema (anatomy/variant.py, io/variant_json.py): TopCoW's own ground truth
on the bundled 003 label maps, synthetic circles with each of the schema's eight segments removed in turn
(as label maps and as networks), what a network cannot decide, and variant.json read back.

Every expected vector is the construction's own: a segment removed is a 0 at its place in the schema
(anterior L-A1, Acom, 3rd-A2, R-A1; posterior L-Pcom, L-P1, R-P1, R-Pcom), everything else 1.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cow_pipeline.anatomy.variant import (ANTERIOR, POSTERIOR, CircleVariant, variant_of_labelmap,
                                          variant_of_network)
from cow_pipeline.cli import main
from cow_pipeline.errors import InputError
from cow_pipeline.geometry import run_geometry
from cow_pipeline.geometry.swc import from_swc
from cow_pipeline.io.labelmap import read_labelmap
from cow_pipeline.io.network_json import read_network_spec
from cow_pipeline.io.swc import read_swc
from cow_pipeline.io.variant_json import read_variant, write_variant
from cow_pipeline.io.vessel_table import VesselSpec
from cow_pipeline.layout import ResultsLayout
from tests.conftest import PATIENTS, ROOT

GEOMETRY = ROOT / "tests" / "data" / "geometry"
BRAVA = ROOT / "tests" / "data" / "brava"
# TopCoW label ids (anatomy.TOPCOW_LABELS)
BA, R_PCA, L_PCA, R_ICA, R_MCA, L_ICA, L_MCA, R_PCOM, L_PCOM, ACOM, R_ACA, L_ACA, A2_3RD = (
    1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 15)


def vector(v: CircleVariant) -> tuple[list, list]:
    return list(v.anterior.values()), list(v.posterior.values())


# ---------------------------------------------------------------------------- TopCoW's ground truth
@pytest.mark.parametrize("name", ["topcow_ct_roi_003.nii.gz", "topcow_mr_roi_003.nii.gz"])
def test_bundled_003_label_maps_give_topcows_ground_truth(name):
    """TopCoW's ground truth for case 003 (CoWBenchmark/TopCoW_Eval_Metrics, test_assets/edg_metrics/
    topcow_ct_003.yml): anterior L-A1 0, Acom 1, 3rd-A2 0, R-A1 1; posterior L-Pcom 1, L-P1 1, R-P1 1,
    R-Pcom 1. The bundled CTA and MRA maps are regions of interest of that one patient (the same
    challenge's test assets, tests/data/geometry/README.md), so one anatomy and the same ground truth hold
    for both."""
    v = variant_of_labelmap(read_labelmap(GEOMETRY / name).labels)
    assert v.anterior == {"L-A1": 0, "Acom": 1, "3rd-A2": 0, "R-A1": 1}
    assert v.posterior == {"L-Pcom": 1, "L-P1": 1, "R-P1": 1, "R-Pcom": 1}
    assert (v.anterior_variant, v.posterior_variant) == ("Var_Ant_0_1_0_1", "Var_Pos_1_1_1_1")
    assert v.source == "labelmap" and v.not_assessed == {}
    assert v.description == "no left A1"
    assert v.line == "variant Var_Ant_0_1_0_1 Var_Pos_1_1_1_1: no left A1"


# ---------------------------------------------------------------------------- synthetic label maps
def circle_labels(*, third_a2: bool = True) -> np.ndarray:
    """A complete circle one voxel thick in the plane z = 2 of a (5, 45, 40) array (z, y, x): ICAs up to
    their MCA and ACA, an AComm between the ACAs (a third A2 leaving its middle), the PCAs leaving the
    top of the basilar, PComms from each ICA down to its PCA. Contacts (26-neighbourhood) only where
    listed."""
    a = np.zeros((5, 45, 40), np.int16)
    z = 2
    a[z, 2:10, 20] = BA
    a[z, 9, 10:20], a[z, 9, 21:31] = R_PCA, L_PCA  # touching the BA's top voxel (20, 9)
    for x, ica, pcom, mca, aca, mca_x in ((15, R_ICA, R_PCOM, R_MCA, R_ACA, slice(5, 15)),
                                          (25, L_ICA, L_PCOM, L_MCA, L_ACA, slice(26, 36))):
        a[z, 10:14, x] = pcom  # from the PCA (y 9) up to the ICA (y 14)
        a[z, 14:26, x] = ica
        a[z, 25, mca_x] = mca
        a[z, 26:41, x] = aca
    a[z, 35, 16:25] = ACOM
    if third_a2:
        a[z, 36:41, 20] = A2_3RD
    return a


def _cut(a: np.ndarray, removed: str) -> np.ndarray:
    """The circle without one segment: an A1 or P1 by a gap of three voxels between the ACA and the ICA
    (the PCA and the BA), the others by removing their label."""
    a = a.copy()
    z = 2
    cuts = {"R-A1": (slice(26, 29), 15), "L-A1": (slice(26, 29), 25), "R-P1": (9, slice(17, 20)),
            "L-P1": (9, slice(21, 24))}
    labels = {"Acom": ACOM, "3rd-A2": A2_3RD, "R-Pcom": R_PCOM, "L-Pcom": L_PCOM}
    if removed in cuts:
        y, x = cuts[removed]
        a[z, y, x] = 0
    else:
        a[a == labels[removed]] = 0
    return a


def _expected(*removed: str) -> tuple[list, list]:
    return ([0 if k in removed else 1 for k in ANTERIOR], [0 if k in removed else 1 for k in POSTERIOR])


# the plain words expected for each segment removed from the complete circle with a third A2
WORDS = {"L-A1": "no left A1; a third A2", "Acom": "no AComm; a third A2", "3rd-A2": "complete circle",
         "R-A1": "a third A2; no right A1",
         "L-Pcom": "a third A2; no left PComm",
         "L-P1": "a third A2; fetal left PCA (no left P1, the left PComm present)",
         "R-P1": "a third A2; fetal right PCA (no right P1, the right PComm present)",
         "R-Pcom": "a third A2; no right PComm"}


def test_complete_synthetic_circle():
    v = variant_of_labelmap(circle_labels())
    assert vector(v) == ([1, 1, 1, 1], [1, 1, 1, 1])
    assert v.description == "complete circle; a third A2"
    v = variant_of_labelmap(circle_labels(third_a2=False))
    assert vector(v) == ([1, 1, 0, 1], [1, 1, 1, 1]) and v.description == "complete circle"
    assert v.line == "variant Var_Ant_1_1_0_1 Var_Pos_1_1_1_1: complete circle"


@pytest.mark.parametrize("removed", ANTERIOR + POSTERIOR)
def test_each_segment_removed_from_a_labelled_circle(removed):
    v = variant_of_labelmap(_cut(circle_labels(), removed))
    assert vector(v) == _expected(removed)
    assert v.description == WORDS[removed]


def test_a_pca_not_joined_to_the_circle_and_an_open_anterior_part():
    a = _cut(_cut(_cut(circle_labels(third_a2=False), "R-P1"), "R-Pcom"), "Acom")
    v = variant_of_labelmap(a)
    assert vector(v) == ([1, 0, 0, 1], [1, 1, 0, 0])
    assert v.description == "no AComm; right PCA not joined to the circle (no right P1, no right PComm)"


def test_contacts_are_the_26_neighbourhood_and_the_border_is_padded():
    """TopCoW counts a contact at a voxel corner (26-neighbourhood) and pads the map with background, so a
    label on the array's border touches nothing beyond it (no wrap-around)."""
    a = np.zeros((3, 3, 3), np.int16)
    a[0, 0, 0], a[1, 1, 1] = R_ICA, R_ACA  # corner to corner
    a[2, 2, 2] = L_ACA  # on the far corner: touches the R-ACA only, never the R-ICA across the border
    a[0, 0, 2] = L_ICA
    v = variant_of_labelmap(a)
    assert v.anterior["R-A1"] == 1 and v.anterior["L-A1"] == 0
    assert variant_of_labelmap(np.moveaxis(a, 0, 2)).anterior == v.anterior  # no axis is special


def test_a_label_map_that_is_not_topcows_is_not_assessed():
    mask = (circle_labels() > 0).astype(np.int16)
    v = variant_of_labelmap(mask)
    assert set(v.entries.values()) == {None} and v.anterior_variant is None
    assert v.description.startswith("not assessed: the label map holds one label only")
    v = variant_of_labelmap(np.where(circle_labels() == BA, 40, circle_labels()))
    assert set(v.entries.values()) == {None} and "[40] are not TopCoW's" in v.description
    with pytest.raises(ValueError, match="3-D array"):
        variant_of_labelmap(np.zeros((4, 4)))


# ---------------------------------------------------------------------------- synthetic networks
def _v(name, label, a, b):
    return VesselSpec(name=name, label=label, from_node=a, to_node=b, length_mm=10.0, r_proximal_mm=1.0,
                      r_distal_mm=1.0)


def circle_network(spelling: str = "project") -> list[VesselSpec]:
    """The complete circle as the geometry stage names it: each ICA in two pieces at its PComm junction
    (R-ICA-1, R-ICA-2), A1/A2 and P1/P2 segments labelled with their ACA and PCA, the AComm in two pieces
    at the third A2. spelling="topcow": the labels as TopCoW's files spell them (R-Pcom, Acom, 3rd-A2)."""
    comm = {"project": ("R-PComm", "L-PComm", "AComm", "A2-3rd"), "topcow": ("R-Pcom", "L-Pcom", "Acom", "3rd-A2")}
    r_pcom, l_pcom, acom, a2_3rd = comm[spelling]
    vs = [_v("BA", "BA", "ba_in", "ba_top"), _v("AComm-1", acom, "r_ac", "ac_mid"),
          _v("AComm-2", acom, "ac_mid", "l_ac"), _v("A2-3rd", a2_3rd, "ac_mid", "a2_3rd_out")]
    for s, pcom in (("R", r_pcom), ("L", l_pcom)):
        x = s.lower()
        vs += [_v(f"{s}-ICA-1", f"{s}-ICA", f"{x}_ica_in", f"{x}_pc"),
               _v(f"{s}-ICA-2", f"{s}-ICA", f"{x}_pc", f"{x}_tic"),
               _v(f"{s}-PComm", pcom, f"{x}_pc", f"{x}_p"), _v(f"{s}-MCA", f"{s}-MCA", f"{x}_tic", f"{x}_mca_out"),
               _v(f"{s}-A1", f"{s}-ACA", f"{x}_tic", f"{x}_ac"), _v(f"{s}-A2", f"{s}-ACA", f"{x}_ac", f"{x}_aca_out"),
               _v(f"{s}-P1", f"{s}-PCA", "ba_top", f"{x}_p"), _v(f"{s}-P2", f"{s}-PCA", f"{x}_p", f"{x}_pca_out")]
    return vs


def _without(vessels, removed: str):
    """The network without the vessels of one segment (an A1 or P1 vessel; the AComm's pieces, ...)."""
    gone = {"L-A1": {"L-A1"}, "R-A1": {"R-A1"}, "L-P1": {"L-P1"}, "R-P1": {"R-P1"}, "Acom": {"AComm-1", "AComm-2"},
            "3rd-A2": {"A2-3rd"}, "L-Pcom": {"L-PComm"}, "R-Pcom": {"R-PComm"}}[removed]
    return [v for v in vessels if v.name not in gone]


@pytest.mark.parametrize("spelling", ["project", "topcow"])
def test_complete_network(spelling):
    v = variant_of_network(circle_network(spelling))
    assert vector(v) == ([1, 1, 1, 1], [1, 1, 1, 1]) and v.source == "network"
    assert v.description == "complete circle; a third A2"


@pytest.mark.parametrize("removed", ANTERIOR + POSTERIOR)
def test_each_segment_removed_from_a_network(removed):
    """The same vectors and words as the label maps with that segment removed."""
    v = variant_of_network(_without(circle_network(), removed))
    assert vector(v) == _expected(removed)
    assert v.description == WORDS[removed]
    assert v == CircleVariant(anterior=v.anterior, posterior=v.posterior, source="network")


def test_first_segments_found_by_name_and_the_label_in_pieces():
    """A vessel table that labels its A1 'ACA' (no side) but names it R-A1 still has a right A1; an ICA label
    in pieces (R-ICA-1, R-ICA-2) is one label."""
    vs = [_v("R-A1", "ACA", *(v.from_node, v.to_node)) if v.name == "R-A1" else v for v in circle_network()]
    assert variant_of_network(vs).anterior["R-A1"] == 1
    unnamed = [_v("A1", "ACA", v.from_node, v.to_node) if v.name == "R-A1" else v for v in circle_network()]
    assert variant_of_network(unnamed).anterior["R-A1"] == 0


def test_one_carotids_table_is_not_assessed():
    """The thesis's three-daughter model (Kang 2023 Table 4.1): the R-ICA and its MCA, ACA and PComm, one
    carotid's bifurcation. The anterior part needs both carotids, the posterior part the basilar: nothing
    can be assessed, and no variant is made up."""
    spec = read_network_spec(PATIENTS / "kang2023_three_daughter" / "vessels.csv")
    v = variant_of_network(spec.vessels)
    assert set(v.entries.values()) == {None}
    assert v.anterior_variant is None and v.posterior_variant is None
    assert all("L-ICA" in v.not_assessed[k] for k in ANTERIOR)
    assert all("labelled BA" in v.not_assessed[k] for k in POSTERIOR)
    assert v.description.startswith("the anterior part of the circle not assessed (the network has no vessel "
                                     "labelled L-ICA")
    assert "; the posterior part of the circle not assessed (the network has no vessel labelled BA" in v.description
    assert v.line.startswith("variant not assessed: the anterior part")


def test_unlabelled_network_is_not_assessed():
    vs = [_v(f"V{i}", "", f"n{i}", f"n{i + 1}") for i in range(3)]
    v = variant_of_network(vs)
    assert set(v.entries.values()) == {None}
    assert v.description.startswith("not assessed: no vessel carries a circle-of-Willis label")


def test_circle_vessels_without_segment_names():
    """A whole-brain tree labels its circle's vessels CoW (geometry/swc.py): an absence cannot be told from
    a vessel there unnamed, so only what was seen (an R-ACA vessel joined to the R-ICA) is assessed."""
    vs = [_v("R-ICA", "R-ICA", "ri", "rt"), _v("L-ICA", "L-ICA", "li", "lt"), _v("BA", "BA", "b", "bt"),
          _v("CoW-1", "CoW", "rt", "c1"), _v("CoW-2", "CoW", "c1", "bt"), _v("R-ACA-1", "R-ACA", "rt", "ra"),
          _v("L-ACA-1", "L-ACA", "c2", "la"), _v("CoW-3", "CoW", "lt", "c2")]
    v = variant_of_network(vs)
    assert v.anterior == {"L-A1": None, "Acom": None, "3rd-A2": None, "R-A1": 1}
    assert set(v.posterior.values()) == {None}
    assert v.description == ("no segment missing among those assessed; the left A1, the AComm, the third A2 and "
                             "the posterior part of the circle not assessed (the circle's vessels are labelled CoW, "
                             "as a whole-brain tree labels them, without segment names, so a missing segment cannot "
                             "be told from one that is there unnamed)")


@pytest.mark.parametrize("tree", ["BG0003_ColorCoded.CNG.swc", "BG0002records.swc"])
def test_brava_trees_are_not_assessed(tree):
    """The two BraVa trees (tests/data/brava/): their circle is labelled CoW, no segment of it named, and
    none of their ACA, PCA territory vessels joins an ICA or the basilar directly."""
    res = from_swc(read_swc(BRAVA / tree))
    v = variant_of_network(res.vessels)
    assert set(v.entries.values()) == {None}
    assert v.line.startswith("variant not assessed: the circle's vessels are labelled CoW")


def test_a_variant_holds_only_the_schemas_entries():
    ant = {"R-A1": 1, "3rd-A2": 0, "Acom": 1, "L-A1": 1}  # any order in, the schema's order kept
    pos = dict.fromkeys(POSTERIOR, 1)
    v = CircleVariant(anterior=ant, posterior=pos, source="network")
    assert list(v.anterior) == list(ANTERIOR) and v.anterior is not ant
    for bad in (2, 1.0, True):
        with pytest.raises(ValueError, match="each 0, 1 or None"):
            CircleVariant(anterior={**ant, "Acom": bad}, posterior=pos, source="network")
    with pytest.raises(ValueError, match="a reason for each None entry"):
        CircleVariant(anterior={**ant, "Acom": None}, posterior=pos, source="network")
    with pytest.raises(ValueError, match="source"):
        CircleVariant(anterior=ant, posterior=pos, source="guess")


# ---------------------------------------------------------------------------- variant.json
def test_json_round_trip(tmp_path):
    for v in (variant_of_labelmap(_cut(circle_labels(), "L-P1")),
              variant_of_network(read_network_spec(PATIENTS / "kang2023_three_daughter" / "vessels.csv").vessels)):
        d = json.loads(json.dumps(v.to_dict()))
        assert d["format"] == "cow_pipeline.variant/1"
        assert list(d["anterior"]) == list(ANTERIOR) and list(d["posterior"]) == list(POSTERIOR)
        assert d["description"] == v.description and d["anterior_variant"] == v.anterior_variant
        assert CircleVariant.from_dict(d) == v
        p = write_variant(v, tmp_path / "variant.json")
        assert read_variant(p) == v
        assert not [q for q in tmp_path.iterdir() if q.name.startswith(".")]


def _corrupt():
    good = variant_of_labelmap(circle_labels()).to_dict()

    def edit(f):
        d = json.loads(json.dumps(good))
        f(d)
        return d

    return [
        ("format", edit(lambda d: d.update(format="cow_pipeline.network")), "variant.format"),
        ("entry value", edit(lambda d: d["anterior"].update({"L-A1": 2})), "variant.anterior.L-A1"),
        ("entry true", edit(lambda d: d["posterior"].update({"L-P1": True})), "variant.posterior.L-P1"),
        ("entry missing", edit(lambda d: d["posterior"].pop("R-Pcom")), "variant.posterior.R-Pcom"),
        ("entry unknown", edit(lambda d: d["anterior"].update({"A1": 1})), "variant.anterior.A1"),
        ("group not a mapping", edit(lambda d: d.update(anterior=[1, 1, 1, 1])), "variant.anterior"),
        ("source", edit(lambda d: d.update(source="guess")), "variant.source"),
        ("unknown key", edit(lambda d: d.update(variant="Var_Ant_1_1_1_1")), "variant.variant"),
        ("null without reason", edit(lambda d: d["anterior"].update({"Acom": None})), "variant.not_assessed.Acom"),
        ("reason for an assessed entry", edit(lambda d: d["not_assessed"].update({"R-A1": "?"})),
         "variant.not_assessed.R-A1"),
    ]


@pytest.mark.parametrize("what, d, fld", _corrupt(), ids=[c[0] for c in _corrupt()])
def test_corrupt_variant_json_is_refused_naming_the_field(tmp_path, what, d, fld):
    p = tmp_path / "variant.json"
    p.write_text(json.dumps(d))
    with pytest.raises(InputError) as e:
        read_variant(p)
    assert e.value.field == fld and e.value.source == str(p)
    assert str(p) in str(e.value) and f"field '{fld}'" in str(e.value)


def test_not_json_is_refused_naming_the_file(tmp_path):
    p = tmp_path / "variant.json"
    p.write_text('{"format": "cow_pipeline.variant/1", ')
    with pytest.raises(InputError, match="not valid JSON") as e:
        read_variant(p)
    assert e.value.source == str(p)
    with pytest.raises(InputError, match="file not found"):
        read_variant(tmp_path / "missing.json")


# ---------------------------------------------------------------------------- the geometry stage
def test_geometry_stage_writes_variant_json_and_names_it(tmp_path, capsys):
    """A vessel table through `cow-pipeline geometry`: variant.json beside network.json (the results
    layout's geometry_variant), its line in the stage's output."""
    out = ResultsLayout(tmp_path / "p").geometry_dir
    assert main(["geometry", str(PATIENTS / "kang2023_three_daughter" / "vessels.csv"), "--out", str(out)]) == 0
    line = capsys.readouterr().out.strip()
    variant = read_variant(ResultsLayout(tmp_path / "p").geometry_variant)
    assert set(variant.entries.values()) == {None} and variant.source == "network"
    assert "variant.json" in line and line.endswith("; " + variant.line)
    assert sorted(p.name for p in out.iterdir()) == ["network.json", "qc.png", "variant.json", "vessels.csv"]


def test_geometry_stage_variant_of_a_network_json(tmp_path):
    """network.json as input: the variant of its vessels (here the complete synthetic circle)."""
    vessels = [{"name": v.name, "label": v.label, "from": v.from_node, "to": v.to_node, "length_mm": v.length_mm,
                "r_proximal_mm": v.r_proximal_mm} for v in circle_network()]
    nodes = sorted({n for v in vessels for n in (v["from"], v["to"])})
    degree = {n: sum(n in (v["from"], v["to"]) for v in vessels) for n in nodes}
    kind = {n: "junction" if degree[n] > 1 else ("inlet" if n.endswith("_in") else "outlet") for n in nodes}
    src = tmp_path / "network.json"
    src.write_text(json.dumps({"nodes": [{"id": n, "kind": kind[n]} for n in nodes], "vessels": vessels}))
    run_geometry(src, tmp_path / "g", qc=False)
    v = read_variant(Path(tmp_path / "g" / "variant.json"))
    assert vector(v) == ([1, 1, 1, 1], [1, 1, 1, 1]) and v.description == "complete circle; a third A2"
