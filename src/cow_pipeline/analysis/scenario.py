"""One simulated scenario's metrics table: one row per vessel, the METRICS of analysis/metrics.py (their
definitions, the stenosis pressure drop's included) at the vessel's midpoint probe over the last cycle,
and the extremes along the whole vessel (all its probes).
"""

from __future__ import annotations

from ..units import MMHG_DYN_CM2
from .metrics import along_vessel_extremes, flow_metrics, pressure_metrics


def total_inflow_ml_s(rec) -> float:
    """Total mean inflow at the network's boundaries (summary.json: outflow positive, inflow negative)."""
    return float(-sum(min(q, 0.0) for q in rec.boundary_mean_flow.values()))


def stenosis_drop(rec, vessel_name: str) -> tuple[float, float]:
    """(proximal, distal) mean pressure [mmHg] across the first stenosis of the vessel with a lesion."""
    net = rec.case.network
    v = net.vessel(vessel_name)
    s = next(s for s in v.stenoses if s.area_reduction > 0)

    def mean_p(k):
        return float(rec.probe_p[k].mean()) / MMHG_DYN_CM2

    ks = rec.probes_of(vessel_name)
    if s.at == "interior":
        xs = s.position_fraction * v.length_cm
        up = [k for k in ks if rec.probe_x_cm[k] < xs]
        down = [k for k in ks if rec.probe_x_cm[k] > xs]
        return mean_p(up[-1]), mean_p(down[0])
    if s.at == "outlet":
        p_out = rec.boundary_mean_pressure.get(v.to_node)
        return mean_p(ks[-1]), float(p_out) / MMHG_DYN_CM2 if p_out is not None else float("nan")
    # inlet: the lesion is on the junction at the vessel's from-node
    node = v.from_node
    feeders = []
    for i, w in enumerate(net.vessels):
        if w.name == vessel_name:
            continue
        if w.to_node == node:
            k = rec.probes_of(w.name)[-1]
            feeders.append((float(rec.probe_q[k].mean()), k))
        elif w.from_node == node:
            k = rec.probes_of(w.name)[0]
            feeders.append((-float(rec.probe_q[k].mean()), k))
    if not feeders:  # a lesion at an inlet boundary is refused by Case.validate; nothing to compare with
        return float("nan"), mean_p(ks[0])
    return mean_p(max(feeders)[1]), mean_p(ks[0])


def area_reduction(rec) -> float:
    """The largest stenosis area reduction in the case (0 for a case without lesions)."""
    return max((s.area_reduction for v in rec.case.network.vessels for s in v.stenoses), default=0.0)


def sweep_variant(rec) -> tuple[str, str]:
    """(sweep name, the values of its axes other than a stenosis area reduction, e.g. 'C=1.2'); ('', '')
    for a hand-written scenario. Scenarios of one variant differ only in area reduction."""
    meta = rec.case.metadata
    if "sweep" not in meta:
        return "", ""
    values = meta.get("sweep_values", {})
    others = [f"{a['label']}={values[a['label']]:g}" for a in meta.get("sweep_axes", [])
              if not (a["kind"] == "stenosis" and a["parameter"] == "area_reduction")]
    return str(meta["sweep"]), ";".join(others)


def scenario_metrics(rec) -> list[dict]:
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
        row.update(pressure_metrics(rec.probe_p[k]))
        row.update(flow_metrics(rec.t_s, rec.probe_q[k], total_inflow_ml_s=total))
        if any(s.area_reduction > 0 for s in v.stenoses):
            prox, dist = stenosis_drop(rec, v.name)
            row["stenosis_dp_mmHg"] = prox - dist
            row["stenosis_pressure_ratio"] = dist / prox if prox else float("nan")
        else:
            row["stenosis_dp_mmHg"] = float("nan")
            row["stenosis_pressure_ratio"] = float("nan")
        ks = rec.probes_of(v.name)
        row.update(along_vessel_extremes(rec.probe_p[ks], rec.probe_q[ks], rec.probe_a[ks]))
        rows.append(row)
    return rows
