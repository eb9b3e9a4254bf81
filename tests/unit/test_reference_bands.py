"""The healthy population's bands (physiology/bands.py) against the published values they come from, the
classification of the geometry stage's vessel names, and each variant's allowance on a hand-made circle
of Willis. The published numbers are written out here from the papers (docs/physiology.md), not taken
from the module."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from cow_pipeline.errors import InputError
from cow_pipeline.network import Friction, Network, Vessel, Wall
from cow_pipeline.physiology.bands import (BANDS, FLOW, SPEED, VesselFacts, classify, likely_cause, only_paths,
                                           unperfused, vessel_bands, vessel_class)

ZARRINKOOB_ML_S = 717.0 / 60.0  # Zarrinkoob et al. 2015: total cerebral flow 717 ml/min
BUIJS_ML_S = 616.0 / 60.0  # Buijs et al. 1998: 616 ml/min
BEATS_PER_S = 70.0 / 60.0  # Enzmann et al. 1994's volumes per cycle at 70 beats per minute


def band(cls, quantity=FLOW):
    b = BANDS[(cls, quantity)]
    return b.low, b.high


def inside(cls, value, quantity=FLOW) -> bool:
    return BANDS[(cls, quantity)].contains(value)


def test_mca_band_holds_the_published_mca_flows():
    lo, hi = band("MCA")
    assert lo <= 0.21 * ZARRINKOOB_ML_S <= hi  # Zarrinkoob: 21 % of the total, 2.51 ml/s
    assert lo <= 1.8 * BEATS_PER_S <= hi  # Enzmann: 1.8 ml per cycle, 2.1 ml/s
    assert lo <= 2.0 and 3.0 <= hi  # a healthy MCA's 2.5 +- 0.5 ml/s
    # an MCA with half or twice a healthy MCA's 2.5 ml/s is outside
    assert not inside("MCA", 1.25) and not inside("MCA", 5.0)


def test_inflow_trunk_bands_hold_every_study():
    lo, hi = band("ICA")
    for q in (0.36 * ZARRINKOOB_ML_S, 0.41 * BUIJS_ML_S, 0.40 * BUIJS_ML_S, 4.8 * BEATS_PER_S, 7.6):
        assert lo <= q <= hi, q
    assert hi == pytest.approx(7.6 + 2 * 1.7)  # MacDonald's left ICA 7.6 +- 1.7 ml/s, the widest
    lo, hi = band("BA")
    for q in (0.20 * ZARRINKOOB_ML_S, 0.19 * BUIJS_ML_S, 2.4 * BEATS_PER_S):
        assert lo <= q <= hi, q
    # one vertebral artery may carry the whole vertebro-basilar 28 %, or next to nothing
    assert inside("VA", 0.28 * ZARRINKOOB_ML_S) and inside("VA", 0.0)


def test_distal_bands_hold_every_study():
    for cls in ("A1", "A2"):
        assert inside(cls, 0.12 * ZARRINKOOB_ML_S)  # Zarrinkoob's ACA, 12 %
    assert inside("A2", 0.04 * ZARRINKOOB_ML_S) and inside("A2", 0.6 * BEATS_PER_S)  # distal ACA
    for cls in ("P1", "P2"):
        assert inside(cls, 0.08 * ZARRINKOOB_ML_S) and inside(cls, 0.8 * BEATS_PER_S)  # PCA


def test_communicating_bands_are_of_the_magnitude():
    assert BANDS[("AComm", FLOW)].magnitude and BANDS[("PComm", FLOW)].magnitude
    assert inside("AComm", 0.41) and inside("AComm", -0.41) and inside("AComm", 0.0)  # MacDonald 0.41 ml/s
    assert band("AComm")[1] == pytest.approx(0.41 + 2 * 0.58)
    # a PComm carrying a whole PCA is outside unless the PCA is fetal-type (the allowance below)
    assert not inside("PComm", 0.08 * ZARRINKOOB_ML_S) and inside("PComm", -0.2)


def test_speed_bands_allow_for_the_profile():
    """TCD's time-averaged spectral maximum x 1.5 is the peak systolic maximum; the model's cross-sectional
    mean is half of it for a parabolic profile and all of it for a flat one."""
    for cls, tamx in (("MCA", 62.0), ("A1", 51.0), ("P1", 44.0), ("P2", 44.0), ("BA", 40.0)):
        assert inside(cls, 0.5 * 1.5 * tamx, SPEED) and inside(cls, 1.5 * tamx, SPEED), cls
    lo, hi = band("MCA", SPEED)
    assert lo == pytest.approx(0.5 * 1.5 * (62 - 2 * 12)) and hi == pytest.approx(1.5 * (62 + 2 * 12))
    assert inside("ICA", 73.0, SPEED) and inside("ICA", 73.0 / 2, SPEED)  # MacDonald's PC-MRI peak
    assert inside("AComm", 5.2, SPEED)
    for cls in ("VA", "A2", "PComm"):  # no source measured their velocity
        assert (cls, SPEED) not in BANDS


@pytest.mark.parametrize("name, label, territory, expected", [
    ("R-ICA", "R-ICA", None, ("ICA", "R")), ("R-ICA-1", "R-ICA", None, ("ICA", "R")),
    ("R-ICA-2", "R-ICA", None, ("ICA", "R")), ("L-MCA", "L-MCA", None, ("MCA", "L")),
    ("L-MCA-2", "L-MCA", None, ("MCA", "L")), ("R-A1", "R-ACA", None, ("A1", "R")),
    ("R-A2", "R-ACA", None, ("A2", "R")), ("L-ACA", "L-ACA", None, ("A2", "L")),
    ("R-P1", "R-PCA", None, ("P1", "R")), ("R-P2", "R-PCA", None, ("P2", "R")), ("R-PCA", "R-PCA", None, ("P2", "R")),
    ("R-PComm", "R-PComm", None, ("PComm", "R")), ("L-PComm-2", "L-PComm", None, ("PComm", "L")),
    ("AComm", "AComm", None, ("AComm", None)), ("BA", "BA", None, ("BA", None)), ("L-VA", "L-VA", None, ("VA", "L")),
    # the thesis's vessel tables: TopCoW's spellings, the side in the label only
    ("PComm", "R-Pcom", None, ("PComm", "R")), ("ICA", "R-ICA", None, ("ICA", "R")),
    ("ACA", "R-ACA", None, ("A2", "R")), ("Acom", "Acom", None, ("AComm", None)),
    ("A2-3rd", "A2-3rd", None, None), ("aorta", "tapered", None, None), ("V1", "", None, None),
    # a whole-brain SWC tree: only its trunks
    ("R-MCA-17", "R-MCA", "R-MCA", None), ("L-PCA-1", "L-PCA", "L-PCA", None), ("CoW-3", "CoW", "", None),
    ("R-ICA", "R-ICA", "", ("ICA", "R")), ("BA", "BA", "", ("BA", None)),
])
def test_classification_of_the_geometry_stage_names(name, label, territory, expected):
    got = vessel_class(name, label, territory)
    assert (got[:2] if got else None) == expected


def test_a_territory_tree_without_its_network_json():
    """Where the network.json's `territory` fields are not known (a patient's own network.json, before the
    report reads it), a label on many vessels is a territory tree's: its branches (R-MCA-17, R-MCA-g1-3)
    have no class, the circle's vessels named as such (R-MCA, R-A1) and the trunks keep theirs."""
    vessels = [SimpleNamespace(name=n, label=lab, r_proximal_cm=0.1, r_distal_cm=0.1) for n, lab in
               [("R-MCA", "R-MCA"), ("R-A1", "R-ACA"), ("R-ICA", "R-ICA"), ("AComm", "AComm")]
               + [(f"R-MCA-{k}", "R-MCA") for k in range(1, 31)] + [(f"R-ACA-g1-{k}", "R-ACA") for k in range(8)]]
    got = {c.name: c.vessel_class for c in classify(vessels)}
    assert got == {"R-MCA": "MCA", "R-A1": "A1", "R-ICA": "ICA", "AComm": "AComm"}
    # a label in pieces (TopCoW MR: R-ICA-1..3) is not a tree
    pieces = [SimpleNamespace(name=f"R-MCA-{k}", label="R-MCA", r_proximal_cm=0.1, r_distal_cm=0.1) for k in (1, 2, 3)]
    assert [c.vessel_class for c in classify(pieces)] == ["MCA"] * 3


def circle(**radii_mm) -> list:
    """A complete circle of Willis (the synthetic tree's radii, mm); keyword arguments change a vessel's
    radius, None removes it."""
    r = {"R-ICA": 2.2, "L-ICA": 2.2, "BA": 1.5, "R-MCA": 1.4, "L-MCA": 1.4, "R-A1": 1.1, "L-A1": 1.1, "R-A2": 1.0,
         "L-A2": 1.0, "AComm": 0.7, "R-PComm": 0.6, "L-PComm": 0.6, "R-P1": 1.0, "L-P1": 1.0, "R-P2": 1.0,
         "L-P2": 1.0}
    r.update({k.replace("_", "-"): v for k, v in radii_mm.items()})
    labels = {"A1": "ACA", "A2": "ACA", "P1": "PCA", "P2": "PCA"}
    vessels = [SimpleNamespace(name=n, label=n[:2] + labels.get(n[2:], n[2:]) if n[1] == "-" else n,
                               r_proximal_cm=mm / 10, r_distal_cm=mm / 10) for n, mm in r.items() if mm is not None]
    return vessel_bands(classify(vessels))


def test_a_complete_circle_has_no_allowance():
    bands = circle()
    assert not any(b.allowance for b in bands.values())
    assert bands[("R-MCA", FLOW)].contains(0.21 * ZARRINKOOB_ML_S)


def test_hypoplastic_a1_may_carry_almost_nothing():
    bands = circle(R_A1=0.4)
    assert "hypoplastic right A1" in bands[("R-A1", FLOW)].allowance
    assert bands[("R-A1", FLOW)].contains(0.05) and not circle()[("R-A1", FLOW)].contains(0.05)
    # the left A1 feeds both ACAs, 2 x 12 % of the total
    assert bands[("L-A1", FLOW)].contains(2 * 0.12 * ZARRINKOOB_ML_S)
    assert not circle()[("L-A1", FLOW)].contains(2 * 0.12 * ZARRINKOOB_ML_S)


def test_missing_a1_sends_the_aca_flow_through_the_acomm():
    bands = circle(L_A1=None)
    acomm = bands[("AComm", FLOW)]
    assert acomm.allowance == "no left A1" and bands[("R-A1", FLOW)].allowance == "no left A1"
    assert acomm.contains(0.12 * ZARRINKOOB_ML_S) and acomm.contains(-0.12 * ZARRINKOOB_ML_S)
    assert not acomm.contains(0.05)  # it is the left ACA's only feed
    assert bands[("R-A1", FLOW)].contains(2 * 0.12 * ZARRINKOOB_ML_S)


def test_fetal_pca_takes_its_flow_through_the_pcomm():
    bands = circle(R_P1=None)
    pcomm = bands[("R-PComm", FLOW)]
    assert "fetal-type right PCA" in pcomm.allowance
    assert pcomm.contains(0.08 * ZARRINKOOB_ML_S) and not pcomm.contains(0.05)
    assert bands[("BA", FLOW)].contains((0.20 - 0.08) * ZARRINKOOB_ML_S)
    assert bands[("L-PComm", FLOW)].allowance == ""
    # both PCAs fetal-type: the basilar feeds only the brainstem and cerebellum, 20 - 2 x 8 % (Amin-Hanjani: lower)
    both = circle(R_P1=None, L_P1=None)
    assert both[("BA", FLOW)].contains((0.20 - 2 * 0.08) * ZARRINKOOB_ML_S)
    assert not circle()[("BA", FLOW)].contains((0.20 - 2 * 0.08) * ZARRINKOOB_ML_S)


def test_p1_narrower_than_its_pcomm_is_fetal_type():
    bands = circle(R_P1=0.5, R_PComm=0.9)
    assert "fetal-type right PCA (P1 r 0.50 mm < PComm r 0.90 mm)" in bands[("R-P1", FLOW)].allowance
    assert bands[("R-P1", FLOW)].contains(0.05) and bands[("R-P1", SPEED)].contains(1.0)
    assert bands[("R-PComm", FLOW)].contains(0.08 * ZARRINKOOB_ML_S) and bands[("R-PComm", FLOW)].contains(0.05)


def test_hypoplastic_p1_beside_a_narrower_pcomm():
    bands = circle(L_P1=0.4, L_PComm=0.3)
    assert bands[("L-P1", FLOW)].allowance == "hypoplastic left P1 (r 0.40 mm)"
    assert bands[("L-P1", FLOW)].contains(0.05)
    assert bands[("L-PComm", FLOW)].allowance == "" and bands[("BA", FLOW)].allowance == ""


def test_likely_causes():
    vb = circle(L_P1=0.58, L_PComm=0.5)[("L-P1", FLOW)]
    narrow = VesselFacts(radius_cm=0.058, q_mean_ml_s=3.35, fast=True, inlet="", only_path_to=0)
    assert (likely_cause(FLOW, 3.35, vb, narrow)
            == "too much flow through a narrow vessel: 0.58 mm radius carries 3.35 ml/s")
    assert likely_cause(FLOW, 1.0, vb, narrow) == ""  # inside
    a1 = circle()[("R-A1", FLOW)]
    back = VesselFacts(radius_cm=0.11, q_mean_ml_s=-0.8, fast=False, inlet="", only_path_to=0)
    assert likely_cause(FLOW, -0.8, a1, back).startswith("reversed: fed from the other side")
    mca = circle()[("L-MCA", FLOW)]
    alone = VesselFacts(radius_cm=0.14, q_mean_ml_s=4.4, fast=False, inlet="", only_path_to=1)
    assert likely_cause(FLOW, 4.4, mca, alone).startswith("the network's only path to the territory")
    # a demand's pressure source: its trunk's Murray share, not a prescribed inflow; a wide, slow vessel
    ba = circle()[("BA", FLOW)]
    thin = VesselFacts(radius_cm=0.11, q_mean_ml_s=0.79, fast=False, inlet="source", only_path_to=0, nominal_ml_s=0.48)
    assert likely_cause(FLOW, 0.79, ba, thin).startswith("its trunk's share of the territories' demand: 0.79 ml/s")
    prescribed = VesselFacts(radius_cm=0.11, q_mean_ml_s=0.79, fast=False, inlet="flow", only_path_to=0)
    assert likely_cause(FLOW, 0.79, ba, prescribed).startswith("the inflow prescribed at its inlet")
    wide = VesselFacts(radius_cm=0.21, q_mean_ml_s=2.5, fast=False, inlet="", only_path_to=1)
    assert likely_cause(SPEED, 20.0, circle()[("L-MCA", SPEED)], wide).startswith("slow: 2.50 ml/s through a lumen")


def test_only_paths_on_a_hand_made_network():
    """inlet a -> b; b -> c (outlet) and b -> d -> e -> b (a loop) with an outlet f at d: vessel ab is the
    only path to both outlets, bc to one; the loop's vessels are not the only path to anything."""
    w, f = Wall(), Friction()
    edges = {"ab": ("a", "b"), "bc": ("b", "c"), "bd": ("b", "d"), "de": ("d", "e"), "eb": ("e", "b"),
             "df": ("d", "f")}
    net = Network(vessels=tuple(Vessel(name=n, from_node=s, to_node=t, length_cm=1.0, r_proximal_cm=0.1,
                                       r_distal_cm=0.1, wall=w, friction=f) for n, (s, t) in edges.items()))
    got = only_paths(net, ["a"], ["c", "f"], list(edges))
    assert got == {"ab": 2, "bc": 1, "bd": 0, "de": 0, "eb": 0, "df": 1}


def test_unperfused_vessels_from_the_case_metadata():
    assert unperfused({}) == {}
    meta = {"demand": {"unperfused": [{"vessels": ["R-ICA-3", "L-ICA-3"], "reason": "cut off by a gap"}]}}
    assert unperfused(meta) == {"R-ICA-3": "cut off by a gap", "L-ICA-3": "cut off by a gap"}
    with pytest.raises(InputError, match=r"case.json: field 'metadata.demand.unperfused\[0\]'"):
        unperfused({"demand": {"unperfused": [{"vessels": "R-ICA-3"}]}}, source="case.json")
