"""The patient report's account of what the boundary conditions were built on: the circle of Willis's variant
(geometry/variant.json, or the case network's labels where the geometry stage did not run) and, for a patient
with `demand:` (boundaries/demand.py), the record its cases carry (`metadata.demand`): each territory's
demand and status, the pressure sources, the outlets held at their lower limit with the vessel that limits
them, the pieces that carry no flow, and the vessels too narrow for their flow. Formatting only: the numbers
are the cases stage's."""

from __future__ import annotations

import pandas as pd

from ..anatomy.variant import variant_of_network
from ..errors import InputError
from ..io.variant_json import read_variant
from ..layout import ResultsLayout
from .html import table_html

#: narrow vessels listed one by one (the rest are counted; every one is in the case file)
MAX_NARROW_ROWS = 12


def variant_context(patient_results, case) -> dict:
    """{'strings', 'description', 'source'}: the variant as TopCoW names it and in plain words; from
    geometry/variant.json where the geometry stage wrote it, else from the case network's labels."""
    path = ResultsLayout(patient_results).geometry_variant
    where = "geometry/variant.json"
    try:
        v = read_variant(path) if path.is_file() else None
    except InputError as e:
        return {"strings": "", "description": f"variant.json refused: {e}", "source": where}
    if v is None:
        v, where = variant_of_network(case.network.vessels), "the network's labels"
    strings = " ".join(s for s in (v.anterior_variant, v.posterior_variant) if s)
    return {"strings": strings, "description": v.description, "source": where}


def _fmt(x, digits=3):
    return "–" if x is None else f"{x:.{digits}g}"


def demand_context(case) -> dict | None:
    """The demand record of the control case as the report shows it: a summary line, the findings at a
    glance and the tables; None for a patient without `demand:`."""
    d = case.metadata.get("demand")
    if not d:
        return None
    terr = pd.DataFrame([{"territory": t["territory"], "share of the total": t["share"], "outlets": t["outlets"],
                          "demand [ml/s]": t["demand_ml_s"], "mean model [ml/s]": t["expected_ml_s"],
                          "status": t["status"]} for t in d["territories"]])
    sources = pd.DataFrame([{"inlet": s["vessel"], "label": s["label"], "mean r [mm]": s["r_mm"],
                             "nominal [ml/s]": s["nominal_ml_s"], "mean model [ml/s]": s["expected_ml_s"],
                             "R source [dyn s/cm^5]": s["R_source_dyn_s_cm5"]} for s in d["inlets"]])
    limited = pd.DataFrame([{"outlet vessel": r["vessel"], "territory": r["territory"],
                             "demand [ml/s]": r["demand_ml_s"], "draws [ml/s]": r["expected_ml_s"],
                             "p at demand [mmHg]": r["p_at_demand_mmHg"], "limiting vessel": r.get("limiting_vessel"),
                             "its r [mm]": r.get("r_mm"), "r needed [mm]": _fmt(r.get("r_needed_mm"))}
                            for r in d["limited"]])
    narrow = pd.DataFrame([{"vessel": r["vessel"], "r [mm]": r["r_mm"], "q [ml/s]": r["q_ml_s"],
                            "Poiseuille drop [mmHg]": r["poiseuille_drop_mmHg"],
                            "model's drop [mmHg]": r["model_drop_mmHg"], "r for 10 mmHg [mm]": r["r_needed_mm"]}
                           for r in d["narrow"][:MAX_NARROW_ROWS]])
    demand = sum(t["demand_ml_s"] for t in d["territories"])
    return {"total": d["total_ml_s"], "age": d["age_years"], "demand": demand,
            "mean_pressure": d["mean_pressure_mmHg"], "source_drop": d["source_drop_mmHg"],
            "min_pressure": d["min_pressure_mmHg"], "findings": demand_findings(d),
            "territories": table_html(terr, digits=4, left=("territory", "status")),
            "sources": table_html(sources, digits=4, left=("inlet", "label")),
            "limited": table_html(limited, digits=3, left=("outlet vessel", "territory", "limiting vessel"))
            if len(limited) else None,
            "narrow": table_html(narrow, digits=3, left=("vessel",)) if len(narrow) else None,
            "n_narrow": len(d["narrow"]), "unperfused": d["unperfused"]}


def demand_findings(d: dict) -> list[str]:
    """One line per thing a reader must know at a glance: missing and unreached territories, outlets held
    at their lower limit, pieces without flow, vessels too narrow for their flow."""
    out = []
    if d["missing"]:
        out.append(f"territories outside the image, drawing nothing: {', '.join(d['missing'])}")
    if d["not_reached"]:
        out.append(f"territories whose outlets no inflow trunk reaches (a piece the segmentation cut off): "
                   f"{', '.join(d['not_reached'])}")
    for r in d["limited"][:6]:
        need = (f", {r['r_needed_mm']:.2f} mm would let it" if r.get("r_needed_mm") else
                ", no radius of that vessel alone would let it")
        out.append(f"{r['vessel']} ({r['territory']}) draws {r['expected_ml_s']:.3g} of its {r['demand_ml_s']:.3g} ml/s: "
                   f"at its demand its pressure would be {r['p_at_demand_mmHg']:.0f} mmHg, below the "
                   f"{d['min_pressure_mmHg']:g} mmHg lower limit; {r.get('limiting_vessel')} (r {r.get('r_mm', 0):.2f} mm) "
                   f"loses {r.get('drop_mmHg', 0):.0f} mmHg on the way{need}")
    if len(d["limited"]) > 6:
        out.append(f"... and {len(d['limited']) - 6} more outlets at their lower limit (table below)")
    for u in d["unperfused"]:
        out.append(f"no flow in {', '.join(u['vessels'][:6])}{' ...' if len(u['vessels']) > 6 else ''}: {u['reason']}")
    if d["narrow"]:
        worst = d["narrow"][0]
        out.append(f"{len(d['narrow'])} vessel(s) would need a Poiseuille drop above 10 mmHg for their flow, e.g. "
                   f"{worst['vessel']} (r {worst['r_mm']:.2f} mm, {worst['q_ml_s']:.2g} ml/s: "
                   f"{worst['poiseuille_drop_mmHg']:.0f} mmHg; the model's friction loses "
                   f"{worst['model_drop_mmHg']:.0f} mmHg; r {worst['r_needed_mm']:.2f} mm would need 10)")
    return out
