"""`cow-pipeline analyse` and `report` on a simulated thesis patient: the tables, the stenosis pressure
drop against Young and Tsai's loss computed here from the case's own numbers, and the report's content."""

from __future__ import annotations

import math
import re
import shutil

import numpy as np
import pandas as pd
import pytest

from cow_pipeline.cli import main
from cow_pipeline.result import SimulationResult

from .conftest import PATIENT, SCENARIOS

RHO, MU = 1.06, 0.0488  # the patient's blood (patient.yaml)


def test_metrics_table_is_tidy_and_complete(results_root):
    m = pd.read_csv(results_root / PATIENT.name / "analysis" / "metrics.csv")
    assert len(m) == len(SCENARIOS) * 3  # ICA, MCA, ACA
    assert not m.duplicated(["scenario", "vessel"]).any()
    for sc in SCENARIOS:
        g = m[m["scenario"] == sc].set_index("vessel")
        # mass: the daughters' mean flows add up to the ICA's, and the ICA carries the whole inflow
        assert g.loc["MCA", "q_mean_ml_s"] + g.loc["ACA", "q_mean_ml_s"] == pytest.approx(g.loc["ICA", "q_mean_ml_s"],
                                                                                           rel=1e-3)
        assert g.loc["ICA", "flow_share"] == pytest.approx(1.0, rel=1e-3)
    sweep = pd.read_csv(results_root / PATIENT.name / "analysis" / "sweep.csv")
    mca = sweep[(sweep["vessel"] == "MCA") & (sweep["metric"] == "q_mean_ml_s")].set_index("area_reduction")
    assert mca.loc[0.9, "change_vs_control"] < -0.4  # thesis 6.4: MCA flow falls steeply at 90 %
    assert mca.loc[0.0, "change_vs_control"] == 0.0


def test_stenosis_pressure_drop_is_the_young_tsai_loss(results_root):
    """With static-pressure junctions (this patient), the ICA-end to MCA-inlet pressure difference is the
    lesion's loss at every step; its cycle mean is the mean of (6.1) over the MCA inlet flow (the
    inertance term averages to zero over a period)."""
    rec = SimulationResult.read(results_root / PATIENT.name / "sim" / "mca_stenosis_90")
    mca = rec.case.network.vessel("MCA")
    s = mca.stenoses[0]
    q = rec.probe_q[rec.probes_of("MCA")[0]]
    rp, ls = mca.r_proximal_cm, s.length_fraction * mca.length_cm
    ap = math.pi * rp**2
    ratio = 1.0 / (1.0 - s.area_reduction)
    kv = 16.0 * (ls / rp) * ratio**2
    loss = MU * kv / (2 * math.pi * rp**3) * q + RHO * 1.52 / (2 * ap**2) * (ratio - 1.0) ** 2 * q * np.abs(q)
    expected_mmHg = float(loss.mean()) / 1333.22
    m = pd.read_csv(results_root / PATIENT.name / "analysis" / "metrics.csv").set_index(["scenario", "vessel"])
    got = m.loc[("mca_stenosis_90", "MCA"), "stenosis_dp_mmHg"]
    print(f"stenosis drop {got:.4f} mmHg, Young-Tsai mean {expected_mmHg:.4f} mmHg")
    assert got == pytest.approx(expected_mmHg, rel=5e-3)
    assert 0 < m.loc[("mca_stenosis_90", "MCA"), "stenosis_pressure_ratio"] < 1
    assert math.isnan(m.loc[("mca_stenosis_00", "MCA"), "stenosis_dp_mmHg"])


def test_wia_table_has_every_probe_and_wave(results_root):
    rec = SimulationResult.read(results_root / PATIENT.name / "sim" / "mca_stenosis_00")
    w = pd.read_csv(results_root / PATIENT.name / "analysis" / "mca_stenosis_00" / "wia.csv")
    assert len(w) == 4 * len(rec.probe_vessel)
    assert set(w["wave"]) == {"FCW", "FEW", "BCW", "BEW"}
    assert (w.loc[w["wave"].str[0] == "F", "peak_W_m2"] >= 0).all()
    assert (w.loc[w["wave"].str[0] == "B", "peak_W_m2"] <= 0).all()
    # dI is per sampling interval (the solver step): dI/dt^2 = dI / dt^2 exactly
    np.testing.assert_allclose(w["peak_W_m2_s2"], w["peak_W_m2"] / w["sample_dt_s"] ** 2, rtol=1e-5)
    assert np.allclose(w["sample_dt_s"], rec.dt_s)


def test_wia_series_is_the_net_intensity_of_the_probe_data(results_root):
    """The midpoint probe is stored at every solver step here, so a row of wia_series is the mean over a
    block of intervals. Each row's four waves add up to the block's mean (dP/dt)(dU/dt), computed here from
    the probe's own p, q and A; forward waves are >= 0, backward ones <= 0; each wave's energy (the
    integral over the cycle) is wia.csv's; and the peaks are no larger than wia.csv's and reach them within
    the averaging."""
    rec = SimulationResult.read(results_root / PATIENT.name / "sim" / "mca_stenosis_00")
    series = pd.read_csv(results_root / PATIENT.name / "analysis" / "mca_stenosis_00" / "wia_series.csv")
    peaks = pd.read_csv(results_root / PATIENT.name / "analysis" / "mca_stenosis_00" / "wia.csv")
    assert set(series["vessel"]) == {"ICA", "MCA", "ACA"}
    waves = ("FCW", "FEW", "BCW", "BEW")
    cols = [f"{w}_W_m2_s2" for w in waves]
    dt = rec.sample_dt_s
    for name, g in series.groupby("vessel"):
        k = rec.midpoint(name)
        p, u = rec.probe_p[k], rec.probe_q[k] / rec.probe_a[k]
        net = np.diff(p) * np.diff(u) / dt**2 * 1e-3  # W/m^2/s^2, one per interval
        assert 1 < len(g) <= 2000 < net.size  # blocks of intervals
        block = int(round((g["t_s"].iloc[1] - g["t_s"].iloc[0]) / dt))
        starts = np.arange(0, net.size, block)
        assert len(g) == starts.size
        counts = np.diff(np.append(starts, net.size))
        np.testing.assert_allclose(g[cols].sum(axis=1), np.add.reduceat(net, starts) / counts, rtol=1e-4,
                                   atol=1e-5 * np.abs(net).max())
        assert (g[cols[:2]] >= 0).all().all() and (g[cols[2:]] <= 0).all().all()
        mid = peaks[(peaks["vessel"] == name) & (peaks["position"] == "mid")].set_index("wave")
        for w, c in zip(waves, cols):
            energy = np.sum(g[c].to_numpy() * counts * dt)
            assert energy == pytest.approx(mid.loc[w, "energy_J_m2_s2"], rel=1e-4, abs=1e-6 * abs(energy) + 1e-12)
            top = np.abs(mid.loc[w, "peak_W_m2_s2"])
            assert np.abs(g[c]).max() <= top * (1 + 1e-5)
            assert np.abs(g[c]).max() >= 0.5 * top  # a peak spans many solver steps


def test_report_is_self_contained_and_states_its_inputs(results_root):
    html = (results_root / PATIENT.name / "report.html").read_text()
    assert len(html) < 5e6
    # nothing is fetched: every src is a data: URI, no script, no link to a stylesheet
    srcs = re.findall(r'src="([^"]*)"', html)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert "<script" not in html and "<link" not in html and "http://" not in html.replace(
        "http-equiv", "")
    assert "https://" not in html
    # inputs with their SHA-256 and the cases that ran
    import hashlib
    digest = hashlib.sha256((PATIENT / "patient.yaml").read_bytes()).hexdigest()
    assert digest in html
    for sc in SCENARIOS:
        assert sc in html
    for figure in ("Vessel network", "Pressure and flow along each vessel", "Scenarios compared",
                   "Separated wave intensity", "Metrics against area reduction"):
        assert figure in html


def test_the_report_warns_where_a_pressure_falls_below_atmospheric(results_root, patient_copy):
    """The simulated patient stays above 20 mmHg (no warning); with the MCA's lowest pressure in
    metrics.csv set to -12.3 mmHg at 512 cm/s, the report names it at a glance."""
    assert "Implausible state" not in (results_root / PATIENT.name / "report.html").read_text()
    m = pd.read_csv(patient_copy / "analysis" / "metrics.csv")
    assert (m["p_lowest_mmHg"] > 20).all() and (m["p_lowest_mmHg"] <= m["p_dia_mmHg"]).all()
    hit = (m["scenario"] == "mca_stenosis_90") & (m["vessel"] == "MCA")
    m.loc[hit, ["p_lowest_mmHg", "u_peak_cm_s"]] = [-12.3, 512.0]
    m.to_csv(patient_copy / "analysis" / "metrics.csv", index=False)
    assert main(["report", str(patient_copy), "--out", str(patient_copy / "report.html"), "--patient-dir",
                 str(PATIENT)]) == 0
    html = (patient_copy / "report.html").read_text()
    assert "Implausible state: the pressure falls below 0 mmHg" in html
    assert "MCA in mca_stenosis_90: -12 mmHg, peak speed 512 cm/s" in html


def test_the_cohort_counts_the_vessels_below_atmospheric_per_patient(results_root, tmp_path):
    """Two copies of the patient, one with two scenario-vessel rows of metrics.csv below 0 mmHg: the cohort's
    patient table shows 0 and 2 (the second marked bad)."""
    results = tmp_path / "results"
    for pid in ("plain", "low"):
        shutil.copytree(results_root / PATIENT.name, results / pid, ignore=shutil.ignore_patterns("network_series*"))
    m = pd.read_csv(results / "low" / "analysis" / "metrics.csv")
    m.loc[m["vessel"] == "MCA", "p_lowest_mmHg"] = -3.0
    m.to_csv(results / "low" / "analysis" / "metrics.csv", index=False)
    assert main(["cohort", str(results), "--out", str(results / "cohort")]) == 0
    html = (results / "cohort" / "report.html").read_text()
    rows = {pid: re.search(rf'<td class="l">{pid}</td>(.*?)</tr>', html, re.S).group(1) for pid in ("plain", "low")}
    assert '<td class="">0</td>' in rows["plain"] and '<td class="bad">2</td>' in rows["low"]
