"""The per-patient report: `results/<patient>/report.html` plus its figures as PNG files.

Reads result files only: `sim/<scenario>/` (io/results.py), `analysis/` (computed in memory when the
analyse stage has not run), and `geometry/qc.png` and the radius QC flags of `geometry/vessels.csv`
when the geometry stage made them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from .. import provenance
from ..analysis.metrics import METRICS
from ..analysis.tables import analyse_patient, scenario_order
from ..errors import InputError
from ..io.analysis_files import read_metrics
from ..io.atomic import atomic_dir, atomic_write_text
from ..io.results import find_simulations, read_simulation
from . import figures
from .html import data_uri, render, table_html


@dataclass(frozen=True)
class Figure:
    key: str
    title: str
    caption: str
    path: Path


def _analysis_tables(patient_results: Path, records):
    """metrics, the WIA rows and the midpoint WIA series (scenario -> table): from analysis/ when present
    and complete, else computed now."""
    adir = patient_results / "analysis"
    scen = [r.scenario for r in records]
    if (adir / "metrics.csv").is_file() and all((adir / s / f).is_file() for s in scen
                                                for f in ("wia.csv", "wia_series.csv")):
        metrics = read_metrics(adir / "metrics.csv")
        if sorted(metrics["scenario"].unique()) == sorted(scen):
            wia = pd.concat([pd.read_csv(adir / s / "wia.csv") for s in scen], ignore_index=True)
            return metrics, wia, {s: pd.read_csv(adir / s / "wia_series.csv") for s in scen}
    a = analyse_patient(records)
    return a.metrics, pd.concat(list(a.wia.values()), ignore_index=True), a.wia_series


def make_figures(patient_results: Path, records, metrics, wia_series: dict, fig_dir: Path) -> list[Figure]:
    control = records[0]
    # waveform and wave-intensity figures show the hand-written scenarios; sweeps enter the metric figure
    shown = [r for r in records if "sweep" not in r.case.metadata] or records
    out = []
    qc = patient_results / "geometry" / "qc.png"
    if qc.is_file():
        out.append(Figure("qc", "Geometry quality control",
                          "Centerlines over the segmented lumen, coloured by vessel (geometry stage).", qc))
    out.append(Figure("network", "Vessel network",
                      "Vessels with their length and mean radius; inlets green, outlets purple with their boundary "
                      "model; stenosed vessels red.",
                      figures.network_schematic(control.case, fig_dir / "network.png")))
    out.append(Figure("positions", f"Pressure and flow along each vessel ({control.scenario})",
                      "Inlet, midpoint and outlet of every vessel over the last cycle of the control scenario "
                      "(thesis figures 5.3-5.9).", figures.pressure_flow_positions(control, fig_dir / "positions.png")))
    if len(shown) > 1:
        out.append(Figure("overlays", "Scenarios compared",
                          "Midpoint pressure and flow of every vessel, one line per scenario (thesis figures 6.1-6.9)"
                          + (" (the sweeps' scenarios are in the metric figure and tables)." if len(shown) < len(records)
                             else "."), figures.scenario_overlays(shown, fig_dir / "overlays.png")))
    out.append(Figure("wia", "Separated wave intensity",
                      "FCW, FEW (forward, positive) and BCW, BEW (backward, negative) at each vessel's midpoint, "
                      "one row per vessel with the scenarios side by side along it on one intensity scale "
                      "(thesis figures 6.4-6.12).",
                      figures.wave_intensity_grid(shown, wia_series, fig_dir / "wave_intensity.png")))
    if any(b.kind == "structured_tree" for r in shown for b in r.case.boundaries):
        out.append(Figure("impedance", "Outlet impedance",
                          "Modulus and phase of each outlet's input impedance (thesis figure 3.4): structured trees "
                          "(their own recursion, and the passive fit the solver uses) and Windkessels.",
                          figures.outlet_impedance(shown, fig_dir / "outlet_impedance.png")))
    if metrics["area_reduction"].nunique() > 1:
        out.append(Figure("sweep", "Metrics against area reduction",
                          "Each vessel's midpoint metrics against the stenosis area reduction of the scenario "
                          "(thesis figure 6.13); dashed and dotted lines: the sweeps' variants (e.g. outlet "
                          "compliances scaled, thesis 6.6).",
                          figures.metrics_vs_area_reduction(metrics, fig_dir / "metrics_vs_area_reduction.png")))
    return out


def _wia_midpoints(wia: pd.DataFrame, order: dict) -> pd.DataFrame:
    """One row per scenario and vessel: each wave's peak dI/dt^2 with its time, energy, and both wave speeds."""
    mid = wia[wia["position"] == "mid"]
    rows = []
    for (sc, vessel), g in mid.groupby(["scenario", "vessel"], sort=False):
        w = g.set_index("wave")
        row = {"scenario": sc, "vessel": vessel, "c model [m/s]": w["c_model_cm_s"].iloc[0] / 100,
               "c sum-of-squares [m/s]": w["c_ss_cm_s"].iloc[0] / 100}
        for wave in ("FCW", "FEW", "BCW", "BEW"):
            pk, t = w.loc[wave, "peak_W_m2_s2"], w.loc[wave, "t_peak_s"]
            row[f"{wave} peak [kW/m²/s²] at t [s]"] = f"{pk / 1e3:.4g} at {t:.3f}" if pk else "0"
            row[f"{wave} energy [kJ/m²/s²]"] = w.loc[wave, "energy_J_m2_s2"] / 1e3
        rows.append(row)
    out = pd.DataFrame(rows)
    return out.sort_values(["scenario", "vessel"], key=lambda s: s.map(order) if s.name == "scenario" else s,
                           kind="stable")


def _glance(metrics: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    plain = metrics[metrics["sweep"].fillna("") == ""]
    control = (plain if len(plain) else metrics).sort_values("area_reduction", kind="stable")["scenario"].iloc[0]
    base = metrics[metrics["scenario"] == control].set_index("vessel")
    rows = []
    for sc, grp in metrics.groupby("scenario", sort=False):
        row = {"scenario": sc, "area reduction [%]": 100 * float(grp["area_reduction"].iloc[0])}
        for _, r in grp.iterrows():
            q0 = base.loc[r["vessel"], "q_mean_ml_s"]
            row[f"{r['vessel']} p [mmHg]"] = r["p_mean_mmHg"]
            row[f"{r['vessel']} q [ml/s]"] = r["q_mean_ml_s"]
            if sc != control:
                row[f"{r['vessel']} Δq"] = f"{100 * (r['q_mean_ml_s'] - q0) / abs(q0):+.1f} %" if q0 else "–"
        rows.append(row)
    return pd.DataFrame(rows).fillna("–"), control


def build_patient_report(patient_results: Path, out_file: Path, *, patient_dir: Path | None = None,
                         fig_dir: Path | None = None) -> Path:
    patient_results = Path(patient_results)
    sims = find_simulations(patient_results)
    if not sims:
        raise InputError("no simulation results (sim/<scenario>/ folders); accepted: a patient's results folder "
                         "as written by the workflow", source=str(patient_results))
    records = [read_simulation(d) for d in sims]
    records.sort(key=lambda r: scenario_order(r.case))  # the control first
    metrics, wia, wia_series = _analysis_tables(patient_results, records)
    order = {r.scenario: i for i, r in enumerate(records)}
    metrics = metrics.sort_values(["scenario"], key=lambda s: s.map(order), kind="stable")
    fig_dir = Path(fig_dir) if fig_dir else Path(out_file).with_name("figures")
    with atomic_dir(fig_dir) as tmp:
        html = _render(patient_results, records, metrics, wia, order, make_figures(patient_results, records,
                                                                                    metrics, wia_series, tmp),
                       patient_dir)
    atomic_write_text(Path(out_file), html)
    return Path(out_file)


#: vessels.csv columns shown for vessels with a radius QC flag (geometry/radius_qc.py)
GEOMETRY_QC_COLUMNS = {"name": "vessel", "label": "label", "qc_flags": "QC flags", "length_mm": "length [mm]",
                       "r_proximal_mm": "r proximal [mm]", "r_distal_mm": "r distal [mm]",
                       "r_median_mm": "r median [mm]"}


def _geometry_qc(patient_results: Path) -> dict | None:
    """The vessels the geometry stage flagged (geometry/vessels.csv `qc_flags`); None without that column."""
    path = patient_results / "geometry" / "vessels.csv"
    if not path.is_file():
        return None
    table = pd.read_csv(path, dtype={"qc_flags": str}, keep_default_na=False)
    if "qc_flags" not in table.columns:
        return None
    flagged = table[table["qc_flags"].str.strip() != ""]
    cols = [c for c in GEOMETRY_QC_COLUMNS if c in flagged.columns]
    shown = flagged[cols].rename(columns=GEOMETRY_QC_COLUMNS)
    return {"n_vessels": len(table), "n_flagged": len(flagged),
            "table": table_html(shown, left=("vessel", "label", "QC flags")) if len(flagged) else None}


def _provenance_record(patient_results: Path) -> dict | None:
    """The workflow's provenance.json (written by the check stage) for the report: when the patient was
    checked, with which software, the configuration as written and every input with its SHA-256."""
    path = patient_results / "provenance.json"
    if not path.is_file():
        return None
    import yaml

    from ..io.jsonfile import read_json

    d = read_json(path)
    config = (d.get("configuration") or {}).get("patient.yaml") or {}
    return {"checked_at": d.get("checked_at", "?"), "git_revision": d.get("git_revision", "?"),
            "configuration": yaml.safe_dump(config, sort_keys=False, allow_unicode=True, width=110),
            "inputs": table_html(pd.DataFrame(d.get("inputs") or []), left=("path", "sha256")),
            "versions": table_html(pd.DataFrame([d.get("packages") or {}]))}


def _render(patient_results, records, metrics, wia, order, figs, patient_dir) -> str:
    glance, control = _glance(metrics)
    meta = records[0].case.metadata
    patient = str(meta.get("patient") or patient_results.name)
    mid = _wia_midpoints(wia, order)
    solver_rows = [{"scenario": r.scenario, "converged": "yes" if r.summary["converged"] else "NO",
                    "cycles": r.summary["cycles"], "dt [s]": r.summary["dt_s"],
                    "probe sampling [ms]": 1e3 * r.sample_dt_s, "cells": r.summary["n_cells"],
                    "mass-balance error": r.summary["mass_balance_error"], "wall time [s]": r.summary["wall_time_s"],
                    "last Δp [mmHg]": (r.summary.get("cycle_changes") or [{"dp_mmHg": float("nan")}])[-1]["dp_mmHg"]}
                   for r in records]
    inputs = None
    if patient_dir is not None and Path(patient_dir).is_dir():
        files = [p for p in Path(patient_dir).iterdir() if p.is_file() and not p.name.startswith(".")]
        inputs = table_html(pd.DataFrame(provenance.file_table(files)), left=("path", "sha256"))
    cases = pd.DataFrame(provenance.file_table([r.sim_dir / "case.json" for r in records]))
    versions = pd.DataFrame([provenance.package_versions()])
    metric_cols = ["scenario", "vessel", "area_reduction", *[m.name for m in METRICS]]
    return render(
        "patient.html.j2", patient=patient, description=meta.get("patient_description") or "",
        n_scenarios=len(records), date=provenance.now_utc(), stenosed=sorted(
            {v.name for r in records for v in r.case.network.vessels if any(s.area_reduction > 0 for s in v.stenoses)}),
        control=control, all_converged=all(r.summary["converged"] for r in records),
        glance_table=table_html(glance, left=("scenario",)),
        figures=[{"key": f.key, "title": f.title, "caption": f.caption, "data_uri": data_uri(f.path)} for f in figs],
        metric_doc="; ".join(f"{m.name} [{m.unit}]: {m.doc}" for m in METRICS) + ".",
        metrics_table=table_html(metrics[metric_cols], left=("scenario", "vessel")),
        wia_table=table_html(mid, left=("scenario", "vessel")),
        sample_dt_ms=f"{1e3 * records[0].sample_dt_s:.3g}",
        solver_table=table_html(pd.DataFrame(solver_rows), left=("scenario", "converged")),
        solver_settings=json.dumps(records[0].case.solver.to_dict()),
        inputs=inputs, cases=table_html(cases, left=("path", "sha256")),
        git_revision=provenance.git_revision(), versions=table_html(versions),
        provenance_record=_provenance_record(patient_results),
        references=meta.get("references") or [], geometry_qc=_geometry_qc(patient_results),
    )
