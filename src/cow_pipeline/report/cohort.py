"""The cohort summary: `results/cohort/summary.csv` (one row per patient, scenario and vessel, with the
metrics, the label in one spelling and the patient's circle-of-Willis variant) and
`results/cohort/report.html` (per-patient overview with the vessels outside their healthy bands and the
variant, the imaged patients' vessel classes against the healthy bands, metric distributions of the
imaged patients and of the idealised models apart, links to each patient's report by relative path). A
patient without results is listed with the reason, not dropped: the failed job written last, from the
patient's status files (stage_status.py), else what is missing. Every path comes from layout.py; the
tables drawn are analysis/cohort.py's."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from .. import provenance
from ..analysis.cohort import canonical_labels, control_bands, distribution_rows, outside_count, unperfused_vessels
from ..analysis.metrics import LOWEST_PLAUSIBLE_MMHG
from ..analysis.tables import control_scenario
from ..errors import InputError
from ..io.analysis_files import read_bands, read_metrics
from ..io.atomic import atomic_dir
from ..io.jsonfile import read_json
from ..io.variant_json import read_variant
from ..physiology import bands as reference_bands
from ..layout import CohortLayout, ResultsLayout
from ..stage_status import latest_failure, read_statuses
from . import figures
from .html import data_uri, render

COHORT_BAND_AXES = {reference_bands.FLOW: "mean flow [ml/s]\n(|q| for PComm, AComm;\nlinear to 1, log beyond)",
                    reference_bands.SPEED: "peak speed [cm/s]\n(largest cross-sectional mean)"}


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


def patient_overview(pid: str, layout: ResultsLayout, metrics: pd.DataFrame, out_dir: Path, *,
                     bands: pd.DataFrame | None = None, variant: dict | None = None) -> dict:
    """The cohort table's row of a patient: its runs, its vessels below atmospheric pressure and outside
    their healthy bands (None without analysis/bands.csv), and its circle's variant (`variant`: the
    variant strings and description, or the reason variant.json was refused)."""
    scen = list(dict.fromkeys(metrics["scenario"]))
    control = control_scenario(metrics)
    conv, mass, inflow = 0, 0.0, float("nan")
    for sc in scen:
        s = layout.scenario_dir(sc) / "summary.json"
        if s.is_file():
            d = read_json(s)
            conv += bool(d.get("converged"))
            mass = max(mass, float(d.get("mass_balance_error", 0.0)))
            if sc == control:  # the control's inflow: a stenosis scenario's is what the lesion leaves
                inflow = -sum(min(b["q_mean_out_ml_s"], 0.0) for b in d.get("boundaries", {}).values())
    report = layout.report_html
    return {"patient": pid, "scenarios": len(scen), "vessels": metrics["vessel"].nunique(), "converged": conv,
            "mass_balance": f"{mass:.2g}", "max_stenosis": f"{100 * metrics['area_reduction'].max():.0f}",
            "inflow": f"{inflow:.3g}",
            # scenario-vessel pairs whose pressure falls below atmospheric anywhere along the vessel
            "below_atmospheric": int((metrics["p_lowest_mmHg"] < LOWEST_PLAUSIBLE_MMHG).sum())
            if "p_lowest_mmHg" in metrics else None,
            # None: no bands.csv (an older analysis), or no vessel with a class (the thesis's tapered tube)
            "outside_bands": outside_count(bands, metrics) if bands is not None and len(bands) else None,
            "imaged": layout.geometry_network.is_file(), **(variant or _NO_VARIANT),
            "report": os.path.relpath(report, out_dir) if report.is_file() else None}


_NO_VARIANT = {"anterior_variant": "", "posterior_variant": "", "variant_description": "", "variant_error": ""}


def _variant(layout: ResultsLayout) -> dict:
    """The cohort's columns of a patient's geometry/variant.json: empty where there is none; a refused file's
    reason in `variant_error`."""
    if not layout.geometry_variant.is_file():  # no geometry stage, or results from before variant.json
        return dict(_NO_VARIANT)
    try:
        v = read_variant(layout.geometry_variant)
    except InputError as e:
        return {**_NO_VARIANT, "variant_error": str(e)}
    return {"anterior_variant": v.anterior_variant or "", "posterior_variant": v.posterior_variant or "",
            "variant_description": v.description, "variant_error": ""}


def _optional(read, path: Path) -> pd.DataFrame | None:
    """A patient's optional analysis table (bands.csv, territories.csv), None where it is missing or refused
    (an analysis from before it existed: the patient's report and analyse name the problem)."""
    if not path.is_file():
        return None
    try:
        return read(path)
    except (InputError, pd.errors.ParserError, pd.errors.EmptyDataError):
        return None


@dataclass
class _Patient:
    """What the cohort reads of one patient with results."""

    pid: str
    metrics: pd.DataFrame
    bands: pd.DataFrame | None
    territories: pd.DataFrame | None
    imaged: bool


def _read_patients(cohort: CohortLayout, patients, out_dir: Path):
    """(the patients with results, [{patient, reason}] of those without, their overview rows)."""
    found, missing, overview = [], [], []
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
        bands = _optional(read_bands, pres.analysis.bands_csv)
        found.append(_Patient(pid, m, bands, _optional(pd.read_csv, pres.analysis.territories_csv),
                              pres.geometry_network.is_file()))
        overview.append(patient_overview(pid, pres, m, out_dir, bands=bands, variant=_variant(pres)))
    return found, missing, overview


def _summary(found, overview) -> pd.DataFrame:
    """summary.csv: every patient's metrics.csv rows, labels in one spelling, with the circle's variant."""
    if not found:
        return pd.DataFrame(columns=["patient", "anterior_variant", "posterior_variant"])
    variants = {o["patient"]: (o["anterior_variant"], o["posterior_variant"]) for o in overview}
    parts = [p.metrics.assign(patient=p.pid, label=canonical_labels(p.metrics),
                              anterior_variant=variants[p.pid][0], posterior_variant=variants[p.pid][1])
             for p in found]
    summary = pd.concat(parts, ignore_index=True)
    return summary[["patient"] + [c for c in summary.columns if c != "patient"]]


def _figures(found, tmp: Path) -> list[dict]:
    """The cohort's figures: the imaged patients' vessel classes over their bands, and the metric
    distributions of the imaged patients and of the idealised models apart (neither stretches the other's
    axes)."""
    figs = []
    imaged = [p for p in found if p.imaged and p.bands is not None]
    rows = [control_bands(p.bands, p.metrics).assign(patient=p.pid) for p in imaged]
    rows = [r for r in rows if len(r)]
    if rows:
        f = figures.cohort_bands(pd.concat(rows, ignore_index=True), tmp / "bands.png",
                                 population={k: (b.low, b.high) for k, b in reference_bands.BANDS.items()},
                                 classes=reference_bands.CLASSES, quantities=COHORT_BAND_AXES,
                                 log_scale=(reference_bands.FLOW,))
        figs.append({"key": "bands", "title": "Imaged patients against the healthy population",
                     "data_uri": data_uri(f),
                     "caption": "Each vessel class's mean flow (top; the magnitude for the communicating arteries) "
                                "and peak speed (bottom) in every imaged patient's control scenario, one dot per "
                                "patient and vessel (circles right, squares left, diamonds unlateralised), over "
                                "the band of healthy adults (shaded; docs/physiology.md). Open dots: the patient's "
                                "variant widened that vessel's band (its report and bands.csv give the band it "
                                "was checked against). Whole-brain trees have classes on their trunks only."})
    # a model without a vessel of the circle (the thesis's 100 cm tapered tube) apart from the cerebral ones
    cerebral = [p for p in found if not p.imaged and (p.bands is None or len(p.bands))]
    for group, title, members in (("imaged", "Imaged patients", [p for p in found if p.imaged]),
                                  ("idealised", "Idealised and thesis models", cerebral),
                                  ("other", "Models without a circle-of-Willis vessel",
                                   [p for p in found if not p.imaged and p not in cerebral])):
        if not members:
            continue
        dist = pd.concat([distribution_rows(p.metrics, p.territories, unperfused=unperfused_vessels(p.bands))
                          .assign(patient=p.pid) for p in members], ignore_index=True)
        f = figures.cohort_distributions(dist, tmp / f"distributions_{group}.png", title=title)
        figs.append({"key": f"distributions_{group}", "title": f"{title}: metric distributions",
                     "data_uri": data_uri(f),
                     "caption": f"{title} ({', '.join(p.pid for p in members)}). Boxes: quartiles over the patients "
                                "and scenarios, per vessel (its circle-of-Willis name, R-A1, R-P2, ..., else its "
                                "label, one spelling each); dots: one scenario of one patient. A whole-brain tree "
                                "is drawn per territory ('(territory)': the sum of the territory's outlet flows and "
                                "its share of the inflow; no pressure or pulsatility) and by its inflow trunks; its "
                                "other segments are in summary.csv."})
    return figs


def build_cohort(results_dir: Path, out_dir: Path, *, patients: list[str] | None = None) -> tuple[Path, list]:
    """Write summary.csv, report.html and the figures into out_dir (atomically).
    Returns (out_dir, missing) with missing = [{patient, reason}]."""
    results_dir = Path(results_dir)
    out_dir = Path(out_dir)
    if not results_dir.is_dir():
        raise InputError("not a folder; accepted: the workflow's results folder (one sub-folder per patient)",
                         source=str(results_dir))
    cohort = CohortLayout(results_dir)
    if patients is None:
        patients = cohort.patients(exclude=out_dir)
    found, missing, overview = _read_patients(cohort, patients, out_dir)
    if not found and not missing:
        raise InputError("no patient folders found", source=str(results_dir))
    summary = _summary(found, overview)
    with atomic_dir(out_dir) as tmp:
        summary.to_csv(tmp / "summary.csv", index=False, float_format="%.6g")
        figs = _figures(found, tmp)
        (tmp / "report.html").write_text(render(
            "cohort.html.j2", n_ok=len(found), n_patients=len(patients), n_rows=len(summary),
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
