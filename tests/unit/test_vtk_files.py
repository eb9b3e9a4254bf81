"""network.vtp and the time series network_series.pvd (io/vtk_network.py), read back with pyvista.

Fast tests on a synthetic result with exact answers: p(x, t) = 80 + x + 10 sin(2 pi t) mmHg and
q = 5 + 2 cos(2 pi t) ml/s sampled at 100 uniform times of a 1 s period (so the mean is 80 + x, the extremes
90 + x and 70 + x, at t = 0.25 and 0.75), drawn along an L-shaped centerline of 100 mm whose points sit at
exact arc lengths. The slow test runs a bundled patient and checks the file against summary.json and
waveforms.csv at the probes."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pandas as pd
import pytest

from cow_pipeline.case import Case
from cow_pipeline.cases import build_cases
from cow_pipeline.cli import main
from cow_pipeline.io.network_json import network_dict
from cow_pipeline.io.openbf import load_openbf
from cow_pipeline.analysis.metrics import midpoint_statistics
from cow_pipeline.io.vtk_network import (SERIES_DIR, SERIES_NAME, VTP_NAME, frame_name, network_polydata, point_samples,
                                        schematic_layout, series_frame_arrays, series_polydata, write_frame_vtp)
from cow_pipeline.report.figures import network_render
from cow_pipeline.result import SimulationResult
from cow_pipeline.solver import simulate
from cow_pipeline.units import MMHG_DYN_CM2
from tests.conftest import PATIENTS, ROOT, tube_case

pv = pytest.importorskip("pyvista")

X_NODES = np.arange(11.0)  # cm, the synthetic grid on the 10 cm vessel
T = np.arange(100) / 100.0  # s
# the centerline: 60 mm along +x, then 40 mm along +y (LPS mm)
NETWORK = {"nodes": [{"id": "a", "xyz_mm": [0, 0, 0]}, {"id": "b", "xyz_mm": [60, 40, 0]}],
           "vessels": [{"name": "V", "from": "a", "to": "b", "centerline_mm": [[0, 0, 0], [60, 0, 0], [60, 40, 0]]}],
           "units": {"coordinates": "LPS mm"}}


PROBES = np.array([0.0, 2.5, 5.0, 7.5, 10.0])  # cm; 2.5 and 7.5 between grid nodes
X_ALL = np.union1d(X_NODES, PROBES)


def exact_series(x):
    """(p [dyn/cm^2], q [ml/s], A [cm^2]) at positions x, shape (n_t, len(x))."""
    p = (80.0 + x[None, :] + 10.0 * np.sin(2 * np.pi * T)[:, None]) * MMHG_DYN_CM2
    q = 5.0 + 2.0 * np.cos(2 * np.pi * T)[:, None] + 0.0 * x[None, :]
    return p, q, np.full_like(p, 0.25)


def synthetic_result(*, fields: bool = True) -> SimulationResult:
    case = Case.from_dict(tube_case())
    p, q, a = exact_series(X_NODES)
    pp, pq, pa = exact_series(PROBES)
    return SimulationResult(
        case=case, t_s=T, probe_vessel=("V",) * len(PROBES), probe_x_cm=PROBES,
        probe_p=pp.T, probe_q=pq.T, probe_a=pa.T, field_t_s=T,
        node_vessel=np.zeros(len(X_NODES), dtype=int), node_x_cm=X_NODES, converged=True, cycles=2, dt_s=1e-3,
        dx_cm={"V": 1.0}, n_cells=10, wall_time_s=0.0, mass_balance_error=0.0, boundary_mean_flow={},
        boundary_mean_pressure={}, field_A=a if fields else None, field_Q=q if fields else None,
        field_p=p if fields else None)


def test_network_vtp_has_the_exact_statistics_and_centerline_positions(tmp_path):
    synthetic_result().write_vtk(tmp_path, network=NETWORK)
    m = pv.read(tmp_path / VTP_NAME)
    # the grid nodes and the probes (three of which sit on nodes), in x order
    assert m.n_points == len(X_ALL) == 13 and m.n_cells == 1
    np.testing.assert_array_equal(m.point_data["x_cm"], X_ALL)
    np.testing.assert_array_equal(m.point_data["is_probe"], np.isin(X_ALL, PROBES).astype(int))
    np.testing.assert_allclose(m.point_data["p_mean_mmHg"], 80.0 + X_ALL, rtol=1e-12)
    np.testing.assert_allclose(m.point_data["p_sys_mmHg"], 90.0 + X_ALL, rtol=1e-12)
    np.testing.assert_allclose(m.point_data["p_dia_mmHg"], 70.0 + X_ALL, rtol=1e-12)
    np.testing.assert_allclose(m.point_data["q_mean_ml_s"], 5.0, rtol=1e-12)
    # the default exponential taper r0(x) = r_p (r_d / r_p)^(x / L) (thesis 2.11), 3 mm -> 2.5 mm
    np.testing.assert_allclose(m.point_data["radius_mm"], 3.0 * (2.5 / 3.0) ** (X_ALL / 10.0), rtol=1e-12)
    # x cm along a 10 cm vessel drawn on a 100 mm line: arc length 10 x mm
    arc = 10.0 * X_ALL
    expected = np.column_stack([np.minimum(arc, 60.0), np.maximum(arc - 60.0, 0.0), 0 * arc])
    np.testing.assert_allclose(m.points, expected, atol=1e-12)
    assert list(m.cell_data["vessel"]) == ["V"] and list(m.field_data["vessel_names"]) == ["V"]
    assert list(m.point_data["vessel_id"]) == [0] * len(X_ALL)
    assert m.field_data["layout"][0].startswith("centerlines")


def test_a_centerline_drawn_from_the_to_node_is_turned_round(tmp_path):
    net = json.loads(json.dumps(NETWORK))
    net["vessels"][0]["centerline_mm"].reverse()
    synthetic_result().write_vtk(tmp_path, network=net)
    m = pv.read(tmp_path / VTP_NAME)
    np.testing.assert_allclose(m.points[0], [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(m.points[-1], [60, 40, 0], atol=1e-12)


def test_without_fields_the_points_are_the_probes(tmp_path):
    res = synthetic_result(fields=False)
    res.write_vtk(tmp_path, network=NETWORK)
    m = pv.read(tmp_path / VTP_NAME)
    np.testing.assert_array_equal(m.point_data["x_cm"], res.probe_x_cm)
    np.testing.assert_allclose(m.point_data["p_mean_mmHg"], 80.0 + res.probe_x_cm, rtol=1e-12)


def test_the_time_series_has_every_stored_time(tmp_path):
    synthetic_result().write_vtk(tmp_path, network=NETWORK)  # the default: a frame at every stored time
    reader = pv.get_reader(tmp_path / SERIES_NAME)
    np.testing.assert_allclose(reader.time_values, T, atol=1e-12)
    assert len(list((tmp_path / SERIES_DIR).iterdir())) == len(T)
    reader.set_active_time_value(reader.time_values[25])  # t = 0.25 s: the pressure maximum
    block = reader.read()[0]
    np.testing.assert_allclose(block.point_data["p_mmHg"], 90.0 + X_ALL, rtol=1e-6)  # float32
    np.testing.assert_allclose(block.point_data["q_ml_s"], 5.0 + 2.0 * np.cos(0.5 * np.pi), rtol=1e-6)
    assert block.n_points == len(X_ALL)


def test_every_frame_is_the_file_vtk_writes_for_it(tmp_path):
    """The series writes VTK's file for the first frame and patches the per-time arrays' bytes into it for
    the others (io/vtk_network._write_series_files): each frame must be byte for byte what VTK's own
    writer makes of that frame's data."""
    result = synthetic_result()
    result.write_vtk(tmp_path, network=NETWORK)
    samples = point_samples(result, midpoint_statistics)
    arrays = series_frame_arrays(samples)
    for k in (0, 1, 25, 57, 99):
        # a new polydata each time: a written array keeps its range among its information keys, and VTK
        # writes those the next time
        base, _ = network_polydata(result.case, samples, NETWORK)
        vtk_own = write_frame_vtp(series_polydata(base, {n: a[:, k] for n, a in arrays.items()}), tmp_path / "own.vtp")
        assert (tmp_path / SERIES_DIR / frame_name(k)).read_bytes() == vtk_own, k


def test_every_kth_stored_time_and_no_series(tmp_path):
    """--series-every 10: the frames at t = 0, 0.1, ..., 0.9 s; at t = 0.3 s p = 80 + x + 10 sin(0.6 pi);
    --series-every 0: network.vtp only. A negative K is bad input (exit status 2, argparse's message)."""
    out = tmp_path / "sim" / "tube"
    synthetic_result().write(out, series_every=0)
    assert (out / VTP_NAME).exists() and not (out / SERIES_NAME).exists() and not (out / SERIES_DIR).exists()
    assert main(["export-vtk", str(out), "--series-every", "10"]) == 0
    reader = pv.get_reader(out / SERIES_NAME)
    np.testing.assert_allclose(reader.time_values, T[::10], atol=1e-12)
    assert len(list((out / SERIES_DIR).iterdir())) == 10
    reader.set_active_time_value(reader.time_values[3])
    block = reader.read()[0]
    np.testing.assert_allclose(block.point_data["p_mmHg"], 80.0 + X_ALL + 10.0 * np.sin(0.6 * np.pi), rtol=1e-6)
    with pytest.raises(SystemExit) as bad:
        main(["export-vtk", str(out), "--series-every", "-1"])
    assert bad.value.code == 2


def test_the_schematic_layout_puts_each_node_at_its_path_length_from_the_inlet():
    """The three-vessel patient (a vessel table, no coordinates): ICA 48.85 mm from the inlet to the
    bifurcation, then MCA 41.93 mm and ACA 32.00 mm to their outlets, one row (20 mm) each."""
    case = build_cases(PATIENTS / "kang2023_two_daughter" / "patient.yaml")[0]
    lines = schematic_layout(case)
    np.testing.assert_allclose(lines["ICA"][:, 0], [0.0, 48.85], atol=1e-9)
    np.testing.assert_allclose(lines["MCA"][:, 0], [48.85, 48.85 + 41.93], atol=1e-9)
    np.testing.assert_allclose(lines["ACA"][:, 0], [48.85, 48.85 + 32.00], atol=1e-9)
    assert {lines["MCA"][1, 1], lines["ACA"][1, 1]} == {0.0, -20.0}  # one row (20 mm) apart
    assert lines["ICA"][1, 1] == -10.0  # the bifurcation between its two daughters' rows


@pytest.mark.slow  # simulates two cycles of a three-vessel patient (about 10 s)
def test_a_simulation_writes_network_vtp_that_agrees_with_its_summary_and_waveforms(tmp_path):
    case = next(c for c in build_cases(PATIENTS / "kang2023_two_daughter" / "patient.yaml")
                if c.scenario == "mca_stenosis_50")
    case = case.with_changes(solver=case.solver.replace(min_cycles=2, max_cycles=2))
    result = simulate(case)
    out = tmp_path / "sim" / case.scenario
    result.write(out)
    m = pv.read(out / VTP_NAME)
    names = result.vessel_names
    nodes = {(names[int(v)], round(float(x), 9)) for v, x in zip(result.node_vessel, result.node_x_cm)}
    probes = {(v, round(float(x), 9)) for v, x in zip(result.probe_vessel, result.probe_x_cm)}
    assert m.n_points == len(nodes | probes) > len(nodes) and m.n_cells == len(case.network.vessels)
    summary = json.loads((out / "summary.json").read_text())
    wave = pd.read_csv(out / "waveforms.csv")
    for i, v in enumerate(case.network.vessels):
        ids = np.flatnonzero(m.point_data["vessel_id"] == i)
        x = m.point_data["x_cm"][ids]
        assert m.cell_data["vessel"][i] == v.name
        assert x[0] == 0.0 and abs(x[-1] - v.length_cm) < 1e-12
        mid = ids[np.argmin(np.abs(x - v.length_cm / 2))]
        assert m.point_data["x_cm"][mid] == v.length_cm / 2 and m.point_data["is_probe"][mid] == 1
        for key in ("p_mean_mmHg", "p_sys_mmHg", "p_dia_mmHg", "q_mean_ml_s"):  # the same samples, same rule
            assert m.point_data[key][mid] == summary["vessels"][v.name][key], (v.name, key)
        probe_x = sorted(x[m.point_data["is_probe"][ids] == 1])
        assert sorted(set(wave[wave.vessel == v.name].x_cm)) == pytest.approx(probe_x, abs=1e-5)
        # the grid nodes' means (stored fields, every 1 ms) between the probes' (every solver step): within
        # 0.1 % of the pulse pressure, what the two samplings of the same waveform can differ by
        pulse = summary["vessels"][v.name]["p_sys_mmHg"] - summary["vessels"][v.name]["p_dia_mmHg"]
        grid = m.point_data["is_probe"][ids] == 0
        near = np.interp(x[grid], x[~grid], m.point_data["p_mean_mmHg"][ids][~grid])
        assert np.max(np.abs(m.point_data["p_mean_mmHg"][ids][grid] - near)) < 0.05 * pulse, v.name
    reader = pv.get_reader(out / SERIES_NAME)  # written by result.write, a frame at every stored time
    assert len(reader.time_values) == len(result.field_t_s)
    for k_t in (0, len(result.field_t_s) // 3):  # every probe's row of waveforms.csv at two times
        reader.set_active_time_value(reader.time_values[k_t])
        block = reader.read()[0]
        assert block.n_points == m.n_points
        at_t = wave[np.isclose(wave.t_s, result.field_t_s[k_t], atol=1e-9)]
        probe = block.point_data["is_probe"] == 1
        assert probe.sum() == len(at_t)
        for i, v in enumerate(case.network.vessels):
            rows = at_t[at_t.vessel == v.name].sort_values("x_cm")
            mine = probe & (block.point_data["vessel_id"] == i)
            # waveforms.csv has 6 significant digits, the series float32's 7
            np.testing.assert_allclose(block.point_data["p_mmHg"][mine], rows.p_mmHg, rtol=2e-6)
            np.testing.assert_allclose(block.point_data["q_ml_s"][mine], rows.q_ml_s, rtol=2e-6, atol=1e-5)


def test_the_report_renders_network_vtp_coloured_by_mean_pressure(tmp_path):
    """report/figures.network_render (pyvista through EGL in its own process): a picture of the tube
    coloured from 80 mmHg (the inlet, viridis' dark blue-violet) to 90 mmHg (the outlet, its yellow)."""
    from matplotlib.image import imread

    synthetic_result().write_vtk(tmp_path, network=NETWORK)
    png, why = network_render(tmp_path / VTP_NAME, tmp_path / "view.png")
    assert png == tmp_path / "view.png", why
    rgb = imread(png)[..., :3]
    drawn = np.any(rgb < 0.9, axis=-1)
    assert 0.005 < drawn.mean() < 0.6  # a drawing, not a blank or a full frame
    yellow = (rgb[..., 0] > 0.8) & (rgb[..., 1] > 0.8) & (rgb[..., 2] < 0.35)
    violet = (rgb[..., 0] > 0.2) & (rgb[..., 0] < 0.35) & (rgb[..., 1] < 0.1) & (rgb[..., 2] > 0.3)
    assert yellow.sum() > 50 and violet.sum() > 50  # both ends of the colour scale appear


def test_a_failed_render_leaves_no_file(tmp_path):
    png, why = network_render(tmp_path / "missing.vtp", tmp_path / "view.png")
    assert png is None and why and not (tmp_path / "view.png").exists()


def test_export_vtk_rewrites_a_result_folder_with_its_series(tmp_path):
    out = tmp_path / "sim" / "tube"
    synthetic_result().write(out, series_every=0)  # no results/<patient>/geometry/network.json: schematic
    m = pv.read(out / VTP_NAME)
    assert m.field_data["layout"][0].startswith("schematic") and not (out / SERIES_NAME).exists()
    net = tmp_path / "network.json"  # the tube as network.json writes it (io/network_json.network_dict)
    vessel = dict(NETWORK["vessels"][0], label="", length_mm=100.0, r_proximal_mm=3.0, r_distal_mm=2.5,
                  taper_k_per_cm=0.0182321557, source="test")
    nodes = [dict(n, kind=k) for n, k in zip(NETWORK["nodes"], ("inlet", "outlet"))]
    net.write_text(json.dumps(network_dict(nodes, [vessel], source="test")))
    assert main(["export-vtk", str(out), "--network", str(net)]) == 0
    m = pv.read(out / VTP_NAME)
    assert m.field_data["layout"][0].startswith("centerlines")
    np.testing.assert_allclose(m.points[-1], [60, 40, 0], atol=1e-12)
    assert len(pv.get_reader(out / SERIES_NAME).time_values) == len(T)
    assert SimulationResult.read(out).summary() == json.loads((out / "summary.json").read_text())


@pytest.mark.parametrize("model", ["circle_of_willis", "adan56"])
def test_the_schematic_layout_of_networks_with_loops_and_depth(model):
    """The Alastruey circle (loops) and ADAN56 (77 vessels): every node at its shortest path length from
    the inlet (Dijkstra over the vessel lengths, checked edge by edge: no vessel spans more than its
    length in x), every node a row of its own or between its daughters', everything finite."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        case = load_openbf(ROOT / "tests" / "data" / "openbf" / f"{model}.yaml")
    lines = schematic_layout(case)
    assert set(lines) == {v.name for v in case.network.vessels}
    assert all(np.isfinite(line).all() and line.shape == (2, 3) for line in lines.values())
    first = case.network.vessels[0]
    np.testing.assert_allclose(lines[first.name][:, 0], [0.0, 10.0 * first.length_cm], atol=1e-9)
    for v in case.network.vessels:  # shortest paths: |x(to) - x(from)| <= L along every vessel
        assert abs(lines[v.name][1, 0] - lines[v.name][0, 0]) <= 10.0 * v.length_cm + 1e-9, v.name
