"""analysis/bands.csv on the simulated thesis patient (ICA, MCA and an ACA not split by an AComm) and on
hand-changed copies of its results: each classified vessel against the band of healthy adults of its
class, a vessel outside it with its likely cause, a vessel the case marks as unperfused not checked; the
patient report's verdict and section."""

from __future__ import annotations

import dataclasses
import html
import json

import pandas as pd
import pytest

from cow_pipeline.analysis.bands import bands_table, outside
from cow_pipeline.cli import main
from cow_pipeline.io.analysis_files import read_bands, read_metrics
from cow_pipeline.result import SimulationResult

from .conftest import PATIENT, SCENARIOS

ACA_ML_S = 0.12 * 717 / 60  # Zarrinkoob et al. 2015: an ACA carries 12 % of 717 ml/min


def text_of(report) -> str:
    """A report's HTML with its entities decoded and its white space made single spaces."""
    return " ".join(html.unescape(report.read_text()).split())


def records(pres):
    return [SimulationResult.read(pres / "sim" / sc) for sc in SCENARIOS]


def test_bands_csv_checks_every_classified_vessel(results_root):
    b = read_bands(results_root / PATIENT.name / "analysis" / "bands.csv")
    # ICA and MCA with a flow and a speed band; the ACA (class A2: not split by an AComm) a flow band only
    assert sorted(zip(b["vessel"], b["quantity"])) == sorted(
        [(v, q) for v in ("ICA", "MCA", "ACA") for q in ("q_mean_ml_s", "u_peak_cm_s")
         if (v, q) != ("ACA", "u_peak_cm_s")] * len(SCENARIOS))
    assert set(b["class"]) == {"ICA", "MCA", "A2"} and set(b["side"]) == {"R"}
    assert b["checked"].all() and set(b["inside"]) <= {True, False}
    m = read_metrics(results_root / PATIENT.name / "analysis" / "metrics.csv").set_index(["scenario", "vessel"])
    for r in b.itertuples():
        assert r.value == pytest.approx(m.loc[(r.scenario, r.vessel), r.quantity], rel=1e-5)
    aca = b[(b["vessel"] == "ACA") & (b["quantity"] == "q_mean_ml_s")]
    # the ACA's band holds Zarrinkoob's ACA +- 40 % (2 SD of 20 %); inside exactly where the value is in it
    assert (aca["band_low"] <= 0.6 * ACA_ML_S + 1e-9).all() and (aca["band_high"] >= 1.4 * ACA_ML_S - 1e-9).all()
    assert list(aca["inside"]) == [lo <= v <= hi for v, lo, hi in zip(aca["value"], aca["band_low"], aca["band_high"])]


def test_a_vessel_outside_its_band_says_why(results_root):
    """The control's MCA given three times a healthy MCA's 2.5 ml/s at 300 cm/s: outside both bands, too much
    flow through a narrow vessel (its 1.34 mm radius, patient.yaml's vessel table)."""
    recs = records(results_root / PATIENT.name)
    m = read_metrics(results_root / PATIENT.name / "analysis" / "metrics.csv")
    hit = (m["scenario"] == SCENARIOS[0]) & (m["vessel"] == "MCA")
    m.loc[hit, ["q_mean_ml_s", "u_peak_cm_s"]] = [7.5, 300.0]
    b = bands_table(recs, m)
    bad = outside(b, SCENARIOS[0])
    assert set(bad["vessel"]) >= {"MCA"}
    for r in bad[bad["vessel"] == "MCA"].itertuples():
        assert r.cause == "too much flow through a narrow vessel: 1.34 mm radius carries 7.50 ml/s"
    # reversed: the MCA's mean flow against its direction
    m.loc[hit, ["q_mean_ml_s", "u_peak_cm_s"]] = [-2.5, 60.0]
    row = outside(bands_table(recs, m), SCENARIOS[0]).set_index(["vessel", "quantity"]).loc[("MCA", "q_mean_ml_s")]
    assert row["cause"].startswith("reversed: fed from the other side")


def test_unperfused_vessels_are_listed_not_checked(results_root):
    recs = records(results_root / PATIENT.name)
    meta = {**recs[0].case.metadata, "demand": {"unperfused": [{"vessels": ["ACA"], "reason": "cut off by a gap"}]}}
    recs[0] = dataclasses.replace(recs[0], case=recs[0].case.with_changes(metadata=meta))
    m = read_metrics(results_root / PATIENT.name / "analysis" / "metrics.csv")
    b = bands_table(recs, m)
    aca = b[(b["scenario"] == SCENARIOS[0]) & (b["vessel"] == "ACA")].iloc[0]
    assert not aca["checked"] and aca["inside"] is None and aca["cause"] == "not checked: cut off by a gap"
    assert b[(b["scenario"] == SCENARIOS[1]) & (b["vessel"] == "ACA")]["checked"].all()


def test_bands_csv_reads_back_and_refuses_a_damaged_one(results_root, tmp_path):
    path = results_root / PATIENT.name / "analysis" / "bands.csv"
    raw = pd.read_csv(path)
    assert list(raw.columns)[:4] == ["scenario", "vessel", "label", "class"]
    bad = raw.drop(columns=["inside"])
    bad.to_csv(tmp_path / "bands.csv", index=False)
    with pytest.raises(Exception, match="columns inside missing"):
        read_bands(tmp_path / "bands.csv")
    raw.assign(inside="maybe").to_csv(tmp_path / "bands.csv", index=False)
    with pytest.raises(Exception, match="field 'inside'"):
        read_bands(tmp_path / "bands.csv")


def test_the_report_gives_the_verdict_and_every_vessel_outside(results_root, patient_copy):
    """The report's verdict names each control vessel outside its band (from bands.csv) with its value, band
    and cause, and its section has the table, the figure and the link to bands.csv; in a copy whose MCA
    carries 7.5 ml/s the MCA is listed too."""
    page = text_of(results_root / PATIENT.name / "report.html")
    b = read_bands(results_root / PATIENT.name / "analysis" / "bands.csv")
    bad = outside(b, SCENARIOS[0])
    assert f"{bad['vessel'].nunique()} of 3 classified vessels of {SCENARIOS[0]} are outside their bands" in page
    for r in bad.itertuples():
        assert r.cause in page
    assert 'id="healthy"' in page and 'href="analysis/bands.csv"' in page and "The bands of healthy adults" in page
    figs = json.loads((results_root / PATIENT.name / "figures" / "figures.json").read_text())["figures"]
    assert next(f for f in figs if f["key"] == "bands")["vessels"] == ["ICA", "MCA", "ACA"]
    m = read_metrics(patient_copy / "analysis" / "metrics.csv")
    m.loc[m["vessel"] == "MCA", ["q_mean_ml_s", "u_peak_cm_s"]] = [7.5, 300.0]
    m.to_csv(patient_copy / "analysis" / "metrics.csv", index=False)
    (patient_copy / "analysis" / "bands.csv").unlink()  # an analysis from before bands.csv: computed again
    assert main(["report", str(patient_copy), "--out", str(patient_copy / "report.html"), "--patient-dir",
                 str(PATIENT)]) == 0
    page = text_of(patient_copy / "report.html")
    assert ("MCA: mean flow 7.50 ml/s, band 1.51–3.51 ml/s; peak speed 300 cm/s, band 28.5–129 cm/s. Likely cause: "
            "too much flow through a narrow vessel: 1.34 mm radius carries 7.50 ml/s.") in page
