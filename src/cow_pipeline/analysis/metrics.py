"""Haemodynamic metrics, their definitions and their formulas over one probe's series (the vessel's
midpoint probe over the last, periodic cycle); one scenario's table of them is analysis/scenario.py's.
summary.json's per-vessel numbers are `midpoint_statistics`, so that they are computed here only.

Definitions (q(t) the flow, T the period; q_d = q sign(mean q), the flow in the direction it mostly
goes, so a collateral that runs against the drawn direction of its vessel is measured the same way):

* p_mean, p_sys, p_dia: mean, maximum and minimum pressure [mmHg]
* q_mean, q_max, q_min: mean, maximum and minimum of q [ml/s] (signed, in the vessel's direction)
* pulsatility index PI = (max q_d - min q_d) / mean q_d            (Gosling and King 1974)
* resistance index RI = (max q_d - min q_d) / max q_d               (Pourcelot 1974, with the cycle's
  minimum standing for the end-diastolic value)
* flow_share = mean q / total mean inflow of the network (signed)
* reverse_fraction: share of the cycle with q_d < 0; reverse_volume_ml: integral of |q| over it, per cycle
  (the collateral signal in PComm and AComm)
* stenosis_dp_mmHg: mean pressure just proximal minus just distal of the lesion; stenosis_pressure_ratio:
  distal over proximal mean pressure (an FFR-like index). A lesion `at: inlet` sits on the junction into
  the vessel: proximal is the vessel feeding that node most (its end probe), distal the stenosed vessel's
  inlet probe; `at: outlet` is measured from the vessel's outlet probe to the boundary's mean pressure
  (summary.json `boundaries`); `at: interior` between the probes nearest either side of the lesion.

Along the whole vessel (every probe of it, not only the midpoint), the check of a plausible state:
* p_lowest_mmHg: the lowest pressure at any of its probes over the cycle [mmHg]
* u_peak_cm_s: the largest cross-sectional mean speed |q| / A at any of its probes over the cycle [cm/s]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..units import MMHG_DYN_CM2


@dataclass(frozen=True)
class Metric:
    name: str
    unit: str
    doc: str


METRICS = (
    Metric("p_mean_mmHg", "mmHg", "mean pressure"),
    Metric("p_sys_mmHg", "mmHg", "systolic (maximum) pressure"),
    Metric("p_dia_mmHg", "mmHg", "diastolic (minimum) pressure"),
    Metric("q_mean_ml_s", "ml/s", "mean flow (signed, vessel direction)"),
    Metric("q_max_ml_s", "ml/s", "maximum flow"),
    Metric("q_min_ml_s", "ml/s", "minimum flow"),
    Metric("pulsatility_index", "-", "(max - min) / mean of the flow in its mean direction"),
    Metric("resistance_index", "-", "(max - min) / max of the flow in its mean direction"),
    Metric("flow_share", "-", "mean flow / total mean inflow"),
    Metric("reverse_fraction", "-", "share of the cycle with flow against its mean direction"),
    Metric("reverse_volume_ml", "ml", "volume moved against the mean direction per cycle"),
    Metric("stenosis_dp_mmHg", "mmHg", "mean pressure drop across the vessel's stenosis"),
    Metric("stenosis_pressure_ratio", "-", "distal / proximal mean pressure across the stenosis"),
    Metric("p_lowest_mmHg", "mmHg", "lowest pressure anywhere along the vessel (its probes) over the cycle"),
    Metric("u_peak_cm_s", "cm/s", "largest mean speed |q| / A anywhere along the vessel (its probes) over the cycle"),
)
METRIC_UNITS = {m.name: m.unit for m in METRICS}
# below atmospheric pressure a cerebral artery collapses (intracranial pressure is 5-15 mmHg above it) and
# the tube law is outside the range it was fitted on: the patient and cohort reports warn where
# p_lowest_mmHg is below this (docs/analysis.md)
LOWEST_PLAUSIBLE_MMHG = 0.0


def flow_range(q_ml_s) -> dict:
    """Mean, maximum and minimum of a flow series [ml/s] (signed, in the vessel's direction)."""
    q = np.asarray(q_ml_s, dtype=float)
    return {"q_mean_ml_s": float(q.mean()), "q_max_ml_s": float(q.max()), "q_min_ml_s": float(q.min())}


def flow_metrics(t_s, q_ml_s, *, total_inflow_ml_s: float | None = None) -> dict:
    """Flow metrics of one periodic series sampled uniformly over one period (t_s from 0, step dt)."""
    q = np.asarray(q_ml_s, dtype=float)
    dt = float(t_s[1] - t_s[0])
    qm = float(q.mean())
    sign = 1.0 if qm >= 0 else -1.0
    qd = sign * q
    rev = qd < 0
    span = float(qd.max() - qd.min())
    return {
        **flow_range(q),
        "pulsatility_index": span / abs(qm) if qm != 0 else float("nan"),
        "resistance_index": span / float(qd.max()) if qd.max() > 0 else float("nan"),
        "flow_share": qm / total_inflow_ml_s if total_inflow_ml_s else float("nan"),
        "reverse_fraction": float(rev.mean()),
        "reverse_volume_ml": float(np.sum(np.abs(q[rev])) * dt),
    }


def pressure_metrics(p_dyn_cm2) -> dict:
    p = np.asarray(p_dyn_cm2, dtype=float) / MMHG_DYN_CM2
    return {"p_mean_mmHg": float(p.mean()), "p_sys_mmHg": float(p.max()), "p_dia_mmHg": float(p.min())}


def along_vessel_extremes(p_dyn_cm2, q_ml_s, a_cm2) -> dict:
    """p_lowest_mmHg and u_peak_cm_s of a vessel from the series of all its probes, each (n_probes, n_t):
    pressure [dyn/cm^2], flow [ml/s], area [cm^2]."""
    p = np.asarray(p_dyn_cm2, dtype=float)
    u = np.abs(np.asarray(q_ml_s, dtype=float)) / np.asarray(a_cm2, dtype=float)
    return {"p_lowest_mmHg": float(p.min()) / MMHG_DYN_CM2, "u_peak_cm_s": float(u.max())}


def midpoint_statistics(p_dyn_cm2, q_ml_s) -> dict:
    """summary.json's numbers of a vessel (`vessels`), from its midpoint probe's pressure [dyn/cm^2] and
    flow [ml/s] series: p_mean, p_sys, p_dia [mmHg] and q_mean, q_max, q_min [ml/s], as in metrics.csv."""
    return {**pressure_metrics(p_dyn_cm2), **flow_range(q_ml_s)}
