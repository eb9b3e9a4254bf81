"""Vessel tables (CSV), the `vessels.csv` contract of docs/contracts.md: one row per vessel.

Columns: name, label, from, to, length_mm, r_proximal_mm, r_distal_mm; optional taper_k_per_cm
(checked against the radii), source, and the geometry stage's descriptive columns (tortuosity,
r_mean_mm, r_median_mm, r_inscribed_mean_mm, qc_flags), which are accepted and not used. Units are
mm here and converted to cm on reading.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from ..errors import InputError
from ..network import VESSEL_SPEC
from ..params import check_number
from ..units import MM_CM

# the mm columns are checked against VESSEL_SPEC's declarations (range and reason), converted to mm
_CM = {p.name: p for p in VESSEL_SPEC}
MM_COLUMNS = {"length_mm": _CM["length_cm"].in_unit("length_mm", "mm", 1.0 / MM_CM),
              "r_proximal_mm": _CM["r_proximal_cm"].in_unit("r_proximal_mm", "mm", 1.0 / MM_CM),
              "r_distal_mm": _CM["r_distal_cm"].in_unit("r_distal_mm", "mm", 1.0 / MM_CM)}

REQUIRED = ("name", "from", "to", "length_mm", "r_proximal_mm")
OPTIONAL = ("label", "r_distal_mm", "taper_k_per_cm", "source", "tortuosity", "r_mean_mm", "r_median_mm",
            "r_inscribed_mean_mm", "qc_flags")


def read_vessel_table(path) -> list[dict]:
    """Rows as dicts in CGS: name, label, from, to, length_cm, r_proximal_cm, r_distal_cm."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InputError("file not found", source=str(path)) from None
    except UnicodeDecodeError:
        raise InputError("not a text CSV file", source=str(path)) from None
    if not text.strip():
        raise InputError("the vessel table is empty", source=str(path))
    dialect = "excel-tab" if "\t" in text.splitlines()[0] else "excel"
    rows = list(csv.DictReader(text.splitlines(), dialect=dialect))
    if not rows:
        raise InputError(f"no vessel rows; expected a CSV header with {', '.join(REQUIRED)}", source=str(path))
    cols = set(rows[0].keys())
    missing = [c for c in REQUIRED if c not in cols]
    if missing:
        raise InputError(f"missing column '{missing[0]}'; required: {', '.join(REQUIRED)}", source=str(path),
                         field=missing[0])
    unknown = [c for c in cols if c not in REQUIRED + OPTIONAL]
    if unknown:
        raise InputError(f"unknown column '{unknown[0]}'; accepted: {', '.join(REQUIRED + OPTIONAL)}",
                         source=str(path), field=unknown[0])
    out = []
    for i, r in enumerate(rows, start=2):
        def num(key, default=None):
            v = (r.get(key) or "").strip()
            if v == "":
                if default is not None:
                    return default
                raise InputError(f"row {i}: empty value", source=str(path), field=key)
            try:
                x = float(v)
            except ValueError:
                raise InputError(f"row {i}: expected a number, got {v!r}", source=str(path), field=key) from None
            return check_number(MM_COLUMNS[key], x, source=str(path), field=key,
                                where=f"row {i} (vessel '{r['name']}'): ")

        L = num("length_mm")
        rp = num("r_proximal_mm")
        rd = num("r_distal_mm", default=rp)
        k = (r.get("taper_k_per_cm") or "").strip()
        if k:
            k_expected = math.log(rp / rd) / (L * MM_CM)
            try:
                k_given = float(k)
            except ValueError:
                raise InputError(f"row {i}: expected a number, got {k!r}", source=str(path),
                                 field="taper_k_per_cm") from None
            if not abs(k_given - k_expected) <= 1e-3 * max(1.0, abs(k_expected)):  # NaN disagrees too
                raise InputError(f"row {i} (vessel '{r['name']}'): taper_k_per_cm {k} disagrees with "
                                 f"ln(r_proximal/r_distal)/L = {k_expected:.5g}", source=str(path),
                                 field="taper_k_per_cm")
        for key in ("name", "from", "to"):
            if not (r.get(key) or "").strip():
                raise InputError(f"row {i}: empty value", source=str(path), field=key)
        if r["from"].strip() == r["to"].strip():
            raise InputError(f"row {i} (vessel '{r['name']}'): starts and ends at node '{r['from']}'",
                             source=str(path), field="to")
        out.append({"name": r["name"].strip(), "label": (r.get("label") or "").strip(),
                    "from": r["from"].strip(), "to": r["to"].strip(), "length_cm": L * MM_CM,
                    "r_proximal_cm": rp * MM_CM, "r_distal_cm": rd * MM_CM,
                    "source": (r.get("source") or "").strip() or "table"})
    return out


def rows_from_network(net: dict) -> list[dict]:
    """Vessel rows (CGS) from a network dict (network.json, docs/contracts.md), for building cases."""
    return [{"name": v["name"], "label": v.get("label", ""), "from": str(v["from"]), "to": str(v["to"]),
             "length_cm": float(v["length_mm"]) * MM_CM, "r_proximal_cm": float(v["r_proximal_mm"]) * MM_CM,
             "r_distal_cm": float(v.get("r_distal_mm") or v["r_proximal_mm"]) * MM_CM,
             "source": v.get("source", "")} for v in net["vessels"]]
