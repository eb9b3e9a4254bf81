"""The cohort against the healthy population, on synthetic results folders made from the simulated thesis
patient: each patient's vessels outside their bands (control scenario), the circle's variant from
geometry/variant.json (in the table and summary.csv; a malformed file named, the patient kept), one
spelling per label, imaged patients and idealised models in separate figures, a whole-brain tree per
territory."""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import pandas as pd

from cow_pipeline.analysis.cohort import distribution_rows, is_whole_brain_tree
from cow_pipeline.cli import main

from .conftest import PATIENT, SCENARIOS

VARIANT = {"format": "cow_pipeline.variant/1", "source": "labelmap",
           "anterior": {"L-A1": 0, "Acom": 1, "3rd-A2": 0, "R-A1": 1},
           "posterior": {"L-Pcom": 1, "L-P1": 1, "R-P1": 1, "R-Pcom": 1},
           "anterior_variant": "Var_Ant_0_1_0_1", "posterior_variant": "Var_Pos_1_1_1_1", "description": "no left A1"}


def copy_patient(results_root, results, pid):
    shutil.copytree(results_root / PATIENT.name, results / pid, ignore=shutil.ignore_patterns("network_series*"))
    return results / pid


def set_inside(pres, outside_vessels):
    """bands.csv with the control's rows of `outside_vessels` outside and every other row inside."""
    path = pres / "analysis" / "bands.csv"
    b = pd.read_csv(path)
    b["inside"] = ~((b["scenario"] == SCENARIOS[0]) & b["vessel"].isin(outside_vessels))
    b.to_csv(path, index=False)


def row_of(html: str, pid: str) -> str:
    return re.search(rf'<td class="l">{pid}</td>(.*?)</tr>', html, re.S).group(1)


def test_cohort_counts_vessels_outside_and_shows_the_variant(results_root, tmp_path):
    results = tmp_path / "results"
    a, b, c = (copy_patient(results_root, results, pid) for pid in ("none_out", "two_out", "bad_variant"))
    set_inside(a, [])
    set_inside(b, ["ICA", "MCA"])
    b_stenosis = pd.read_csv(b / "analysis" / "bands.csv")  # outside in the stenosis scenario only: not counted
    b_stenosis.loc[(b_stenosis["scenario"] == SCENARIOS[1]) & (b_stenosis["vessel"] == "ACA"), "inside"] = False
    b_stenosis.to_csv(b / "analysis" / "bands.csv", index=False)
    (b / "geometry").mkdir()
    (b / "geometry" / "variant.json").write_text(json.dumps(VARIANT))
    (c / "geometry").mkdir()
    (c / "geometry" / "variant.json").write_text(json.dumps({**VARIANT, "anterior_variant": "Var_Ant_2"}))
    assert main(["cohort", str(results), "--out", str(results / "cohort")]) == 0
    html = (results / "cohort" / "report.html").read_text()
    cells = {pid: re.findall(r"<td[^>]*>(.*?)</td>", row_of(html, pid), re.S)
             for pid in ("none_out", "two_out", "bad_variant")}
    # the cells after the patient's name: scenarios, vessels, converged, mass balance, stenosis, inflow, below
    # 0 mmHg, outside healthy bands, anterior and posterior variant, circle of Willis, report
    assert cells["none_out"][6:10] == ["0", "0", "–", "–"]
    assert cells["two_out"][6:10] == ["0", "2", "Var_Ant_0_1_0_1", "Var_Pos_1_1_1_1"]
    assert "no left A1" in cells["two_out"][10]
    assert "variant.json" in cells["bad_variant"][10] and "anterior_variant" in cells["bad_variant"][10]
    summary = pd.read_csv(results / "cohort" / "summary.csv", keep_default_na=False)
    assert {"anterior_variant", "posterior_variant"} <= set(summary.columns)
    got = summary.groupby("patient")[["anterior_variant", "posterior_variant"]].agg(set)
    assert got.loc["two_out"].tolist() == [{"Var_Ant_0_1_0_1"}, {"Var_Pos_1_1_1_1"}]
    assert got.loc["none_out"].tolist() == [{""}, {""}] and got.loc["bad_variant"].tolist() == [{""}, {""}]


def test_a_patient_without_a_classified_vessel_counts_none(results_root, tmp_path):
    """A model with no vessel of a class (bands.csv without rows, as the thesis's tapered tube's) shows '–',
    not 0, in the outside column."""
    results = tmp_path / "results"
    pres = copy_patient(results_root, results, "tube")
    b = pd.read_csv(pres / "analysis" / "bands.csv")
    b.iloc[0:0].to_csv(pres / "analysis" / "bands.csv", index=False)
    assert main(["cohort", str(results), "--out", str(results / "cohort")]) == 0
    cells = re.findall(r"<td[^>]*>(.*?)</td>", row_of((results / "cohort" / "report.html").read_text(), "tube"), re.S)
    assert cells[6:8] == ["0", "–"]


def test_one_spelling_per_label(results_root, tmp_path):
    """One patient spells the third vessel's label R-PComm, another TopCoW's R-Pcom, a third r_pcom: the
    cohort's summary.csv and distributions have one label, R-PComm."""
    results = tmp_path / "results"
    for pid, spelling in (("a", "R-PComm"), ("b", "R-Pcom"), ("c", "r_pcom")):
        pres = copy_patient(results_root, results, pid)
        m = pd.read_csv(pres / "analysis" / "metrics.csv")
        m.loc[m["vessel"] == "ACA", "label"] = spelling
        m.to_csv(pres / "analysis" / "metrics.csv", index=False)
        assert set(distribution_rows(m)["label"]) == {"R-ICA", "R-MCA", "R-PComm"}
    assert main(["cohort", str(results), "--out", str(results / "cohort")]) == 0
    summary = pd.read_csv(results / "cohort" / "summary.csv")
    assert set(summary.loc[summary["vessel"] == "ACA", "label"]) == {"R-PComm"}
    assert summary.groupby("label")["patient"].nunique().to_dict() == {"R-ICA": 3, "R-MCA": 3, "R-PComm": 3}


def test_imaged_patients_and_idealised_models_are_drawn_apart(results_root, tmp_path):
    """A patient whose network came from the geometry stage (geometry/network.json) is imaged: its classes
    are drawn over the bands, and its distributions in a figure of their own."""
    results = tmp_path / "results"
    imaged = copy_patient(results_root, results, "imaged")
    (imaged / "geometry").mkdir()
    (imaged / "geometry" / "network.json").write_text("{}")
    copy_patient(results_root, results, "thesis")
    assert main(["cohort", str(results), "--out", str(results / "cohort")]) == 0
    html = (results / "cohort" / "report.html").read_text()
    assert "Imaged patients against the healthy population" in html
    assert "Imaged patients (imaged)." in html and "Idealised and thesis models (thesis)." in html
    assert {p.name for p in (results / "cohort").glob("*.png")} == {"bands.png", "distributions_imaged.png",
                                                                     "distributions_idealised.png"}


def test_a_whole_brain_tree_is_drawn_per_territory():
    """A tree with 30 vessels in each territory (labels the territory's name, as an SWC tree's) and its three
    trunks: per scenario one row per territory with the territory's outlet flow and share (from
    territories.csv) and the trunks; a circle's territories.csv (2 vessels in a territory) leaves the
    vessels as they are."""
    terr = ["R-ACA", "L-ACA", "R-MCA", "L-MCA", "R-PCA", "L-PCA"]
    vessels = [(f"{t}-{k}", t) for t in terr for k in range(1, 31)]
    vessels += [("R-ICA", "R-ICA"), ("L-ICA", "L-ICA"), ("BA", "BA"), ("CoW-1", "CoW"), ("CoW-2", "CoW")]
    metrics = pd.DataFrame([{"scenario": "baseline", "vessel": v, "label": lab, "area_reduction": 0.0,
                             "p_mean_mmHg": 80.0, "q_mean_ml_s": 0.1, "pulsatility_index": 1.0, "flow_share": 0.01}
                            for v, lab in vessels])
    flows = dict(zip(terr, (1.4, 1.5, 2.5, 2.6, 0.9, 1.0)))
    territories = pd.DataFrame([{"scenario": "baseline", "territory": t, "n_vessels": 30, "n_outlets": 15,
                                 "q_mean_ml_s": q, "share": q / 12.0} for t, q in flows.items()])
    assert is_whole_brain_tree(territories)
    rows = distribution_rows(metrics, territories).set_index("label")
    assert sorted(rows.index) == sorted(["R-ICA", "L-ICA", "BA"] + [f"{t} (territory)" for t in terr])
    for t, q in flows.items():
        assert rows.loc[f"{t} (territory)", "q_mean_ml_s"] == q
        assert rows.loc[f"{t} (territory)", "flow_share"] == q / 12.0
        assert np.isnan(rows.loc[f"{t} (territory)", "p_mean_mmHg"])
    circle = territories.assign(n_vessels=2)
    assert not is_whole_brain_tree(circle) and len(distribution_rows(metrics, circle)) == len(metrics)
