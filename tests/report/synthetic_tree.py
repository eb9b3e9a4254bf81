"""A synthetic whole-brain-like arterial network for the report tests: a circle of Willis (both ICAs and
the basilar as inlets, M1, A1, A2, P1, P2, both PComms, the AComm; TopCoW names and labels) with an
asymmetric binary tree of `depth` generations at the end of each M1, A2 and P2 (label and `territory` the
territory's name, as a whole-brain SWC tree carries them).

Everything is exact and known here: the radii follow Murray's law at every tree bifurcation
(r^3 = r1^3 + r2^3, the daughters in ratio 0.8), the lengths are 12 radii (at least 8 mm), and every vessel
has a centerline (`centerline_mm`, straight from node to node with a small bend) and its nodes' `xyz_mm`
(LPS mm: +x patient left, +y posterior, +z superior). With depth 4 the network has 15 + 6 x 30 = 195
vessels and 96 outlets, 16 in each territory.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
INFLOW = ROOT / "data" / "patients" / "kang2023_three_daughter" / "inflow_ica.csv"

# (name, label, from, to, radius mm): the circle, symmetric about x = 0
_NODES = {
    "r_ica_in": (-22.0, 5.0, -45.0), "r_ica_top": (-14.0, 0.0, 0.0), "r_m1_end": (-36.0, 2.0, 4.0),
    "r_acomm": (-3.0, -16.0, 6.0), "r_a2_end": (-5.0, -32.0, 26.0), "r_pcomm": (-11.0, 17.0, -1.0),
    "r_p2_end": (-24.0, 42.0, 6.0), "ba_in": (0.0, 22.0, -42.0), "ba_top": (0.0, 15.0, -3.0),
}
_NODES.update({k.replace("r_", "l_", 1): (-x, y, z) for k, (x, y, z) in list(_NODES.items()) if k.startswith("r_")})
_CIRCLE = [
    ("BA", "BA", "ba_in", "ba_top", 1.5),
    *[v for s in "RL" for v in (
        (f"{s}-ICA", f"{s}-ICA", f"{s.lower()}_ica_in", f"{s.lower()}_ica_top", 2.2),
        (f"{s}-MCA", f"{s}-MCA", f"{s.lower()}_ica_top", f"{s.lower()}_m1_end", 1.4),
        (f"{s}-A1", f"{s}-ACA", f"{s.lower()}_ica_top", f"{s.lower()}_acomm", 1.1),
        (f"{s}-A2", f"{s}-ACA", f"{s.lower()}_acomm", f"{s.lower()}_a2_end", 1.0),
        (f"{s}-PComm", f"{s}-PComm", f"{s.lower()}_ica_top", f"{s.lower()}_pcomm", 0.6),
        (f"{s}-P1", f"{s}-PCA", "ba_top", f"{s.lower()}_pcomm", 1.0),
        (f"{s}-P2", f"{s}-PCA", f"{s.lower()}_pcomm", f"{s.lower()}_p2_end", 1.0))],
    ("AComm", "AComm", "r_acomm", "l_acomm", 0.7),
]
# each territory's tree: its root node, the vessel feeding it, the direction it grows in
_TREES = {f"{s}-{t}": (f"{s.lower()}_{end}", feeder, direction)
          for s in "RL" for t, end, feeder, direction in (
              ("MCA", "m1_end", f"{s}-MCA", (-1.0 if s == "R" else 1.0, 0.1, 0.3)),
              ("ACA", "a2_end", f"{s}-A2", (0.0, -0.5, 1.0)),
              ("PCA", "p2_end", f"{s}-P2", (-0.3 if s == "R" else 0.3, 1.0, 0.3)))}
RATIO = 0.8  # smaller / larger daughter radius at every tree bifurcation
CIRCLE_NAMES = tuple(v[0] for v in _CIRCLE)


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _centerline(a, b, bend_mm: float, n: int = 7) -> list[list[float]]:
    """Points from a to b bowed sideways by bend_mm at the middle (a smooth, realistic-looking course)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    side = np.cross(d, (0.0, 0.0, 1.0))
    side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-9 else np.array([1.0, 0.0, 0.0])
    s = np.linspace(0.0, 1.0, n)
    pts = a + s[:, None] * d + (bend_mm * np.sin(np.pi * s))[:, None] * side
    return [[round(float(c), 4) for c in p] for p in pts]


def _length(pts) -> float:
    p = np.asarray(pts, float)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def murray_daughters(r: float) -> tuple[float, float]:
    """(larger, smaller) daughter radii with r^3 = r1^3 + r2^3 and r2 = RATIO r1."""
    r1 = r / (1.0 + RATIO**3) ** (1.0 / 3.0)
    return r1, RATIO * r1


def synthetic_network(depth: int = 4) -> dict:
    """network.json (docs/contracts.md) of the circle plus six territory trees `depth` generations deep."""
    nodes = {k: np.array(v) for k, v in _NODES.items()}
    vessels = []
    radius = {}
    for name, label, a, b, r in _CIRCLE:
        cl = _centerline(nodes[a], nodes[b], bend_mm=1.5)
        vessels.append({"name": name, "label": label, "from": a, "to": b, "length_mm": round(_length(cl), 4),
                        "r_proximal_mm": r, "r_distal_mm": r, "source": "synthetic circle",
                        "centerline_mm": cl})
        radius[name] = r
    rng = np.random.default_rng(13)
    for terr, (root, feeder, direction) in _TREES.items():
        counter = [0]

        def grow(node, r_parent, d, gen):
            if gen > depth:
                return
            # two daughters, turned +-35 degrees about an axis across the parent's direction
            axis = _unit(np.cross(d, (0.0, 0.0, 1.0) if gen % 2 else (1.0, 0.0, 0.0)))
            for r, sign in zip(murray_daughters(r_parent), (1.0, -1.0)):
                ang = sign * np.deg2rad(35.0)
                dd = _unit(d * np.cos(ang) + np.cross(axis, d) * np.sin(ang))
                counter[0] += 1
                child = f"{terr}_n{counter[0]}"
                length = max(8.0, 12.0 * r)
                nodes[child] = nodes[node] + length * dd
                cl = _centerline(nodes[node], nodes[child], bend_mm=float(rng.uniform(-0.1, 0.1)) * length)
                vessels.append({"name": f"{terr}-g{gen}-{counter[0]}", "label": terr, "territory": terr,
                                "from": node, "to": child, "length_mm": round(_length(cl), 4),
                                "r_proximal_mm": round(r, 6), "r_distal_mm": round(r, 6),
                                "source": "synthetic tree", "centerline_mm": cl})
                grow(child, r, dd, gen + 1)

        grow(root, radius[feeder], _unit(direction), 1)
    degree = {}
    for v in vessels:
        for k in (v["from"], v["to"]):
            degree[k] = degree.get(k, 0) + 1
    inlets = {"r_ica_in", "l_ica_in", "ba_in"}
    node_rows = [{"id": k, "kind": "inlet" if k in inlets else "outlet" if degree[k] == 1 else "junction",
                  "xyz_mm": [round(float(c), 4) for c in p]} for k, p in nodes.items()]
    return {"format": "cow_pipeline.network", "version": 1,
            "units": {"length": "mm", "radius": "mm", "taper_k": "1/cm", "coordinates": "LPS mm"},
            "source": "tests/report/synthetic_tree.py", "nodes": node_rows, "vessels": vessels, "warnings": []}


PATIENT_YAML = """\
patient: {patient}
description: synthetic circle of Willis with six binary territory trees ({n} vessels), for the report tests
network_json: network.json
blood: {{density_g_cm3: 1.06, viscosity_g_cm_s: 0.0488}}
wall: {{law: olufsen, stiffness: olufsen_fit}}
friction: {{profile: boundary_layer}}
inlets:
  - {{vessel: R-ICA, waveform_csv: inflow_ica.csv, period_s: 1.1, mean_ml_s: 4.3}}
  - {{vessel: L-ICA, waveform_csv: inflow_ica.csv, period_s: 1.1, mean_ml_s: 4.3}}
  - {{vessel: BA, waveform_csv: inflow_ica.csv, period_s: 1.1, mean_ml_s: 3.3}}
outlets_auto: {{kind: windkessel3, mean_pressure_mmHg: 85, p_out_mmHg: 10, flow_split_exponent: 3, time_constant_s: 1.0}}
solver: {{dz_cm: 0.5, max_cycles: {max_cycles}, min_cycles: 2, fit_short_vessels: {fit}}}
scenarios:
  - {{name: baseline}}
  - {{name: r_mca_stenosis_75, stenoses: [{{vessel: R-MCA, at: inlet, area_reduction: 0.75, length_fraction: 0.25}}]}}
"""


def write_patient(folder: Path, *, depth: int = 4, max_cycles: int = 3, patient: str = "synthetic_tree",
                  fit_short_vessels: bool = False) -> Path:
    """A patient folder (patient.yaml, network.json, inflow_ica.csv) for the synthetic network. Short vessels
    are kept whole by default (solver.fit_short_vessels: false), so that the case has every vessel built
    here; with fit_short_vessels the solver merges some into their junctions, as on a real tree."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    net = synthetic_network(depth)
    (folder / "network.json").write_text(json.dumps(net, indent=1))
    shutil.copy(INFLOW, folder / "inflow_ica.csv")
    (folder / "patient.yaml").write_text(PATIENT_YAML.format(patient=patient, n=len(net["vessels"]),
                                                             max_cycles=max_cycles,
                                                             fit="true" if fit_short_vessels else "false"))
    return folder / "patient.yaml"


if __name__ == "__main__":  # python tests/report/synthetic_tree.py FOLDER
    import sys

    print(write_patient(Path(sys.argv[1])))
