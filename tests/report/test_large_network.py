"""Reports that scale (issue 13): the report of a 196-vessel network (tests/report/synthetic_tree.py: a circle
of Willis with six binary territory trees, coordinates and territories known exactly) run through
`cases`, `simulate-batch`, `analyse` and `report` as a user would. The report stays small, its per-vessel
figures have a bounded height, the named circle vessels and the largest are drawn one by one and the rest
summarised by territory, and the territory table's shares add up to the outlets' share of the inflow."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from cow_pipeline import anatomy
from cow_pipeline.cases import build_cases
from cow_pipeline.cli import main
from cow_pipeline.report.selection import (MAX_SHOWN, lps_matrix, merged_polylines, node_points, select_vessels,
                                           vessel_polylines)

from .synthetic_tree import CIRCLE_NAMES, murray_daughters, synthetic_network, write_patient

ROOT = Path(__file__).resolve().parents[2]
DEPTH = 4
N_VESSELS = 15 + 1 + 6 * (2 ** (DEPTH + 1) - 2)  # the circle (with the AComm) and six trees of 30
TIMES = {}


@pytest.fixture(scope="module")
def large(tmp_path_factory) -> Path:
    """results/synthetic_tree/ with sim/, analysis/, report.html and figures/."""
    root = tmp_path_factory.mktemp("large")
    pdir = root / "patients" / "synthetic_tree"
    yaml_path = write_patient(pdir, depth=DEPTH)
    res = root / "results" / "synthetic_tree"
    assert main(["cases", str(yaml_path), "--out", str(res / "cases")]) == 0
    cases = sorted((res / "cases").glob("*.json"))
    assert main(["simulate-batch", *map(str, cases), "--out-root", str(res / "sim")]) == 0
    sims = [str(res / "sim" / c.stem) for c in cases]
    assert main(["analyse", *sims, "--out", str(res / "analysis")]) == 0
    t0 = time.perf_counter()
    assert main(["report", str(res), "--out", str(res / "report.html"), "--patient-dir", str(pdir)]) == 0
    TIMES["report_s"] = time.perf_counter() - t0
    return res


def manifest(res: Path) -> dict:
    return json.loads((res / "figures" / "figures.json").read_text())


def figure(res: Path, key: str) -> dict:
    return next(f for f in manifest(res)["figures"] if f["key"] == key)


def test_report_of_196_vessels_is_under_5_mb(large):
    html = (large / "report.html").read_text()
    size = (large / "report.html").stat().st_size
    print(f"report of {N_VESSELS} vessels: {size / 1e6:.2f} MB, built in {TIMES['report_s']:.1f} s")
    assert size < 5e6
    # still self-contained: every image inline
    srcs = re.findall(r'src="([^"]*)"', html)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    # no HTML table with a row per vessel: every table is bounded by the drawn vessels (x 2 scenarios)
    for table in re.findall(r"<table>.*?</table>", html, flags=re.S):
        assert table.count("<tr>") <= 2 * MAX_SHOWN + 1


def test_pressure_flow_figure_height_does_not_grow_with_the_network(large, tmp_path):
    """The figure draws one row per vessel shown, and the selection is capped: synthetic trees of 46, 196 and
    396 vessels all show MAX_SHOWN, so the figure's pixel height is the same for all three."""
    rows = figure(large, "positions")["vessels"]
    assert len(rows) == MAX_SHOWN
    shown = []
    for depth in (3, 4, 5):
        case = build_cases(write_patient(tmp_path / f"d{depth}", depth=depth))[0]
        assert len(case.network.vessels) == 16 + 6 * (2 ** (depth + 1) - 2)
        shown.append(len(select_vessels(case).shown))
    assert shown == [MAX_SHOWN] * 3
    height = Image.open(large / "figures" / "positions.png").size[1]
    # _row_axes: 1.9 inch a row plus 1.2 inch of margins, at 90 dpi
    assert height == round((MAX_SHOWN * 1.9 + 1.2) * 90)
    assert Image.open(large / "figures" / "overlays.png").size[1] < 1.05 * height


def test_named_vessels_drawn_one_by_one_the_rest_summarised(large):
    m = manifest(large)
    shown = set(figure(large, "positions")["vessels"])
    # every circle-of-Willis vessel of the network, by its TopCoW name
    assert set(CIRCLE_NAMES) <= shown
    # the largest vessels beyond the circle: each MCA's larger first branch (Murray: 1.4 mm / (1 + 0.8^3)^(1/3))
    r1, _ = murray_daughters(1.4)
    net = synthetic_network(DEPTH)
    big = [v["name"] for v in net["vessels"] if v["name"] not in CIRCLE_NAMES and abs(v["r_proximal_mm"] - r1) < 1e-6]
    assert sorted(big) == ["L-MCA-g1-1", "R-MCA-g1-1"] and set(big) <= shown
    # wave intensity and the metric figure: the named vessels only (the circle and each territory's first branch)
    wia = figure(large, "wia")["vessels"]
    assert set(CIRCLE_NAMES) <= set(wia) and len(wia) == len(CIRCLE_NAMES) + 4
    assert all(v in CIRCLE_NAMES or "-g1-" in v for v in wia)
    assert figure(large, "sweep")["vessels"] == wia
    # the rest summarised: every vessel is in the map and in exactly one territory row
    assert len(m["vessels_summarised"]) == N_VESSELS - MAX_SHOWN
    assert len(figure(large, "network")["vessels"]) == N_VESSELS and m["network_drawn_from"] == "centerlines"
    t = pd.read_csv(large / "analysis" / "territories.csv")
    base = t[t["scenario"] == "baseline"].set_index("territory")
    # by construction: 30 tree vessels per territory, plus M1 (MCA), A1 + A2 (ACA), P1 + P2 (PCA); the
    # ICAs, the basilar, the PComms and the AComm feed several territories
    assert base["n_vessels"].to_dict() == {"R-ACA": 32, "L-ACA": 32, "R-MCA": 31, "L-MCA": 31, "R-PCA": 32,
                                           "L-PCA": 32, "other": 6}
    assert (base.loc[list(anatomy.TERRITORIES), "n_outlets"] == 2 ** DEPTH).all()


def test_territory_shares_add_up_to_the_outlets_share_of_the_inflow(large):
    """Mass balance: per scenario, the territories' outflows are the outlets' mean outflows of summary.json
    (each tree outlet's node is named after its territory by the generator), their shares add up to the
    outflow over the inflow, and that is 1 within the solver's mass-balance error."""
    t = pd.read_csv(large / "analysis" / "territories.csv")
    for sc, g in t.groupby("scenario"):
        summary = json.loads((large / "sim" / sc / "summary.json").read_text())
        b = summary["boundaries"]
        inflow = -sum(v["q_mean_out_ml_s"] for v in b.values() if v["q_mean_out_ml_s"] < 0)
        g = g.set_index("territory")
        for terr in anatomy.TERRITORIES:
            q = sum(v["q_mean_out_ml_s"] for node, v in b.items() if node.startswith(f"{terr}_n"))
            assert g.loc[terr, "q_mean_ml_s"] == pytest.approx(q, rel=1e-5)
            assert g.loc[terr, "share"] == pytest.approx(q / inflow, rel=1e-5)
            assert g.loc[terr, "zarrinkoob_share"] == {"MCA": 0.21, "ACA": 0.12, "PCA": 0.08}[terr[2:]]
        outflow = sum(v["q_mean_out_ml_s"] for v in b.values() if v["q_mean_out_ml_s"] >= 0)
        assert g["share"].sum() == pytest.approx(outflow / inflow, abs=1e-5)
        assert abs(g["share"].sum() - 1.0) <= summary["mass_balance_error"] + 1e-5


def test_only_the_circles_vessels_are_checked_against_the_bands(large):
    """The trees' branches (label their territory's, names numbered within it) have no class; the circle's
    vessels, named as the geometry stage names them, have theirs (bands.csv, written by analyse without the
    patient's network.json)."""
    b = pd.read_csv(large / "analysis" / "bands.csv")
    classes = b.drop_duplicates("vessel").set_index("vessel")["class"].to_dict()
    assert set(classes) == set(CIRCLE_NAMES)
    assert classes["R-A2"] == "A2" and classes["AComm"] == "AComm" and classes["L-PComm"] == "PComm"


def test_report_links_the_per_vessel_tables(large):
    html = (large / "report.html").read_text()
    hrefs = set(re.findall(r'href="([^"#]+)"', html))
    for rel in ("analysis/metrics.csv", "analysis/territories.csv", "analysis/bands.csv", "analysis/baseline/wia.csv",
                "sim/baseline/waveforms.csv"):
        assert rel in hrefs and (large / rel).is_file()
    # the metrics table lists the drawn vessels; the linked file has every vessel
    metrics = pd.read_csv(large / "analysis" / "metrics.csv")
    assert metrics["vessel"].nunique() == N_VESSELS
    assert "R-MCA-g4-" not in html.split('id="metrics"')[1].split("</section>")[0]


def test_network_map_falls_back_to_node_coordinates_then_to_the_schematic(large):
    from cow_pipeline.result import SimulationResult

    case = SimulationResult.read(large / "sim" / "baseline").case
    net = synthetic_network(DEPTH)
    lines, source = vessel_polylines(case, net)
    assert source == "centerlines"
    v0 = net["vessels"][0]
    np.testing.assert_array_equal(lines[v0["name"]], np.asarray(v0["centerline_mm"]))
    for v in net["vessels"]:
        del v["centerline_mm"]
    lines, source = vessel_polylines(case, net)
    xyz = {n["id"]: n["xyz_mm"] for n in net["nodes"]}
    assert source == "nodes"
    np.testing.assert_array_equal(lines[v0["name"]], np.asarray([xyz[v0["from"]], xyz[v0["to"]]]))
    net["nodes"][0]["xyz_mm"] = None
    assert vessel_polylines(case, net) == (None, "none")
    assert vessel_polylines(case, None) == (None, "none")


def test_vessels_merged_by_the_solver_are_still_drawn(tmp_path):
    """With solver.fit_short_vessels the case loses the short internal vessels it merged into junctions; the
    map draws the case's vessels from their centerlines and the merged ones from network.json, so every vessel
    of the network appears once."""
    case = build_cases(write_patient(tmp_path / "fit", depth=DEPTH, fit_short_vessels=True))[0]
    net = synthetic_network(DEPTH)
    merged_names = {m["name"] for m in case.metadata["short_vessels"] if m["action"] == "merged"}
    assert merged_names and len(case.network.vessels) == N_VESSELS - len(merged_names)
    lines, source = vessel_polylines(case, net)
    merged = merged_polylines(case, net)
    assert source == "centerlines" and set(merged) == merged_names
    assert sorted([*lines, *merged]) == sorted(v["name"] for v in net["vessels"])
    by_name = {v["name"]: v for v in net["vessels"]}
    for name, pts in merged.items():
        np.testing.assert_array_equal(pts, np.asarray(by_name[name]["centerline_mm"]))
    sel = select_vessels(case)
    assert len(sel.shown) == MAX_SHOWN and not set(sel.shown) & merged_names


def test_a_network_in_its_own_frame_is_drawn_in_lps():
    """An SWC tree keeps its file's frame and network.json names the anatomical directions in it (`frame`);
    BraVa's: +x right, +y superior, +z posterior (anterior = -z). A point at (10, 20, 30)
    in that frame is 10 mm to the right (L = -10), 30 mm posterior (P = +30) and 20 mm superior (S = +20)."""
    net = {"frame": {"right": [1.0, 0.0, 0.0], "anterior": [0.0, 0.0, -1.0], "superior": [0.0, 1.0, 0.0]},
           "nodes": [{"id": "a", "kind": "inlet", "xyz_mm": [10.0, 20.0, 30.0]}]}
    np.testing.assert_array_equal(lps_matrix(net) @ np.array([10.0, 20.0, 30.0]), [-10.0, 30.0, 20.0])
    np.testing.assert_array_equal(node_points(net)["a"], [-10.0, 30.0, 20.0])
    np.testing.assert_array_equal(lps_matrix({"nodes": []}), np.eye(3))  # network.json's own LPS


def test_a_small_network_keeps_every_vessel():
    """The thesis's three-daughter patient (4 vessels) and every network up to MAX_SHOWN is drawn whole."""
    case = build_cases(ROOT / "data" / "patients" / "kang2023_three_daughter" / "patient.yaml")[0]
    sel = select_vessels(case)
    assert sel.shown == ("ICA", "MCA", "ACA", "PComm") and sel.is_whole


def test_a_whole_network_with_node_coordinates_gets_the_map_and_the_schematic(patient_copy, tmp_path):
    """The thesis's two-daughter patient with a geometry/network.json that places its nodes (no centerlines):
    every vessel drawn, from the straight lines between its nodes, named, and the schematic kept."""
    xyz = {"ica_inlet": [-20.0, 5.0, -45.0], "ica_bifurcation": [-14.0, 0.0, 0.0],
           "mca_outlet": [-55.0, 2.0, 6.0], "aca_outlet": [-4.0, -30.0, 20.0]}
    rows = pd.read_csv(ROOT / "data" / "patients" / "kang2023_two_daughter" / "vessels.csv")
    net = {"format": "cow_pipeline.network", "version": 1,
           "nodes": [{"id": k, "kind": "inlet" if k == "ica_inlet" else "junction" if k == "ica_bifurcation"
                      else "outlet", "xyz_mm": p} for k, p in xyz.items()],
           "vessels": rows[["name", "label", "from", "to", "length_mm", "r_proximal_mm", "r_distal_mm"]]
           .to_dict("records"), "warnings": []}
    (patient_copy / "geometry").mkdir()
    (patient_copy / "geometry" / "network.json").write_text(json.dumps(net))
    out = tmp_path / "report.html"
    assert main(["report", str(patient_copy), "--out", str(out)]) == 0
    m = json.loads((tmp_path / "figures" / "figures.json").read_text())
    assert m["network_drawn_from"] == "nodes" and m["vessels_summarised"] == []
    keys = [f["key"] for f in m["figures"]]
    assert "network" in keys and "schematic" in keys
    assert sorted(next(f for f in m["figures"] if f["key"] == "network")["vessels"]) == ["ACA", "ICA", "MCA"]
    assert next(f for f in m["figures"] if f["key"] == "positions")["vessels"] == ["ICA", "MCA", "ACA"]
    # the report is written elsewhere: its links are relative to where it is, and resolve
    href = next(h for h in re.findall(r'href="([^"#]+)"', out.read_text()) if h.endswith("network.json"))
    assert (out.parent / href).resolve() == (patient_copy / "geometry" / "network.json").resolve()
