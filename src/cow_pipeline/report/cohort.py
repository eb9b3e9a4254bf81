"""The cohort summary: `results/cohort/summary.csv` (one row per patient, scenario and vessel, with the
metrics) and `results/cohort/report.html` (per-patient overview, metric distributions, links to each
patient's report by relative path). A patient without results is listed with the reason, not dropped."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pandas as pd

from .. import provenance
from ..errors import InputError
from ..io.analysis_files import read_metrics
from ..io.atomic import atomic_dir
from ..io.jsonfile import read_json
from . import figures
from .html import data_uri, render

_FAILURE = re.compile(r"(bad input|numerical failure|error|exception|traceback|killed)", re.IGNORECASE)
# what the stages print when they fail: the CLI's one paragraph, a batch's failed case, a traceback
_STAGE_FAILED = re.compile(r"^cow-pipeline [\w-]+: (bad input|numerical failure): |^case \d+/\d+ \S+: FAILED: |"
                           r"^Traceback \(most recent call last\)")
_CASE_FAILED = re.compile(r"^case \d+/\d+ (\S+): FAILED: ")


def _logs(patient_results: Path) -> list[Path]:
    d = patient_results / "logs"
    return sorted(d.glob("*.log")) if d.is_dir() else []


def latest_failure(patient_results: Path, since: float = 0.0) -> str | None:
    """The failure logged last by a stage of this patient, in a log written at or after `since` (a file
    time): 'LOG: message', or None. A failure newer than the analysis means the analysis is out of date."""
    for log in sorted(_logs(patient_results), key=lambda p: p.stat().st_mtime, reverse=True):
        if log.stat().st_mtime < since:
            continue
        lines = log.read_text(errors="replace").splitlines()
        for line in lines:
            if _STAGE_FAILED.search(line):
                if line.startswith("Traceback"):
                    line = next((x for x in reversed(lines) if x.strip()), line)
                return f"{log.name}: {line.strip()[:600]}"
    return None


def failure_reason(patient_results: Path) -> str:
    """Why a patient has no analysis: the latest failure paragraph in its logs, else what is missing."""
    if not patient_results.is_dir():
        return f"no results folder {patient_results.name}/ (the workflow did not run this patient)"
    latest = latest_failure(patient_results)
    if latest:
        return latest
    for log in _logs(patient_results):
        text = log.read_text(errors="replace")
        for line in text.splitlines():
            if _FAILURE.search(line):
                return f"{log.name}: {line.strip()[:600]}"
    if not (patient_results / "sim").is_dir():
        return "no simulation results (sim/ missing) and no failure in the logs"
    return "analysis/metrics.csv missing (the analyse stage did not run or failed)"


def patient_overview(pid: str, patient_results: Path, metrics: pd.DataFrame, out_dir: Path) -> dict:
    scen = list(dict.fromkeys(metrics["scenario"]))
    conv, mass, inflow = 0, 0.0, float("nan")
    for sc in scen:
        s = patient_results / "sim" / sc / "summary.json"
        if s.is_file():
            d = read_json(s)
            conv += bool(d.get("converged"))
            mass = max(mass, float(d.get("mass_balance_error", 0.0)))
            inflow = -sum(min(b["q_mean_out_ml_s"], 0.0) for b in d.get("boundaries", {}).values())
    report = patient_results / "report.html"
    return {"patient": pid, "scenarios": len(scen), "vessels": metrics["vessel"].nunique(), "converged": conv,
            "mass_balance": f"{mass:.2g}", "max_stenosis": f"{100 * metrics['area_reduction'].max():.0f}",
            "inflow": f"{inflow:.3g}",
            "report": os.path.relpath(report, out_dir) if report.is_file() else None}


def build_cohort(results_dir: Path, out_dir: Path, *, patients: list[str] | None = None) -> tuple[Path, list]:
    """Write summary.csv, report.html and the distribution figure into out_dir (atomically).
    Returns (out_dir, missing) with missing = [{patient, reason}]."""
    results_dir = Path(results_dir)
    out_dir = Path(out_dir)
    if not results_dir.is_dir():
        raise InputError("not a folder; accepted: the workflow's results folder (one sub-folder per patient)",
                         source=str(results_dir))
    if patients is None:
        patients = sorted(d.name for d in results_dir.iterdir()
                          if d.is_dir() and not d.name.startswith(".") and d.resolve() != out_dir.resolve()
                          and d.name != "cohort")
    tables, overview, missing = [], [], []
    for pid in patients:
        pres = results_dir / pid
        mpath = pres / "analysis" / "metrics.csv"
        later = latest_failure(pres, since=mpath.stat().st_mtime) if mpath.is_file() else None
        if later or not mpath.is_file():  # a stage that failed after the analysis was written outdates it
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
            patients=overview, figures=figs))
    return out_dir, missing


def patient_status(pid: str, patient_results: Path) -> str:
    """One line: cases simulated, cases failed, and where the report is or why there is none."""
    from ..io.results import find_simulations

    sims = [d for d in find_simulations(patient_results) if (d / "summary.json").is_file()]
    cases = patient_results / "cases"
    since = cases.stat().st_mtime if cases.exists() else 0.0  # batches run from the current cases only
    failed = sorted({m.group(1) for log in _logs(patient_results)
                     if log.name.startswith("simulate") and log.stat().st_mtime >= since
                     for m in map(_CASE_FAILED.match, log.read_text(errors="replace").splitlines()) if m})
    report = patient_results / "report.html"
    counts = f"{len(sims)} case(s) simulated, {len(failed)} failed" + (f" ({', '.join(failed)})" if failed else "")
    later = latest_failure(patient_results, since=report.stat().st_mtime) if report.is_file() else None
    if report.is_file() and not later:
        return f"{pid}: {counts}; report {report}"
    return f"{pid}: FAILED: {later or failure_reason(patient_results)}; {counts}; logs in {patient_results / 'logs'}"
