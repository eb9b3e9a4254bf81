"""The per-patient report: `results/<patient>/report.html` plus its figures as PNG files.

Reads result files only: `sim/<scenario>/` (result.py, SimulationResult.read), `analysis/` (computed in
memory by analysis/ when the analyse stage has not run), `geometry/qc.png` and the radius QC flags of
`geometry/vessels.csv` when the geometry stage made them, and the patient's network.json
(io/patient_network.py) for coordinates and territories. It draws and formats; the numbers are analysis/'s.

A network of any size gives a report of bounded size: the vessels drawn one by one are chosen by
report/selection.py (every vessel of a network of up to 24, else the named circle-of-Willis vessels and
the largest few); the others are in the territory summaries (analysis/territories.csv and distributions
over the vessels) and in the linked CSV tables.
"""

from __future__ import annotations

import json
import os
import logging
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import yaml

from .. import anatomy, provenance
from ..physiology import bands as reference_bands
from ..physiology import population
from ..analysis.bands import bands_table, outside
from ..analysis.impedance import outlet_impedances
from ..analysis.metrics import LOWEST_PLAUSIBLE_MMHG, METRICS
from ..analysis.tables import analyse_patient, flow_change_vs_control, scenario_order
from ..analysis.territories import OTHER, TERRITORY_COLUMNS, territory_table
from ..anatomy import vessel_territories
from ..errors import CowError, InputError
from ..io.analysis_files import read_bands, read_metrics
from ..io.atomic import atomic_dir, atomic_write_text
from ..io.jsonfile import read_json
from ..io.patient_network import network_file, read_patient_network
from ..io.vtk_network import VTP_NAME, schematic_node_positions
from ..layout import ResultsLayout
from ..patient_folder import plan_patient
from ..result import SimulationResult
from . import figures
from .demand import demand_context, variant_context
from .html import data_uri, render, table_html
from .selection import VesselSelection, merged_polylines, node_points, select_vessels, vessel_polylines

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Figure:
    key: str
    title: str
    caption: str
    path: Path
    vessels: tuple = ()  # the vessels drawn one by one (a row or a line each), where the figure has such


@dataclass(frozen=True)
class ReportPlan:
    """What the report draws: the vessels one by one (selection), the network's coordinates (lines, from
    `line_source`: 'centerlines', 'nodes', ..., or None and 'none'), each vessel's territory, and the
    territory table (analysis/territories.csv)."""

    selection: VesselSelection
    lines: dict | None
    line_source: str
    territory: dict
    territories: pd.DataFrame
    network: dict | None = field(default=None, repr=False)


#: outlets drawn in the impedance figure of a network whose drawn vessels end at none
MAX_IMPEDANCE_OUTLETS = 6


def _analysis_tables(patient_results: Path, records, network=None):
    """metrics, the WIA rows, the midpoint WIA series (scenario -> table), the territory table and the band
    check: from analysis/ when present and complete, else computed now."""
    adir = ResultsLayout(patient_results).analysis
    scen = [r.scenario for r in records]
    if adir.metrics_csv.is_file() and all(p.is_file() for s in scen for p in (adir.wia_csv(s), adir.wia_series_csv(s))):
        metrics = read_metrics(adir.metrics_csv)
        # every metric of this version (a metrics.csv from before one was added is computed again)
        if sorted(metrics["scenario"].unique()) == sorted(scen) and all(m.name in metrics for m in METRICS):
            wia = pd.concat([pd.read_csv(adir.wia_csv(s)) for s in scen], ignore_index=True)
            return (metrics, wia, {s: pd.read_csv(adir.wia_series_csv(s)) for s in scen},
                    _territories(adir.territories_csv, records, network),
                    _bands(adir.bands_csv, records, metrics, network))
    a = analyse_patient(records, network)
    return a.metrics, pd.concat(list(a.wia.values()), ignore_index=True), a.wia_series, a.territories, a.bands


def _bands(path: Path, records, metrics: pd.DataFrame, network) -> pd.DataFrame:
    """analysis/bands.csv when it covers every scenario; else computed now (an analysis written before the
    file existed)."""
    if path.is_file():
        b = read_bands(path)
        if set(b["scenario"]) == {r.scenario for r in records}:
            return b
    return bands_table(records, metrics, network)


def _territories(path: Path, records, network) -> pd.DataFrame:
    """analysis/territories.csv when it covers every scenario; else computed from the summaries now (an
    analysis written before the file existed)."""
    if path.is_file():
        t = pd.read_csv(path)
        if set(TERRITORY_COLUMNS) <= set(t.columns) and set(t["scenario"]) == {r.scenario for r in records}:
            return t
    return pd.concat([territory_table(r, vessel_territories(r.case.network.vessels, network)) for r in records],
                     ignore_index=True)


def plan_report(records, territories: pd.DataFrame, network: dict | None) -> ReportPlan:
    case = records[0].case
    lines, source = vessel_polylines(case, network)
    return ReportPlan(selection=select_vessels(case), lines=lines, line_source=source,
                      territory=vessel_territories(case.network.vessels, network), territories=territories,
                      network=network)


def _drawn_note(sel: VesselSelection) -> str:
    if sel.is_whole:
        return ""
    return (f" {len(sel.shown)} of {len(sel.shown) + len(sel.summarised)} vessels are drawn: the named "
            "circle-of-Willis vessels and the largest; the others are in the territory summaries and metrics.csv.")


def _wia_vessels(sel: VesselSelection) -> tuple:
    """The vessels of the wave-intensity and metric-against-area-reduction figures: every vessel of a whole
    network, else the named ones (the shown, if none has a circle name)."""
    return sel.shown if sel.is_whole else (sel.named or sel.shown)


def _impedance_nodes(case, sel: VesselSelection) -> set:
    """Every outlet of a whole network; else the outlets at the ends of the drawn vessels, or where there
    are none, those of the largest outlet vessels (MAX_IMPEDANCE_OUTLETS)."""
    outlets = {b.node for b in case.boundaries if b.role == "impedance"}
    if sel.is_whole:
        return outlets
    shown = set(sel.shown)
    nodes = {n for v in case.network.vessels if v.name in shown for n in (v.from_node, v.to_node) if n in outlets}
    if nodes:
        return nodes
    ends = sorted(((-(v.r_proximal_cm + v.r_distal_cm), n) for v in case.network.vessels
                   for n in (v.from_node, v.to_node) if n in outlets))
    return {n for _, n in ends[:MAX_IMPEDANCE_OUTLETS]}


def _network_vtp_figure(control, fig_dir: Path) -> list[Figure]:
    """The control scenario's network.vtp rendered (report/figures.network_render), or nothing where the
    folder has none (results from before it) or the render failed (logged)."""
    vtp = control.sim_dir / VTP_NAME if control.sim_dir is not None else None
    if vtp is None or not vtp.is_file():
        return []
    png, why = figures.network_render(vtp, fig_dir / "network_vtp.png")
    if png is None:
        log.warning("%s: %s", vtp, why)
        return []
    return [Figure("network_vtp", "Network for ParaView and 3D Slicer",
                   f"sim/{control.scenario}/{VTP_NAME} as ParaView or 3D Slicer opens it (rendered off-screen with "
                   "pyvista): tubes of the vessels' radius coloured by the mean pressure over the last cycle at every "
                   "grid node and probe. Beside it, network_series.pvd holds the last cycle at every stored time (open it in "
                   "ParaView and press play).", png)]


def make_figures(patient_results: Path, records, metrics, wia_series: dict, fig_dir: Path,
                 plan: ReportPlan) -> list[Figure]:
    control = records[0]
    sel = plan.selection
    note = _drawn_note(sel)
    named = list(_wia_vessels(sel))
    # waveform and wave-intensity figures show the hand-written scenarios; sweeps enter the metric figure
    shown = [r for r in records if "sweep" not in r.case.metadata] or records
    out = []
    qc = ResultsLayout(patient_results).geometry_qc
    if qc.is_file():
        out.append(Figure("qc", "Geometry quality control",
                          "Centerlines over the segmented lumen, coloured by vessel (geometry stage).", qc))
    ctrl = metrics[metrics["scenario"] == control.scenario].set_index("vessel")
    if plan.lines is not None:
        case = control.case
        at = node_points(plan.network)
        inlet_nodes = {b.node for b in case.inlets}
        outlet_nodes = {b.node for b in case.boundaries} - inlet_nodes
        stenosed = sorted({v.name for r in records for v in r.case.network.vessels
                           if any(s.area_reduction > 0 for s in v.stenoses)})
        radius = {v.name: 5.0 * (v.r_proximal_cm + v.r_distal_cm) for v in case.network.vessels}
        n_merged = sum(1 for m in case.metadata.get("short_vessels") or () if m.get("action") == "merged")
        merged_note = (f" ({n_merged} short vessels the solver merged into their junctions in grey)" if n_merged
                       else "")
        if (plan.network or {}).get("frame"):
            merged_note += " (turned from the file's frame into the anatomical one network.json gives)"
        out.append(Figure(
            "network", "Vessel network",
            f"The network from its {plan.line_source} ({len(plan.lines)} vessels), seen from above and from "
            f"the front{merged_note}; each vessel coloured by its mean pressure (top) and mean flow (bottom, log "
            f"scale) at its midpoint in the control scenario {control.scenario}; line width grows with the radius; "
            + ("names on every vessel" if sel.is_whole else "names on the circle-of-Willis vessels")
            + "; inlets green triangles, outlets purple dots.",
            figures.network_map(plan.lines, radius, ctrl["p_mean_mmHg"].to_dict(), ctrl["q_mean_ml_s"].to_dict(),
                                fig_dir / "network_map.png", labelled=list(_wia_vessels(sel)),
                                inlets=[at[n] for n in inlet_nodes if n in at],
                                outlets=[at[n] for n in outlet_nodes if n in at], stenosed=stenosed,
                                merged=merged_polylines(case, plan.network),
                                title=f"{control.case.name.split('/')[0]}: vessel network, "
                                      f"{len(case.network.vessels)} vessels"),
            tuple(plan.lines)))
    out.extend(_network_vtp_figure(control, fig_dir))
    if plan.lines is None or sel.is_whole:
        out.append(Figure("schematic", "Vessel network" if plan.lines is None else "Vessel graph",
                          "Vessels with their length and mean radius; inlets green, outlets purple with their boundary "
                          "model; stenosed vessels red." + ("" if sel.is_whole else
                                                           " Labels on the named and largest vessels only."),
                          figures.network_schematic(control.case, fig_dir / "network.png",
                                                    labelled=None if sel.is_whole else set(sel.shown),
                                                    positions=schematic_node_positions(control.case)
                                                    if plan.lines is None else None)))
    has_territory = any(t for t in plan.territory.values())
    if has_territory:
        drawn = [r.scenario for r in shown][:4]
        vessel_values = pd.DataFrame({"territory": [plan.territory.get(v) or OTHER for v in ctrl.index],
                                      "p_mean_mmHg": ctrl["p_mean_mmHg"].to_numpy(),
                                      "q_mean_ml_s": ctrl["q_mean_ml_s"].to_numpy()})
        t = plan.territories
        reached = sorted({tt for tt in plan.territory.values() if tt in anatomy.TERRITORIES})
        partial = (f" This network reaches {len(reached)} of the six territories ({', '.join(reached)}): it carries "
                   "only part of the cerebral flow, so its shares cannot match Zarrinkoob's one for one."
                   if len(reached) < len(anatomy.TERRITORIES) else "")
        first_four = f" The first four of {len(shown)} scenarios are drawn." if len(shown) > 4 else ""
        out.append(Figure(
            "territories", "Territories",
            ("" if sel.is_whole else "Left: ") + "The mean outflow of each territory's outlets as a share of the "
            "total inflow (analysis/territories.csv; 'other': outlets of vessels with no territory, e.g. the "
            "circle's own), beside Zarrinkoob et al. 2015's shares of the total cerebral flow (phase-contrast "
            "MRI, 49 healthy elderly subjects)"
            + ("." if sel.is_whole else
               "; middle and right: the distribution of every vessel's midpoint mean pressure and mean flow per "
               f"territory in {control.scenario} (boxes: quartiles and median; whiskers: 1.5 interquartile ranges; "
               "the number of vessels under each name).") + partial + first_four,
            figures.territory_summary(t[t["scenario"].isin(drawn)], vessel_values, fig_dir / "territories.png",
                                      reference=population.TERRITORY_SHARES, distributions=not sel.is_whole)))
    out.append(Figure("positions", f"Pressure and flow along each vessel ({control.scenario})",
                      "Inlet, midpoint and outlet of every drawn vessel over the last cycle of the control scenario "
                      "(thesis figures 5.3-5.9)." + note,
                      figures.pressure_flow_positions(control, fig_dir / "positions.png", vessels=sel.shown),
                      sel.shown))
    if len(shown) > 1:
        out.append(Figure("overlays", "Scenarios compared",
                          "Midpoint pressure and flow of every drawn vessel, one line per scenario (thesis figures "
                          "6.1-6.9)" + (" (the sweeps' scenarios are in the metric figure and tables)."
                                        if len(shown) < len(records) else ".") + note,
                          figures.scenario_overlays(shown, fig_dir / "overlays.png", vessels=sel.shown), sel.shown))
    out.append(Figure("wia", "Separated wave intensity",
                      "FCW, FEW (forward, positive) and BCW, BEW (backward, negative) at each vessel's midpoint, "
                      "one row per vessel with the scenarios side by side along it on one intensity scale "
                      "(thesis figures 6.4-6.12)." + ("" if sel.is_whole else
                                                      " The named circle-of-Willis vessels only; every vessel's "
                                                      "numbers are in wia.csv and wia_series.csv."),
                      figures.wave_intensity_grid(shown, wia_series, fig_dir / "wave_intensity.png", vessels=named),
                      tuple(named)))
    if any(b.kind == "structured_tree" for r in shown for b in r.case.boundaries):
        out.append(Figure("impedance", "Outlet impedance",
                          "Modulus and phase of each outlet's input impedance at the harmonics of the period "
                          "(thesis figure 3.4), and the impedance in time z(t) (3.23): structured trees (their own "
                          "recursion, and the passive rational fit the solver applies, dashed) and Windkessels."
                          + ("" if sel.is_whole else " The outlets of the drawn vessels (else of the largest)."),
                          figures.outlet_impedance(outlet_impedances(shown, nodes=_impedance_nodes(control.case, sel)),
                                                   fig_dir / "outlet_impedance.png", label_scenarios=len(shown) > 1)))
    if metrics["area_reduction"].nunique() > 1:
        out.append(Figure("sweep", "Metrics against area reduction",
                          "Each vessel's midpoint metrics against the stenosis area reduction of the scenario "
                          "(thesis figure 6.13); dashed and dotted lines: the sweeps' variants (e.g. outlet "
                          "compliances scaled, thesis 6.6)." + ("" if sel.is_whole else
                                                                 " The named circle-of-Willis vessels only."),
                          figures.metrics_vs_area_reduction(metrics, fig_dir / "metrics_vs_area_reduction.png",
                                                            vessels=named), tuple(named)))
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
    """The at-a-glance table: one row per scenario, each vessel's mean pressure and flow and the flow's change
    against the control (analysis/tables.py, flow_change_vs_control)."""
    changes, control = flow_change_vs_control(metrics)
    rows = []
    for sc, grp in changes.groupby("scenario", sort=False):
        row = {"scenario": sc, "area reduction [%]": 100 * float(grp["area_reduction"].iloc[0])}
        for _, r in grp.iterrows():
            row[f"{r['vessel']} p [mmHg]"] = r["p_mean_mmHg"]
            row[f"{r['vessel']} q [ml/s]"] = r["q_mean_ml_s"]
            if sc != control:
                dq = r["q_change_vs_control_percent"]
                row[f"{r['vessel']} Δq"] = "–" if pd.isna(dq) else f"{dq:+.1f} %"
        rows.append(row)
    return pd.DataFrame(rows).fillna("–"), control


def implausible_pressures(metrics: pd.DataFrame) -> list[str]:
    """One line per scenario and vessel whose pressure falls below LOWEST_PLAUSIBLE_MMHG anywhere along it
    (metrics.csv `p_lowest_mmHg`), lowest first, with the vessel's peak speed."""
    low = metrics[metrics["p_lowest_mmHg"] < LOWEST_PLAUSIBLE_MMHG].sort_values("p_lowest_mmHg")
    return [f"{r.vessel} in {r.scenario}: {r.p_lowest_mmHg:.0f} mmHg, peak speed {r.u_peak_cm_s:.0f} cm/s"
            for r in low.itertuples()]


#: scenarios drawn in the band figure: the control and the next hand-written ones
MAX_BAND_SCENARIOS = 4
BAND_AXES = {reference_bands.FLOW: "mean flow [ml/s] (|q|: its magnitude); linear to 1, log beyond",
             reference_bands.SPEED: "peak speed [cm/s] (largest cross-sectional mean)"}


def _band_scenarios(records) -> list[str]:
    """The control and the next hand-written scenarios (records in scenario_order), MAX_BAND_SCENARIOS."""
    plain = [r.scenario for r in records if "sweep" not in r.case.metadata]
    return (plain or [records[0].scenario])[:MAX_BAND_SCENARIOS]


def _band_figure(bands: pd.DataFrame, records, sel: VesselSelection, fig_dir: Path) -> Figure | None:
    """Each drawn classified vessel's mean flow and peak speed over its band; None without one."""
    drawn = bands[bands["vessel"].isin(set(sel.shown))]
    if drawn.empty:
        return None
    scen = _band_scenarios(records)
    others = (f"; the other hand-written scenarios ({', '.join(scen[1:])}) as open markers" if len(scen) > 1 else "")
    path = figures.band_check(drawn[drawn["scenario"].isin(scen)], fig_dir / "bands.png", scenarios=scen,
                              population={k: (b.low, b.high) for k, b in reference_bands.BANDS.items()},
                              quantities=BAND_AXES, log_scale=(reference_bands.FLOW,))
    vessels = tuple(dict.fromkeys(drawn["vessel"]))
    return Figure("bands", "Against the healthy population",
                  f"Each classified vessel's mean flow (left) and peak speed (right) in {scen[0]} (filled dots"
                  f"{others}) over the band of healthy adults it is checked against (shaded; analysis/bands.csv). "
                  "Where the network's variant calls for an allowance (named under the vessel), the population's "
                  "band before it is outlined dashed. Red: outside the band. Classes without a speed band "
                  "(VA, A2, PComm: no source measured their velocity) say so."
                  + ("" if sel.is_whole else " The drawn vessels only; every classified vessel is in bands.csv."),
                  path, vessels)


def _value(x: float, unit: str) -> str:
    """A flow to 0.01 ml/s, a speed to 1 cm/s (to 0.1 cm/s below 100, so that a speed just outside its band
    does not read as the band's edge)."""
    return f"{x:.2f}" if unit == "ml/s" else f"{x:.0f}" if abs(x) >= 100 else f"{x:.1f}"


def _band_range(r) -> str:
    return f"{'|q| ' if 'magnitude' in r.compared else ''}{_value(r.band_low, r.unit)}–{_value(r.band_high, r.unit)}"


def band_findings(bands: pd.DataFrame, control: str) -> dict:
    """The at-a-glance verdict of the band check: the control's classified vessels, one line per vessel
    outside a band (its values, bands, allowance and likely cause), the vessels not checked and the count
    of scenario-vessel pairs outside in the other scenarios."""
    ctrl = bands[bands["scenario"] == control]
    bad = outside(bands, control)
    lines = []
    for vessel, g in bad.groupby("vessel", sort=False):
        r0 = g.iloc[0]
        what = "; ".join(f"{reference_bands.QUANTITY_NAMES[r.quantity]} {_value(r.value, r.unit)} {r.unit}, "
                         f"band {_band_range(r)} {r.unit}" for r in g.itertuples())
        name = vessel if vessel == r0["class"] else f"{vessel} ({r0['class']})"
        allowance = f", allowing for {r0.allowance}" if r0.allowance else ""
        causes = "; ".join(dict.fromkeys(c for c in g["cause"] if c))
        lines.append(f"{name}{allowance}: {what}. Likely cause: {causes}.")
    rest = outside(bands)
    rest = rest[rest["scenario"] != control]
    return {"n_classified": ctrl["vessel"].nunique(), "n_outside": bad["vessel"].nunique(), "lines": lines,
            "not_checked": sorted(set(ctrl.loc[~ctrl["checked"].astype(bool), "vessel"])),
            "n_other": len(rest.drop_duplicates(["scenario", "vessel"])),
            "other_scenarios": rest["scenario"].nunique()}


def _inside_text(checked, inside) -> str:
    return "not checked" if not checked else "yes" if str(inside) == "True" else "NO"


def _band_rows_html(rows: pd.DataFrame, *, with_scenario: bool) -> str:
    """bands.csv rows as the report's table: one row per scenario and vessel, flow and speed side by side."""
    out = []
    for (sc, vessel), g in rows.groupby(["scenario", "vessel"], sort=False):
        r0 = g.iloc[0]
        row = {"scenario": sc} if with_scenario else {}
        row.update({"vessel": vessel, "class": r0["class"]})
        for q, head, short in ((reference_bands.FLOW, "mean flow [ml/s]", "flow"),
                               (reference_bands.SPEED, "peak speed [cm/s]", "speed")):
            r = g[g["quantity"] == q]
            if r.empty:
                row.update({head: "–", f"{short} band": "no band", f"{short} inside": ""})
                continue
            r = next(r.itertuples())
            row.update({head: _value(r.value, r.unit), f"{short} band": _band_range(r),
                        f"{short} inside": _inside_text(r.checked, r.inside)})
        row["allowance"] = r0["allowance"] or ""
        row["likely cause"] = "; ".join(dict.fromkeys(c for c in g["cause"].fillna("") if c))
        out.append(row)
    return table_html(pd.DataFrame(out), left=("scenario", "vessel", "class", "flow inside", "speed inside",
                                               "allowance", "likely cause"), wrap=("allowance", "likely cause"))


def _reference_html() -> str:
    """The population's bands (physiology/bands.py), one row per class and quantity, with their sources and
    what is particular about how each was made (the rule shared by all is in the text above the table)."""
    t = pd.DataFrame([{"class": b.vessel_class, "quantity": f"{reference_bands.QUANTITY_NAMES[q]} "
                       f"[{reference_bands.QUANTITY_UNITS[q]}]", "low": b.low, "high": b.high,
                       "compared": "magnitude" if b.magnitude else "value", "source": b.source,
                       "note": b.how[len(reference_bands.HOW[q]):].lstrip("; ") if b.how.startswith(
                           reference_bands.HOW[q]) else b.how}
                      for (_, q), b in reference_bands.BANDS.items()])
    return table_html(t, digits=3, left=("class", "quantity", "compared", "source", "note"), wrap=("source", "note"))


def _bands_context(bands: pd.DataFrame, control: str, sel: VesselSelection, band_fig: Figure | None) -> dict:
    """What the template's at-a-glance verdict and its "Against the healthy population" section show."""
    shown = bands if sel.is_whole else bands[bands["vessel"].isin(set(sel.shown))]
    ctrl = shown[shown["scenario"] == control]
    bad = outside(shown)
    pairs = set(zip(bad["scenario"], bad["vessel"])) - {(control, v) for v in ctrl["vessel"]}
    rest = shown[[p in pairs for p in zip(shown["scenario"], shown["vessel"])]]
    return {"findings": band_findings(bands, control),
            "table": _band_rows_html(ctrl, with_scenario=False) if len(ctrl) else None,
            "other_table": _band_rows_html(rest, with_scenario=True) if len(rest) else None,
            "reference": _reference_html(), "classes": ", ".join(reference_bands.CLASSES),
            "figure": None if band_fig is None else {"title": band_fig.title, "caption": band_fig.caption,
                                                     "data_uri": data_uri(band_fig.path)}}


def _network_json_of(patient_dir: Path | None) -> Path | None:
    """The network.json a patient folder's patient.yaml names (`network_json:`), or None: no folder, another
    kind of network, or a folder that cannot be planned (its check and cases stages name why)."""
    if patient_dir is None:
        return None
    try:
        plan = plan_patient(Path(patient_dir))
    except CowError:
        return None
    return plan.network_file if plan.network == "network_json" else None


def build_patient_report(patient_results: Path, out_file: Path, *, patient_dir: Path | None = None,
                         fig_dir: Path | None = None) -> Path:
    patient_results = Path(patient_results)
    sims = ResultsLayout(patient_results).simulations()
    if not sims:
        raise InputError("no simulation results (sim/<scenario>/ folders); accepted: a patient's results folder "
                         "as written by the workflow", source=str(patient_results))
    records = [SimulationResult.read(d) for d in sims]
    records.sort(key=lambda r: scenario_order(r.case))  # the control first
    network_json = _network_json_of(patient_dir)
    network = read_patient_network(patient_results, network_json)
    metrics, wia, wia_series, territories, bands = _analysis_tables(patient_results, records, network)
    order = {r.scenario: i for i, r in enumerate(records)}
    metrics = metrics.sort_values(["scenario"], key=lambda s: s.map(order), kind="stable")
    bands = bands.sort_values(["scenario"], key=lambda s: s.map(order), kind="stable")
    plan = plan_report(records, territories, network)
    fig_dir = Path(fig_dir) if fig_dir else Path(out_file).with_name("figures")
    with atomic_dir(fig_dir) as tmp:
        figs = make_figures(patient_results, records, metrics, wia_series, tmp, plan)
        band_fig = _band_figure(bands, records, plan.selection, tmp)
        _write_manifest(tmp / "figures.json", figs + ([band_fig] if band_fig else []), plan)
        html = _render(patient_results, records, metrics, wia, order, figs, patient_dir, plan, Path(out_file),
                       bands=_bands_context(bands, records[0].scenario, plan.selection, band_fig))
    atomic_write_text(Path(out_file), html)
    return Path(out_file)


def _write_manifest(path: Path, figs, plan: ReportPlan) -> None:
    """figures/figures.json: what each figure draws (its file, and the vessels drawn one by one), and the
    report's choice of vessels, for a reader (or a test) that wants to know without looking at pixels."""
    sel = plan.selection
    d = {"network_drawn_from": plan.line_source, "vessels_shown": list(sel.shown), "vessels_named": list(sel.named),
         "vessels_summarised": list(sel.summarised),
         "figures": [{"key": f.key, "title": f.title,
                      "file": f.path.name if f.path.parent == path.parent else str(f.path),
                      "vessels": list(f.vessels)} for f in figs]}
    path.write_text(json.dumps(d, indent=1))


#: vessels.csv columns shown for vessels with a radius QC flag (geometry/radius_qc.py)
GEOMETRY_QC_COLUMNS = {"name": "vessel", "label": "label", "qc_flags": "QC flags", "length_mm": "length [mm]",
                       "r_proximal_mm": "r proximal [mm]", "r_distal_mm": "r distal [mm]",
                       "r_median_mm": "r median [mm]"}


def _geometry_qc(patient_results: Path, sel: VesselSelection) -> dict | None:
    """The vessels the geometry stage flagged (geometry/vessels.csv `qc_flags`); None without that column.
    A summarised network lists the drawn vessels' flags only (and counts every flag)."""
    path = ResultsLayout(patient_results).geometry_vessels
    if not path.is_file():
        return None
    table = pd.read_csv(path, dtype={"qc_flags": str}, keep_default_na=False)
    if "qc_flags" not in table.columns:
        return None
    flagged = table[table["qc_flags"].str.strip() != ""]
    listed = flagged if sel.is_whole else flagged[flagged["name"].isin(sel.shown)]
    cols = [c for c in GEOMETRY_QC_COLUMNS if c in flagged.columns]
    shown = listed[cols].rename(columns=GEOMETRY_QC_COLUMNS)
    codes = flagged["qc_flags"].str.split(";").explode().str.strip().value_counts()
    return {"n_vessels": len(table), "n_flagged": len(flagged), "n_listed": len(listed),
            "by_code": ", ".join(f"{c} {n}" for c, n in codes.items() if c),
            "table": table_html(shown, left=("vessel", "label", "QC flags")) if len(listed) else None}


def _calibration(patient_results: Path) -> dict | None:
    """calibration/calibration.json's tables for the report (the same rows as the file), or None."""
    path = ResultsLayout(patient_results).calibration
    if not path.is_file():
        return None
    d = read_json(path)
    targets = pd.DataFrame([{"target": t["name"], "value": t["value"], "tolerance": t["tolerance"],
                             "weight": t["weight"], "linear fit": t["linear_fit"],
                             "reached": float("nan") if t["reached"] is None else t["reached"],
                             "within tolerance": {True: "yes", False: "NO", None: "not simulated"}[t["within_tolerance"]]}
                            for t in d["targets"]])
    params = pd.DataFrame([{"parameter": p["name"], "outlets": ", ".join(p["vessels"]) or "every flow inlet",
                            "factor": p["factor"], "linear fit": p["linear_fit_factor"], "lower": p["lower"],
                            "upper": p["upper"]} for p in d["parameters"]])
    return {"scenario": d["scenario"], "converged": d["converged"], "missed": ", ".join(d["missed"]),
            "simulations": d["simulations"], "linear_evaluations": d["linear_evaluations"],
            "linear_seconds": f"{d['linear_seconds']:.2f}", "seconds": f"{d['seconds']:.1f}",
            "targets": table_html(targets, digits=5, left=("target", "within tolerance")),
            "parameters": table_html(params, digits=5, left=("parameter", "outlets"))}


def _provenance_record(patient_results: Path) -> dict | None:
    """The workflow's provenance.json (written by the check stage) for the report: when the patient was
    checked, with which software, the configuration as written and every input with its SHA-256."""
    path = ResultsLayout(patient_results).provenance
    if not path.is_file():
        return None
    d = read_json(path)
    config = (d.get("configuration") or {}).get("patient.yaml") or {}
    return {"checked_at": d.get("checked_at", "?"), "git_revision": d.get("git_revision", "?"),
            "configuration": yaml.safe_dump(config, sort_keys=False, allow_unicode=True, width=110),
            "inputs": table_html(pd.DataFrame(d.get("inputs") or []), left=("path", "sha256")),
            "versions": table_html(pd.DataFrame([d.get("packages") or {}]))}


def _links(patient_results: Path, records, out_file: Path, network_path: Path | None = None) -> list[dict]:
    """The per-vessel tables beside the report, as relative links (the report is one file; the tables stay
    files a reader opens in a spreadsheet): only those that exist."""
    layout = ResultsLayout(patient_results)
    adir = layout.analysis
    items = [(adir.metrics_csv, "every vessel's metrics, per scenario"),
             (adir.territories_csv, "flow per territory, per scenario"),
             (adir.bands_csv, "every classified vessel against the healthy population's bands, per scenario"),
             (adir.sweep_csv, "the metrics against the swept parameter")]
    for r in records:
        items += [(adir.wia_csv(r.scenario), f"{r.scenario}: wave intensity at every probe"),
                  (adir.wia_series_csv(r.scenario), f"{r.scenario}: wave-intensity series at every midpoint"),
                  (r.sim_dir / "waveforms.csv", f"{r.scenario}: pressure and flow at every probe")]
    items += [(layout.geometry_vessels, "the geometry stage's vessel table"),
              (layout.geometry_network, "the geometry stage's network")]
    if network_path is not None and network_path.parent != layout.geometry_dir:
        items.append((network_path, "the patient's network (coordinates and territories)"))
    base = Path(out_file).resolve().parent
    return [{"href": Path(os.path.relpath(p.resolve(), base)).as_posix(), "what": what} for p, what in items
            if p.is_file()]


def _territory_table(t: pd.DataFrame, order: dict) -> str:
    """One row per territory: Zarrinkoob's share, the outlets and vessels, and each scenario's share and flow."""
    t = t.sort_values("scenario", key=lambda s: s.map(order), kind="stable")
    first = t[t["scenario"] == t["scenario"].iloc[0]].set_index("territory")
    wide = pd.DataFrame({"territory": first.index,
                         "Zarrinkoob 2015 [%]": 100 * first["zarrinkoob_share"].to_numpy(),
                         "outlets": first["n_outlets"].to_numpy(), "vessels": first["n_vessels"].to_numpy()})
    for sc, g in t.groupby("scenario", sort=False):
        g = g.set_index("territory").reindex(first.index)
        wide[f"{sc} [%]"] = 100 * g["share"].to_numpy()
        wide[f"{sc} q [ml/s]"] = g["q_mean_ml_s"].to_numpy()
    total = {"territory": "all outlets", "Zarrinkoob 2015 [%]": 100 * first["zarrinkoob_share"].sum(),
             "outlets": int(first["n_outlets"].sum()), "vessels": int(first["n_vessels"].sum())}
    for sc, g in t.groupby("scenario", sort=False):
        total[f"{sc} [%]"] = 100 * g["share"].sum()
        total[f"{sc} q [ml/s]"] = g["q_mean_ml_s"].sum()
    return table_html(pd.concat([wide, pd.DataFrame([total])], ignore_index=True), left=("territory",))


def _render(patient_results, records, metrics, wia, order, figs, patient_dir, plan: ReportPlan,
            out_file: Path, *, bands: dict) -> str:
    sel = plan.selection
    drawn = set(sel.shown)
    glance, control = _glance(metrics[metrics["vessel"].isin(drawn)])
    meta = records[0].case.metadata
    patient = str(meta.get("patient") or patient_results.name)
    named = set(_wia_vessels(sel))
    mid = _wia_midpoints(wia[wia["vessel"].isin(named)], order)
    solver_rows = [{"scenario": r.scenario, "converged": "yes" if r.converged else "NO",
                    "cycles": r.cycles, "dt [s]": r.dt_s,
                    "probe sampling [ms]": 1e3 * r.sample_dt_s, "cells": r.n_cells,
                    # local time stepping (docs/solver.md): which vessels took several substeps per step
                    "substeps": (f"{r.substeps} on {len(r.substepped_vessels)} vessels" if r.substeps > 1 else "none"),
                    "mass-balance error": r.mass_balance_error, "wall time [s]": r.wall_time_s,
                    "last Δp [mmHg]": r.history[-1][0] if r.history else float("nan")}
                   for r in records]
    inputs = None
    if patient_dir is not None and Path(patient_dir).is_dir():
        files = [p for p in Path(patient_dir).iterdir() if p.is_file() and not p.name.startswith(".")]
        inputs = table_html(pd.DataFrame(provenance.file_table(files)), left=("path", "sha256"))
    cases = pd.DataFrame(provenance.file_table([r.sim_dir / "case.json" for r in records]))
    versions = pd.DataFrame([provenance.package_versions()])
    metric_cols = ["scenario", "vessel", "area_reduction", *[m.name for m in METRICS]]
    n_vessels = len(records[0].case.network.vessels)
    has_territory = any(t for t in plan.territory.values())
    return render(
        "patient.html.j2", patient=patient, description=meta.get("patient_description") or "",
        n_scenarios=len(records), date=provenance.now_utc(), stenosed=sorted(
            {v.name for r in records for v in r.case.network.vessels if any(s.area_reduction > 0 for s in v.stenoses)}),
        control=control, all_converged=all(r.converged for r in records),
        implausible=implausible_pressures(metrics), lowest_plausible=LOWEST_PLAUSIBLE_MMHG,
        glance_table=table_html(glance, left=("scenario",)),
        figures=[{"key": f.key, "title": f.title, "caption": f.caption, "data_uri": data_uri(f.path)} for f in figs],
        metric_doc="; ".join(f"{m.name} [{m.unit}]: {m.doc}" for m in METRICS) + ".",
        metrics_table=table_html(metrics.loc[metrics["vessel"].isin(drawn), metric_cols], left=("scenario", "vessel")),
        wia_table=table_html(mid, left=("scenario", "vessel")),
        n_vessels=n_vessels, n_drawn=len(sel.shown), n_named=len(named), whole=sel.is_whole,
        territory_table=_territory_table(plan.territories, order) if has_territory else None,
        links=_links(patient_results, records, out_file, network_file(patient_results, _network_json_of(patient_dir))),
        sample_dt_ms=f"{1e3 * records[0].sample_dt_s:.3g}",
        solver_table=table_html(pd.DataFrame(solver_rows), left=("scenario", "converged")),
        solver_settings=json.dumps(records[0].case.solver.to_dict()),
        inputs=inputs, cases=table_html(cases, left=("path", "sha256")),
        git_revision=provenance.git_revision(), versions=table_html(versions),
        provenance_record=_provenance_record(patient_results),
        references=meta.get("references") or [], geometry_qc=_geometry_qc(patient_results, sel),
        calibration=_calibration(patient_results), bands=bands,
        variant=variant_context(patient_results, records[0].case), demand=demand_context(records[0].case),
    )
