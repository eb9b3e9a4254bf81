"""Haemodynamic metrics of one simulated scenario, per vessel (measured at the vessel's midpoint probe
over the last, periodic cycle), and the pressure drop across each stenosis.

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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..io.results import SimulationRecord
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
)
METRIC_UNITS = {m.name: m.unit for m in METRICS}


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
        "q_mean_ml_s": qm, "q_max_ml_s": float(q.max()), "q_min_ml_s": float(q.min()),
        "pulsatility_index": span / abs(qm) if qm != 0 else float("nan"),
        "resistance_index": span / float(qd.max()) if qd.max() > 0 else float("nan"),
        "flow_share": qm / total_inflow_ml_s if total_inflow_ml_s else float("nan"),
        "reverse_fraction": float(rev.mean()),
        "reverse_volume_ml": float(np.sum(np.abs(q[rev])) * dt),
    }


def pressure_metrics(p_dyn_cm2) -> dict:
    p = np.asarray(p_dyn_cm2, dtype=float) / MMHG_DYN_CM2
    return {"p_mean_mmHg": float(p.mean()), "p_sys_mmHg": float(p.max()), "p_dia_mmHg": float(p.min())}


def total_inflow_ml_s(rec: SimulationRecord) -> float:
    """Total mean inflow at the network's boundaries (summary.json: outflow positive, inflow negative)."""
    return float(-sum(min(b["q_mean_out_ml_s"], 0.0) for b in rec.summary.get("boundaries", {}).values()))


def stenosis_drop(rec: SimulationRecord, vessel_name: str) -> tuple[float, float]:
    """(proximal, distal) mean pressure [mmHg] across the first stenosis of the vessel with a lesion."""
    net = rec.case.network
    v = net.vessel(vessel_name)
    s = next(s for s in v.stenoses if s.area_reduction > 0)

    def mean_p(k):
        return float(rec.p_dyn_cm2[k].mean()) / MMHG_DYN_CM2

    ks = rec.probes_of(vessel_name)
    if s.at == "interior":
        xs = s.position_fraction * v.length_cm
        up = [k for k in ks if rec.probe_x_cm[k] < xs]
        down = [k for k in ks if rec.probe_x_cm[k] > xs]
        return mean_p(up[-1]), mean_p(down[0])
    if s.at == "outlet":
        b = rec.summary["boundaries"].get(v.to_node)
        return mean_p(ks[-1]), float(b["p_mean_mmHg"]) if b else float("nan")
    # inlet: the lesion is on the junction at the vessel's from-node
    node = v.from_node
    feeders = []
    for i, w in enumerate(net.vessels):
        if w.name == vessel_name:
            continue
        if w.to_node == node:
            k = rec.probes_of(w.name)[-1]
            feeders.append((float(rec.q_ml_s[k].mean()), k))
        elif w.from_node == node:
            k = rec.probes_of(w.name)[0]
            feeders.append((-float(rec.q_ml_s[k].mean()), k))
    if not feeders:  # a lesion at an inlet boundary is refused by Case.validate; nothing to compare with
        return float("nan"), mean_p(ks[0])
    return mean_p(max(feeders)[1]), mean_p(ks[0])


def area_reduction(rec: SimulationRecord) -> float:
    """The largest stenosis area reduction in the case (0 for a case without lesions)."""
    return max((s.area_reduction for v in rec.case.network.vessels for s in v.stenoses), default=0.0)


def sweep_variant(rec: SimulationRecord) -> tuple[str, str]:
    """(sweep name, the values of its axes other than a stenosis area reduction, e.g. 'C=1.2'); ('', '')
    for a hand-written scenario. Scenarios of one variant differ only in area reduction."""
    meta = rec.case.metadata
    if "sweep" not in meta:
        return "", ""
    values = meta.get("sweep_values", {})
    others = [f"{a['label']}={values[a['label']]:g}" for a in meta.get("sweep_axes", [])
              if not (a["kind"] == "stenosis" and a["parameter"] == "area_reduction")]
    return str(meta["sweep"]), ";".join(others)


def scenario_metrics(rec: SimulationRecord) -> list[dict]:
    """One row per vessel: scenario, sweep, variant, the outlet models, vessel, label, the area reduction, x of
    the probe, METRICS."""
    total = total_inflow_ml_s(rec)
    sweep, variant = sweep_variant(rec)
    outlets = "+".join(sorted({b.kind for b in rec.case.boundaries if b.role == "impedance"}))
    rows = []
    for v in rec.case.network.vessels:
        k = rec.midpoint(v.name)
        row = {"scenario": rec.scenario, "sweep": sweep, "variant": variant, "outlets": outlets, "vessel": v.name,
               "label": v.label,
               "area_reduction": area_reduction(rec), "x_cm": float(rec.probe_x_cm[k])}
        row.update(pressure_metrics(rec.p_dyn_cm2[k]))
        row.update(flow_metrics(rec.t_s, rec.q_ml_s[k], total_inflow_ml_s=total))
        if any(s.area_reduction > 0 for s in v.stenoses):
            prox, dist = stenosis_drop(rec, v.name)
            row["stenosis_dp_mmHg"] = prox - dist
            row["stenosis_pressure_ratio"] = dist / prox if prox else float("nan")
        else:
            row["stenosis_dp_mmHg"] = float("nan")
            row["stenosis_pressure_ratio"] = float("nan")
        rows.append(row)
    return rows
