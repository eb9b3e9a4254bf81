"""The tidy tables of a patient's analysis, built from results only (SimulationResult; no solver, no plotting).

* `metrics`: one row per scenario and vessel, a column per metric (analysis/scenario.py, METRICS).
* `wia[scenario]`: one row per vessel, probe position and wave (FCW, FEW, BCW, BEW): peak dI [W/m^2],
  peak dI/dt^2 [W/m^2/s^2], time of the peak, energy [J/m^2/s^2], and the two wave speeds at that probe.
* `sweep`: one row per scenario, vessel and metric: the metric against the swept area reduction (per
  sweep and variant: the sweep's other axis values), with its change relative to the control scenario
  (the hand-written scenario with the least area reduction).
* `wia_series[scenario]`: one row per vessel midpoint and sampling interval of the last cycle: the separated
  dI/dt^2 of each wave [W/m^2/s^2] (zero where the interval belongs to another wave). What the report's
  wave-intensity figure draws, so that a user can redraw it and the report does no physics.
* `territories`: one row per scenario and territory: the mean outflow of the territory's outlets, its
  share of the total inflow and Zarrinkoob et al. 2015's share (analysis/territories.py).
* `bands`: one row per scenario, classified vessel and quantity (mean flow, peak speed): the value against
  the healthy population's band, inside or not, the allowance applied and the likely cause
  (analysis/bands.py, physiology/bands.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..case import Case
from ..io.patient_network import read_patient_network, results_folder_of
from .bands import bands_table
from .metrics import METRICS
from .scenario import scenario_metrics
from ..anatomy import vessel_territories
from .territories import territory_table
from .wave_intensity import WAVES, site_wave_intensity, wave_summary

SWEEP_METRICS = tuple(m.name for m in METRICS if not m.name.startswith("stenosis_"))
# wia_series averages blocks of intervals where a site has more: a probe stored at every solver step has
# ~70 000 intervals per cycle, whose step-to-step jitter (a few %) only blurs a drawn line, in a 100 MB table
SERIES_MAX_ROWS_PER_SITE = 2000


@dataclass(frozen=True)
class PatientAnalysis:
    metrics: pd.DataFrame
    wia: dict  # scenario -> DataFrame
    sweep: pd.DataFrame
    wia_series: dict  # scenario -> DataFrame
    territories: pd.DataFrame | None = None
    bands: pd.DataFrame | None = None


def scenario_order(case: Case) -> tuple:
    """How a patient's scenarios are listed, and which is the control (the first): hand-written scenarios
    before each sweep's, by their largest area reduction, then in patient.yaml's order (metadata
    `order`; a case file without it comes after), then by name."""
    meta = case.metadata
    stenosis = max((s.area_reduction for v in case.network.vessels for s in v.stenoses), default=0.0)
    return (str(meta.get("sweep", "")), stenosis, meta.get("order", float("inf")), case.name)


def position_name(x_cm: float, length_cm: float) -> str:
    """inlet / q1 / mid / q3 / outlet for the named probe positions, else 'x=<cm>'."""
    for frac, name in ((0.0, "inlet"), (0.25, "q1"), (0.5, "mid"), (0.75, "q3"), (1.0, "outlet")):
        if abs(x_cm - frac * length_cm) < 1e-6:
            return name
    return f"x={x_cm:g}cm"


def record_wave_intensity(rec, probe: int):
    """Separated wave intensity at one probe of a record."""
    v = rec.case.network.vessel(rec.probe_vessel[probe])
    return site_wave_intensity(v, float(rec.probe_x_cm[probe]), rec.probe_p[probe], rec.probe_q[probe],
                               rec.probe_a[probe], rec.case.blood.density_g_cm3, rec.sample_dt_s)


def site_intensities(rec) -> dict:
    """Separated wave intensity at every probe of a record (probe index -> WaveIntensity), computed once for
    both WIA tables."""
    return {k: record_wave_intensity(rec, k) for v in rec.case.network.vessels for k in rec.probes_of(v.name)}


def wia_table(rec, sites: dict) -> pd.DataFrame:
    rows = []
    for v in rec.case.network.vessels:
        for k in rec.probes_of(v.name):
            wi = sites[k]
            c_model = float(np.mean(wi.c_cm_s))
            for w, s in wave_summary(wi).items():
                rows.append({"scenario": rec.scenario, "vessel": v.name, "x_cm": float(rec.probe_x_cm[k]),
                             "position": position_name(float(rec.probe_x_cm[k]), v.length_cm), "wave": w,
                             **s, "c_model_cm_s": c_model, "c_ss_cm_s": wi.c_ss_cm_s,
                             "sample_dt_s": wi.dt_s})
    return pd.DataFrame(rows)


def wia_series(rec, sites: dict) -> pd.DataFrame:
    """dI/dt^2 of each wave at every vessel's midpoint probe, one row per sampling interval; where a site
    has more than SERIES_MAX_ROWS_PER_SITE intervals, one row per block of k of them with their mean
    (t_s the block's mean time), so that each wave's energy, the integral of dI/dt^2, stays that of
    wia.csv."""
    parts = []
    for name in rec.vessel_names:
        k = rec.midpoint(name)
        wi = sites[k]
        n = len(wi.t_s)
        starts = np.arange(0, n, max(1, -(-n // SERIES_MAX_ROWS_PER_SITE)))
        counts = np.diff(np.append(starts, n))

        def block_mean(y):
            return np.add.reduceat(y, starts) / counts

        parts.append(pd.DataFrame({"scenario": rec.scenario, "vessel": name, "x_cm": float(rec.probe_x_cm[k]),
                                   "t_s": block_mean(wi.t_s),
                                   **{f"{w}_W_m2_s2": block_mean(wi.wave_series(w)) * wi.per_dt2 for w in WAVES}},
                                  index=pd.RangeIndex(starts.size)))
    return pd.concat(parts, ignore_index=True)


def control_scenario(metrics: pd.DataFrame) -> str:
    """The control scenario of a metrics table: the hand-written scenario (no sweep) with the least area
    reduction, the first of equals in the table's order (scenario_order); among all scenarios if none is
    hand-written."""
    plain = metrics[metrics["sweep"].fillna("") == ""]
    pool = plain if len(plain) else metrics
    return str(pool.sort_values("area_reduction", kind="stable")["scenario"].iloc[0])


def flow_change_vs_control(metrics: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    """Per scenario and vessel (the rows of `metrics`): the mean pressure and flow, and the change of the
    mean flow against the control scenario's in percent, 100 (q - q_control) / |q_control| (NaN where the
    control's flow is 0, and in the control itself); and the control's name. The report's at-a-glance table."""
    control = control_scenario(metrics)
    q0 = metrics["vessel"].map(metrics[metrics["scenario"] == control].set_index("vessel")["q_mean_ml_s"])
    q = metrics["q_mean_ml_s"]
    change = [100 * (qi - q0i) / abs(q0i) if q0i and sc != control else float("nan")
              for qi, q0i, sc in zip(q, q0, metrics["scenario"])]
    out = metrics[["scenario", "vessel", "area_reduction", "p_mean_mmHg", "q_mean_ml_s"]].copy()
    out["q_change_vs_control_percent"] = change
    return out, control


def sweep_table(metrics: pd.DataFrame) -> pd.DataFrame:
    long = metrics.melt(id_vars=["scenario", "sweep", "variant", "outlets", "vessel", "label", "area_reduction"],
                        value_vars=list(SWEEP_METRICS), var_name="metric", value_name="value")
    ref = long[long["scenario"] == control_scenario(metrics)].set_index(["vessel", "metric"])["value"]
    base = long.set_index(["vessel", "metric"]).index.map(ref)
    long["control_value"] = np.asarray(base, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        long["change_vs_control"] = (long["value"] - long["control_value"]) / long["control_value"].abs()
    return long.sort_values(["vessel", "metric", "sweep", "variant", "area_reduction"], kind="stable").reset_index(
        drop=True)


def analyse_patient(records, network: dict | None = None) -> PatientAnalysis:
    """`network`: the patient's network.json (for its vessels' `territory`); default: the geometry stage's
    beside the results (io/patient_network.py), else the territories follow the vessels' labels."""
    records = sorted(records, key=lambda r: scenario_order(r.case))
    if network is None:
        folder = results_folder_of(records[0].sim_dir) if records else None
        network = read_patient_network(folder) if folder is not None else None
    metrics = pd.DataFrame([row for rec in records for row in scenario_metrics(rec)])
    sites = {rec.scenario: site_intensities(rec) for rec in records}
    return PatientAnalysis(metrics=metrics, wia={r.scenario: wia_table(r, sites[r.scenario]) for r in records},
                           sweep=sweep_table(metrics),
                           wia_series={r.scenario: wia_series(r, sites[r.scenario]) for r in records},
                           territories=pd.concat([territory_table(r, vessel_territories(r.case.network.vessels,
                                                                                        network))
                                                  for r in records], ignore_index=True),
                           bands=bands_table(records, metrics, network))


__all__ = ["PatientAnalysis", "analyse_patient", "scenario_order", "control_scenario", "flow_change_vs_control",
           "site_intensities", "wia_table", "wia_series", "sweep_table", "record_wave_intensity", "WAVES",
           "territory_table"]
