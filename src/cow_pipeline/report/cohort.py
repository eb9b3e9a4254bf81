"""The cohort summary: `results/cohort/summary.csv` (one row per patient, scenario and vessel, with the
metrics) and `results/cohort/report.html` (per-patient overview, metric distributions, links to each
patient's report by relative path). A patient without results is listed with the reason, not dropped:
the failed job written last, from the patient's status files (stage_status.py), else what is missing.
Every path comes from layout.py."""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd

from .. import provenance
from ..analysis.metrics import LOWEST_PLAUSIBLE_MMHG
from ..errors import InputError
from ..io.analysis_files import read_metrics
from ..io.atomic import atomic_dir
from ..io.jsonfile import read_json
from ..layout import CohortLayout, ResultsLayout
from ..stage_status import latest_failure, read_statuses
from . import figures
from .html import data_uri, render


def outdating_failure(layout: ResultsLayout, output: Path) -> str | None:
    """'<job>.log: reason' of a job that failed after `output` was written (so `output` is out of date),
    from the status files; None when `output` is missing or no later job failed."""
    if not output.exists():
        return None
    failed = latest_failure(layout, since=output.stat().st_mtime)
    return failed.describe() if failed else None


def failure_reason(layout: ResultsLayout) -> str:
    """Why a patient has no analysis: the failed job written last (status/<job>.json), else what is missing."""
    if not layout.root.is_dir():
        return f"no results folder {layout.patient}/ (the workflow did not run this patient)"
    failed = latest_failure(layout)
    if failed:
        return failed.describe()
    if not layout.sim_dir.is_dir():
        return "no simulation results (sim/ missing) and no failed job in status/"
    return "analysis/metrics.csv missing (the analyse stage did not run or failed)"


def patient_overview(pid: str, layout: ResultsLayout, metrics: pd.DataFrame, out_dir: Path) -> dict:
    scen = list(dict.fromkeys(metrics["scenario"]))
    conv, mass, inflow = 0, 0.0, float("nan")
    for sc in scen:
        s = layout.scenario_dir(sc) / "summary.json"
        if s.is_file():
            d = read_json(s)
            conv += bool(d.get("converged"))
            mass = max(mass, float(d.get("mass_balance_error", 0.0)))
            inflow = -sum(min(b["q_mean_out_ml_s"], 0.0) for b in d.get("boundaries", {}).values())
    report = layout.report_html
    return {"patient": pid, "scenarios": len(scen), "vessels": metrics["vessel"].nunique(), "converged": conv,
            "mass_balance": f"{mass:.2g}", "max_stenosis": f"{100 * metrics['area_reduction'].max():.0f}",
            "inflow": f"{inflow:.3g}",
            # scenario-vessel pairs whose pressure falls below atmospheric anywhere along the vessel
            "below_atmospheric": int((metrics["p_lowest_mmHg"] < LOWEST_PLAUSIBLE_MMHG).sum())
            if "p_lowest_mmHg" in metrics else None,
            "report": os.path.relpath(report, out_dir) if report.is_file() else None}


def build_cohort(results_dir: Path, out_dir: Path, *, patients: list[str] | None = None) -> tuple[Path, list]:
    """Write summary.csv, report.html and the distribution figure into out_dir (atomically).
    Returns (out_dir, missing) with missing = [{patient, reason}]."""
    results_dir = Path(results_dir)
    out_dir = Path(out_dir)
    if not results_dir.is_dir():
        raise InputError("not a folder; accepted: the workflow's results folder (one sub-folder per patient)",
                         source=str(results_dir))
    cohort = CohortLayout(results_dir)
    if patients is None:
        patients = cohort.patients(exclude=out_dir)
    tables, overview, missing = [], [], []
    for pid in patients:
        pres = cohort.patient(pid)
        mpath = pres.analysis.metrics_csv
        later = outdating_failure(pres, mpath)
        if later or not mpath.is_file():  # a job that failed after the analysis was written outdates it
            missing.append({"patient": pid, "reason": later or failure_reason(pres)})
            continue
        try:
            m = read_metrics(mpath)
        except InputError as e:
            missing.append({"patient": pid, "reason": str(e)})
            continue
        tables.append(m.assign(patient=pid))
        overview.append(patient_overview(pid, pres, m, out_dir))
    if not tables and not missing:
        raise InputError("no patient folders found", source=str(results_dir))
    summary = pd.concat(tables, ignore_index=True) if tables else pd.DataFrame(columns=["patient"])
    cols = ["patient"] + [c for c in summary.columns if c != "patient"]
    summary = summary[cols]
    with atomic_dir(out_dir) as tmp:
        summary.to_csv(tmp / "summary.csv", index=False, float_format="%.6g")
        figs = []
        if tables:
            f = figures.cohort_distributions(summary, tmp / "distributions.png")
            figs.append({"title": "Metric distributions", "data_uri": data_uri(f),
                         "caption": "Boxes: quartiles over all patients and scenarios, per vessel label; dots: one "
                                    "scenario of one patient."})
        (tmp / "report.html").write_text(render(
            "cohort.html.j2", n_ok=len(tables), n_patients=len(patients), n_rows=len(summary),
            date=provenance.now_utc(), git_revision=provenance.git_revision(), missing=missing,
            patients=overview, figures=figs, lowest_plausible=LOWEST_PLAUSIBLE_MMHG))
    return out_dir, missing


def patient_status(pid: str, layout: ResultsLayout) -> str:
    """One line: cases simulated, cases failed, and where the report is or why there is none."""
    sims = [d for d in layout.simulations() if (d / "summary.json").is_file()]
    cases = layout.cases_dir
    since = cases.stat().st_mtime if cases.exists() else 0.0  # batches run from the current cases only
    failed = sorted({name for st in read_statuses(layout) if st.stage == "simulate" and st.mtime >= since
                     for name in st.failed_cases()})
    report = layout.report_html
    counts = f"{len(sims)} case(s) simulated, {len(failed)} failed" + (f" ({', '.join(failed)})" if failed else "")
    later = outdating_failure(layout, report)
    if report.is_file() and not later:
        return f"{pid}: {counts}; report {report}"
    return f"{pid}: FAILED: {later or failure_reason(layout)}; {counts}; logs in {layout.logs_dir}"
