"""`network.json` and `vessels.csv` (docs/contracts.md), and `read_network_spec`, the one reader of a
vessel network file (network.json or a vessel table) into a NetworkSpec (io/vessel_table.py).

network.json::

    {"format": "cow_pipeline.network", "version": 1, "units": {...}, "source": "...",
     "nodes":   [{"id", "kind": "inlet"|"outlet"|"junction", "xyz_mm": [x, y, z] | null}, ...],
     "vessels": [{"name", "label", "from", "to", "length_mm", "r_proximal_mm", "r_distal_mm",
                  "taper_k_per_cm", "source", ...extra fields (r_mean_mm, r_median_mm,
                  r_inscribed_mean_mm, tortuosity, qc_flags, territory), optional
                  "centerline_mm": [[x, y, z], ...] (0.01 mm; not in vessels.csv)}, ...],
     "warnings": [...]}

Coordinates are LPS millimetres. taper_k_per_cm is k of r(x) = r_p exp(-k x) (thesis 2.11),
k = ln(r_p / r_d) / L with L in cm. vessels.csv has one row per vessel with the same fields.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..params import check_number
from .atomic import atomic_write_text
from .jsonfile import read_json
from .vessel_table import MM_COLUMNS, NetworkSpec, read_vessel_table

VESSEL_FIELDS = ("name", "label", "from", "to", "length_mm", "r_proximal_mm", "r_distal_mm", "taper_k_per_cm",
                 "source")
EXTRA_FIELDS = ("r_mean_mm", "r_median_mm", "r_inscribed_mean_mm", "tortuosity")
#: text columns: the geometry stage's radius QC codes (geometry/radius_qc.py), ';'-joined, empty = plausible
TEXT_FIELDS = ("qc_flags", "territory")  # territory: anatomy.TERRITORIES name of an SWC vessel, or empty
#: optional per-vessel centerline [[x, y, z], ...] (LPS mm, 0.01 mm) from the geometry stage; not in vessels.csv
CENTERLINE_FIELD = "centerline_mm"
NODE_KINDS = ("inlet", "outlet", "junction")


def network_dict(nodes, vessels, *, source: str = "", warnings=(), patient: str | None = None,
                 coordinates: str = "LPS mm", frame: dict | None = None) -> dict:
    """coordinates: the frame of xyz_mm and centerline_mm (an SWC tree keeps its file's); frame: the
    anatomical directions in it ({right, anterior, superior: unit vectors}), written when known."""
    out_v = []
    for v in vessels:
        d = {k: v.get(k) for k in VESSEL_FIELDS}
        for k in EXTRA_FIELDS + TEXT_FIELDS:
            if k in v:
                d[k] = v[k]
        for k in ("length_mm", "r_proximal_mm", "r_distal_mm", "taper_k_per_cm") + EXTRA_FIELDS:
            if d.get(k) is not None:
                d[k] = round(float(d[k]), 6)
        cl = v.get(CENTERLINE_FIELD)
        if cl is not None and len(cl):
            d[CENTERLINE_FIELD] = [[round(float(c), 2) for c in p] for p in cl]
        out_v.append(d)
    out_n = [{"id": n["id"], "kind": n["kind"],
              "xyz_mm": None if n.get("xyz_mm") is None else [round(float(c), 4) for c in n["xyz_mm"]]}
             for n in nodes]
    d = {"format": "cow_pipeline.network", "version": 1,
         "units": {"length": "mm", "radius": "mm", "taper_k": "1/cm", "coordinates": coordinates},
         "source": str(source), "nodes": out_n, "vessels": out_v, "warnings": list(warnings)}
    if patient:
        d["patient"] = patient
    if frame:
        d["frame"] = frame
    validate_network(d, source="network")
    return d


def lps_matrix(network: dict | None) -> np.ndarray:
    """The 3 x 3 matrix taking the network's coordinates to LPS mm: the identity for network.json's LPS,
    else from its `frame` ({right, anterior, superior} unit vectors in the file's frame, as the geometry
    stage writes for an SWC tree in its own frame): L = -right, P = -anterior, S = superior."""
    frame = (network or {}).get("frame")
    try:
        m = np.array([[-c for c in frame["right"]], [-c for c in frame["anterior"]], list(frame["superior"])], float)
    except (TypeError, KeyError, ValueError):
        return np.eye(3)
    return m if m.shape == (3, 3) and np.isfinite(m).all() else np.eye(3)


def vessels_csv_text(net: dict) -> str:
    buf = io.StringIO()
    fields = list(VESSEL_FIELDS) + [k for k in EXTRA_FIELDS + TEXT_FIELDS if any(k in v for v in net["vessels"])]
    w = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
    w.writeheader()
    for v in net["vessels"]:
        w.writerow({k: v.get(k, "") for k in fields})
    return buf.getvalue()


def write_network(net: dict, out_dir) -> tuple[Path, Path]:
    """Write network.json and vessels.csv (each to a temporary name, then renamed)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    pj, pc = out_dir / "network.json", out_dir / "vessels.csv"
    text_json = json.dumps(net, indent=1) + "\n"
    text_csv = vessels_csv_text(net)
    atomic_write_text(pc, text_csv)
    atomic_write_text(pj, text_json)
    return pj, pc


def validate_network(d: dict, *, source) -> None:
    if not isinstance(d, dict) or "nodes" not in d or "vessels" not in d:
        raise InputError("not a network: needs 'nodes' and 'vessels'", source=str(source))
    ids = set()
    for i, n in enumerate(d["nodes"]):
        for k in ("id", "kind"):
            if k not in n:
                raise InputError("missing", source=str(source), field=f"nodes[{i}].{k}")
        if n["kind"] not in NODE_KINDS:
            raise InputError(f"got {n['kind']!r}; accepted: {', '.join(NODE_KINDS)}", source=str(source),
                             field=f"nodes[{i}].kind")
        if n["id"] in ids:
            raise InputError(f"duplicate node id {n['id']!r}", source=str(source), field=f"nodes[{i}].id")
        ids.add(n["id"])
    names = set()
    for i, v in enumerate(d["vessels"]):
        _check_vessel(v, i, source, ids if ids else None)
        if v["name"] in names:
            raise InputError(f"duplicate vessel name {v['name']!r}", source=str(source), field=f"vessels[{i}].name")
        names.add(v["name"])


def _num(v, key, i, source, *, positive=True, required=True):
    x = v.get(key)
    if x is None or x == "":
        if required:
            raise InputError("missing", source=str(source), field=f"vessels[{i}].{key}")
        return None
    try:
        x = float(x)
    except (TypeError, ValueError):
        raise InputError(f"not a number: {x!r}", source=str(source), field=f"vessels[{i}].{key}") from None
    if not math.isfinite(x) or (positive and not x > 0):
        raise InputError(f"must be a positive number, got {x!r}", source=str(source), field=f"vessels[{i}].{key}")
    return x


def _check_vessel(v, i, source, node_ids):
    for k in ("name", "from", "to"):
        if not v.get(k):
            raise InputError("missing", source=str(source), field=f"vessels[{i}].{k}")
    if v["from"] == v["to"]:
        raise InputError(f"vessel {v['name']!r} starts and ends at node {v['from']!r}", source=str(source),
                         field=f"vessels[{i}].to")
    if node_ids is not None:
        for k in ("from", "to"):
            if v[k] not in node_ids:
                raise InputError(f"unknown node {v[k]!r}", source=str(source), field=f"vessels[{i}].{k}")
    cl = v.get(CENTERLINE_FIELD)
    if cl is not None and not (isinstance(cl, list) and all(
            isinstance(p, list) and len(p) == 3 and all(isinstance(c, (int, float)) and not isinstance(c, bool)
                                                        and math.isfinite(c) for c in p) for p in cl)):
        raise InputError("expected a list of [x, y, z] points (mm)", source=str(source),
                         field=f"vessels[{i}].{CENTERLINE_FIELD}")
    L = _num(v, "length_mm", i, source)
    rp = _num(v, "r_proximal_mm", i, source)
    rd = _num(v, "r_distal_mm", i, source, required=False)
    k = _num(v, "taper_k_per_cm", i, source, positive=False, required=False)
    if rd is not None and k is not None:
        k_expect = math.log(rp / rd) / (L / 10.0)
        if abs(k - k_expect) > 1e-3 * max(1.0, abs(k_expect)):
            raise InputError(f"taper_k_per_cm {k:g} disagrees with ln(r_p/r_d)/L = {k_expect:.6g} 1/cm",
                             source=str(source), field=f"vessels[{i}].taper_k_per_cm")


def read_network(path) -> dict:

    d = read_json(path)
    validate_network(d, source=path)
    check_ranges(d, source=path)
    return d


def check_ranges(d: dict, *, source) -> None:
    """Every vessel's length and radii within the physical ranges VESSEL_SPEC declares (in mm here), checked
    where a network file is read (the geometry stage writes only validated networks, `validate_network`)."""

    for i, v in enumerate(d["vessels"]):
        for key, p in MM_COLUMNS.items():
            if v.get(key) not in (None, ""):
                check_number(p, float(v[key]), source=str(source), field=f"vessels[{i}].{key}",
                             where=f"vessel {v.get('name')!r}: ")


#: the network file kinds read_network_spec takes, as patient.yaml names them
NETWORK_FILE_KINDS = ("network_json", "vessel_table")


def read_network_spec(path, *, kind: str | None = None) -> NetworkSpec:
    """A network.json (checked: validate_network, check_ranges; node positions kept) or a vessel table
    (CSV/TSV, io/vessel_table.read_vessel_table) -> NetworkSpec in mm; `.to_network()` gives the CGS
    Network. kind: "network_json" or "vessel_table"; None: from the suffix (.json is network.json)."""
    path = Path(path)
    if kind is None:
        kind = "network_json" if path.suffix.lower() == ".json" else "vessel_table"
    if kind not in NETWORK_FILE_KINDS:
        raise ValueError(f"kind {kind!r}; accepted: {', '.join(NETWORK_FILE_KINDS)}")
    if kind == "vessel_table":
        return read_vessel_table(path)
    return NetworkSpec.from_network_dict(read_network(path), source=str(path))
