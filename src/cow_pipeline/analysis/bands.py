"""The check of every classified vessel against the healthy population: `analysis/bands.csv`, one row per
scenario, vessel and quantity (the mean flow `q_mean_ml_s` and the peak speed `u_peak_cm_s` of
metrics.csv), with the band it is checked against (physiology/bands.py: the vessel's class, the
allowances of the network's variants), whether it is inside, and the likely cause where it is not.

Vessels the case marks as carrying no flow (metadata `demand.unperfused`: pieces cut off by a gap in the
segmentation) are listed but not checked (`checked` false, `inside` empty, the reason in `cause`).
"""

from __future__ import annotations

from typing import Mapping

import pandas as pd

from ..anatomy import canonical_label
from ..physics.boundary import PressureSource
from ..physiology import bands as ref

BANDS_COLUMNS = ("scenario", "vessel", "label", "class", "side", "quantity", "unit", "value", "compared",
                 "band_low", "band_high", "checked", "inside", "allowance", "cause", "source")


def territory_fields(network: Mapping | None) -> dict[str, str]:
    """vessel name -> its network.json `territory` field where that is non-empty (a whole-brain tree's)."""
    out = {}
    for v in (network or {}).get("vessels", ()):
        t = v.get("territory")
        if isinstance(t, str) and t.strip():
            out[v["name"]] = t.strip()
    return out


def _compared(vb: ref.VesselBand, quantity: str) -> str:
    if quantity == ref.SPEED:
        return "largest cross-sectional mean speed"
    return "magnitude of the mean (direction varies)" if vb.band.magnitude else "mean, in the vessel's direction"


def scenario_bands(rec, metrics: pd.DataFrame, territories: Mapping[str, str]) -> list[dict]:
    """The rows of one scenario: `metrics` is its metrics table indexed by vessel (analysis/scenario.py)."""
    case = rec.case
    source = str(rec.sim_dir / "case.json") if rec.sim_dir is not None else case.source
    skipped = ref.unperfused(case.metadata, source=source)
    classified = ref.classify(case.network.vessels, territories)
    checked = ref.vessel_bands(classified)
    inlets = {b.node for b in case.inlets}
    outlets = {b.node for b in case.boundaries} - inlets
    # what an inlet vessel's end is (a prescribed inflow, or a demand's pressure source and its nominal flow)
    kinds = {b.node: "source" if isinstance(b, PressureSource) else "flow" for b in case.inlets}
    nominal = {r["vessel"]: r["nominal_ml_s"] for r in (case.metadata.get("demand") or {}).get("inlets", ())}
    only = ref.only_paths(case.network, inlets, outlets, [c.name for c in classified])
    rows = []
    for c in classified:
        v = case.network.vessel(c.name)
        m = metrics.loc[c.name]
        facts = ref.VesselFacts(radius_cm=min(v.r_proximal_cm, v.r_distal_cm), q_mean_ml_s=float(m[ref.FLOW]),
                                fast=ref.is_fast(c.vessel_class, float(m[ref.SPEED])),
                                inlet=kinds.get(v.from_node) or kinds.get(v.to_node) or "",
                                only_path_to=only[c.name], nominal_ml_s=nominal.get(c.name))
        for q in ref.QUANTITY_UNITS:
            vb = checked.get((c.name, q))
            if vb is None:
                continue
            value = float(m[q])
            ok = c.name not in skipped
            rows.append({"scenario": rec.scenario, "vessel": c.name, "label": canonical_label(v.label),
                         "class": c.vessel_class, "side": c.side or "", "quantity": q, "unit": ref.QUANTITY_UNITS[q],
                         "value": value, "compared": _compared(vb, q), "band_low": vb.low, "band_high": vb.high,
                         "checked": ok, "inside": vb.contains(value) if ok else None, "allowance": vb.allowance,
                         "cause": (ref.likely_cause(q, value, vb, facts) if ok
                                   else f"not checked: {skipped[c.name]}"),
                         "source": vb.band.source})
    return rows


def bands_table(records, metrics: pd.DataFrame, network: Mapping | None = None) -> pd.DataFrame:
    """analysis/bands.csv of a patient's records (their metrics table: analysis/scenario.py's rows);
    `network`: the patient's network.json, for its vessels' `territory` fields."""
    territories = territory_fields(network)
    rows = []
    for rec in records:
        m = metrics[metrics["scenario"] == rec.scenario].set_index("vessel")
        rows += scenario_bands(rec, m, territories)
    table = pd.DataFrame(rows, columns=list(BANDS_COLUMNS))
    table["inside"] = table["inside"].astype(object)
    return table


def outside(bands: pd.DataFrame, scenario: str | None = None) -> pd.DataFrame:
    """The rows checked and outside their band (of one scenario, where given)."""
    sel = bands["checked"].astype(bool) & (bands["inside"].astype(str) == "False")
    if scenario is not None:
        sel &= bands["scenario"] == scenario
    return bands[sel]
