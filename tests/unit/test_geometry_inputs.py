"""Inputs of the geometry stage: every accepted format, bad input (InputError naming the file and the
problem, nothing written) and inputs used with a warning (metres, components, islands, systems).

Reference numbers come from outside the code: VMTK's own centerlines of its carotid test surface
(vmtk/vmtk-test-data, copied into tests/data/geometry/) and exact synthetic tubes.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

import vmtk  # noqa: E402,F401  (a missing geometry dependency must fail, not skip)
import vtk  # noqa: E402
from vtk.util.numpy_support import numpy_to_vtk  # noqa: E402

from cow_pipeline.errors import InputError  # noqa: E402
from cow_pipeline.geometry import extract, pipeline, run_geometry  # noqa: E402
from cow_pipeline.io.labelmap import LabelMap, write_labelmap  # noqa: E402
from cow_pipeline.io.surface import points_array, read_surface, set_points, write_surface  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "data" / "geometry"
TOPCOW = DATA / "topcow_ct_roi_003.nii.gz"
CAROTID = DATA / "aorta-surface-open-ends.stl"
CAROTID_CL = DATA / "aorta-centerline-branches.vtp"


def _tube_labelmap(spacing=0.25, L=30.0, r=1.5, extra=()):
    """A straight tube along x (and optional extra boxes of voxels)."""
    n = (int((L + 6) / spacing), int((2 * r + 6) / spacing), int((2 * r + 6) / spacing))
    x = (np.arange(n[0]) + 0.5) * spacing - 3
    y = (np.arange(n[1]) + 0.5) * spacing - (r + 3) + 0.013
    z = (np.arange(n[2]) + 0.5) * spacing - (r + 3) + 0.007
    Z, Y, X = np.meshgrid(z, y, x, indexing="ij")
    lab = ((Y ** 2 + Z ** 2 < r * r) & (X >= 0) & (X <= L)).astype(np.int32)
    for sl in extra:
        lab[sl] = 1
    return LabelMap(labels=lab, spacing=np.full(3, spacing), origin=np.array([x[0], y[0], z[0]]),
                    direction=np.eye(3), source="tube")


def _assert_nothing_written(out: Path):
    assert not out.exists() or not any(out.iterdir()), list(out.iterdir())


def _bad(tmp_path, path, *words):
    out = tmp_path / "out"
    with pytest.raises(InputError) as ei:
        run_geometry(path, out)
    msg = str(ei.value)
    assert str(path) in msg or Path(path).name in msg, msg
    for w in words:
        assert w.lower() in msg.lower(), msg
    _assert_nothing_written(out)
    return msg


# ------------------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize("name", ["empty.nii.gz", "empty.stl", "empty.vtp", "empty.mrk.json", "empty.csv"])
def test_empty_file(tmp_path, name):
    p = tmp_path / name
    p.write_bytes(b"")
    assert "empty" in _bad(tmp_path, p, "empty").lower()


def test_truncated_labelmap(tmp_path):
    p = tmp_path / "cut.nii.gz"
    raw = TOPCOW.read_bytes()
    p.write_bytes(raw[: len(raw) // 2])
    assert "truncated" in _bad(tmp_path, p, "truncated").lower()


def test_truncated_stl(tmp_path):
    p = tmp_path / "cut.stl"
    raw = CAROTID.read_bytes()
    p.write_bytes(raw[: len(raw) // 2])
    assert "truncated" in _bad(tmp_path, p, "truncated").lower()


def test_empty_labelmap(tmp_path):
    lm = _tube_labelmap()
    lm.labels[:] = 0
    p = tmp_path / "zeros.nii.gz"
    write_labelmap(lm, p)
    assert _bad(tmp_path, p, "empty")


def test_broken_surface_triangle_soup(tmp_path):
    rng = np.random.default_rng(0)
    pts = rng.uniform(0, 20, (900, 3))
    poly = vtk.vtkPolyData()
    p = vtk.vtkPoints()
    p.SetData(numpy_to_vtk(pts, deep=True))
    poly.SetPoints(p)
    cells = vtk.vtkCellArray()
    for i in range(300):
        cells.InsertNextCell(3, [3 * i, 3 * i + 1, 3 * i + 2])
    poly.SetPolys(cells)
    path = tmp_path / "soup.stl"
    write_surface(poly, path)
    assert _bad(tmp_path, path, "too broken")


def test_broken_surface_flat_sheet(tmp_path):
    plane = vtk.vtkPlaneSource()
    plane.SetResolution(30, 30)
    plane.SetOrigin(0, 0, 0)
    plane.SetPoint1(20, 0, 0)
    plane.SetPoint2(0, 20, 0)
    tri = vtk.vtkTriangleFilter()
    tri.SetInputConnection(plane.GetOutputPort())
    tri.Update()
    path = tmp_path / "sheet.vtp"
    write_surface(tri.GetOutput(), path)
    assert _bad(tmp_path, path, "too broken")


def _polyline_vtp(path, pts, radius=None, name="MaximumInscribedSphereRadius"):
    poly = vtk.vtkPolyData()
    p = vtk.vtkPoints()
    p.SetData(numpy_to_vtk(np.asarray(pts, float), deep=True))
    poly.SetPoints(p)
    lines = vtk.vtkCellArray()
    lines.InsertNextCell(len(pts), list(range(len(pts))))
    poly.SetLines(lines)
    if radius is not None:
        a = numpy_to_vtk(np.asarray(radius, float), deep=True)
        a.SetName(name)
        poly.GetPointData().AddArray(a)
    w = vtk.vtkXMLPolyDataWriter()
    w.SetFileName(str(path))
    w.SetInputData(poly)
    w.Write()


def test_centerline_without_radius(tmp_path):
    p = tmp_path / "noradius.vtp"
    _polyline_vtp(p, [[0, 0, 0], [0, 0, 10], [0, 0, 20]])
    assert _bad(tmp_path, p, "radius")


def test_one_point_centerline(tmp_path):
    p = tmp_path / "onepoint.vtp"
    _polyline_vtp(p, [[0, 0, 0]], radius=[1.0])
    assert _bad(tmp_path, p, "one-point")


def test_unreachable_endpoint_is_named():
    from cow_pipeline.geometry.centerlines import Path as CPath, check_paths

    good = CPath(xyz=np.array([[0, 0, 0], [0, 0, 1.0], [0, 0, 2.0]]), r=np.ones(3))
    stuck = CPath(xyz=np.array([[0, 0, 0.0]]), r=np.ones(1))
    with pytest.raises(InputError, match="could not reach 1 of 2 endpoints") as ei:
        check_paths([good, stuck], expected=2, source="lumen.stl")
    assert "lumen.stl" in str(ei.value)


def test_bad_vessel_table(tmp_path):
    p = tmp_path / "vessels.csv"
    p.write_text("name,from,to,length_mm,r_proximal_mm,r_distal_mm,taper_k_per_cm\nICA,a,b,50,2.0,1.5,9.9\n")
    assert _bad(tmp_path, p, "taper_k_per_cm")
    p.write_text("name,from,to,length_mm,r_proximal_mm\nICA,a,b,-5,2.0\n")
    assert _bad(tmp_path, p, "length_mm")


# ------------------------------------------------------------------------------------------ used with a warning
@pytest.mark.slow  # a VMTK centerline extraction (2-6 s)
def test_surface_in_metres_is_scaled(tmp_path):
    s = read_surface(CAROTID)
    set_points(s, points_array(s) / 1000.0)
    p = tmp_path / "carotid_m.stl"
    write_surface(s, p)
    with pytest.warns(UserWarning, match="metres"):
        net, res = extract(p)
    ref = pipeline.from_surface(read_surface(CAROTID), source="mm")
    a = sorted(v["length_mm"] for v in net["vessels"])
    b = sorted(v.length_mm for v in ref.vessels)
    assert a == pytest.approx(b, rel=1e-3)


@pytest.mark.slow  # a VMTK centerline extraction (2-6 s)
def test_surface_components_keep_largest(tmp_path):
    s = read_surface(CAROTID)
    ball = vtk.vtkSphereSource()
    ball.SetCenter(300, 300, 300)
    ball.SetRadius(2)
    ball.Update()
    ap = vtk.vtkAppendPolyData()
    ap.AddInputData(s)
    ap.AddInputData(ball.GetOutput())
    ap.Update()
    p = tmp_path / "two.vtp"
    write_surface(ap.GetOutput(), p)
    with pytest.warns(UserWarning, match="kept the largest"):
        net, _ = extract(p)
    assert len(net["vessels"]) == 3
    assert any("kept the largest" in w for w in net["warnings"])


@pytest.mark.slow  # a VMTK centerline extraction (2-6 s)
def test_labelmap_island_removed(tmp_path):
    lm = _tube_labelmap(extra=[(slice(2, 4), slice(2, 4), slice(140, 142))])
    with pytest.warns(UserWarning, match="small island"):
        res = pipeline.from_labelmap(lm)
    assert len(res.vessels) == 1
    assert res.vessels[0].length_mm == pytest.approx(30.0, rel=0.03)


@pytest.mark.slow  # a VMTK centerline extraction (2-6 s)
def test_labelmap_separate_systems_each_get_an_inlet():
    a = _tube_labelmap(L=30.0)
    two = np.concatenate([a.labels, np.zeros_like(a.labels[:, :4]), a.labels], axis=1)
    lm = LabelMap(labels=two, spacing=a.spacing, origin=a.origin, direction=a.direction, source="two")
    with pytest.warns(UserWarning, match="separate systems"):
        res = pipeline.from_labelmap(lm)
    assert len(res.vessels) == 2
    assert [n.kind for n in res.nodes].count("inlet") == 2
    assert len({v.name for v in res.vessels}) == 2


def test_ras_header_converted(tmp_path):
    s = read_surface(CAROTID)
    pts = points_array(s)
    pts[:, :2] *= -1
    set_points(s, pts)
    w = vtk.vtkSTLWriter()
    p = tmp_path / "ras.stl"
    w.SetFileName(str(p))
    w.SetFileTypeToBinary()
    w.SetHeader("SPACE=RAS")
    w.SetInputData(s)
    w.Write()
    with pytest.warns(UserWarning, match="RAS"):
        back = read_surface(p)
    assert points_array(back) == pytest.approx(points_array(read_surface(CAROTID)), abs=1e-4)


# ------------------------------------------------------------------------------------------ centerline formats
def _vmtk_lines():
    from cow_pipeline.io.centerlines import read_centerline_polydata

    return read_centerline_polydata(CAROTID_CL)


def test_vmtk_branch_file_rejoined():
    paths = _vmtk_lines()
    assert len(paths) == 2  # two centerlines (CCA->ICA, CCA->ECA), tracts joined back
    for p in paths:
        assert p.length > 60


def test_slicer_model_radius_array(tmp_path):
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(str(CAROTID_CL))
    r.Update()
    poly = r.GetOutput()
    poly.GetPointData().GetArray("MaximumInscribedSphereRadius").SetName("Radius")
    for name in ("GroupIds", "Blanking", "CenterlineIds", "TractIds"):
        poly.GetCellData().RemoveArray(name)
    p = tmp_path / "Centerline model.vtp"
    w = vtk.vtkXMLPolyDataWriter()
    w.SetFileName(str(p))
    w.SetInputData(poly)
    w.Write()
    net, res = extract(p)
    assert len(net["vessels"]) == 3


def test_slicer_markup_curves(tmp_path):
    """Slicer's curves are RAS here (coordinateSystem) with a Radius measurement."""
    folder = tmp_path / "curves"
    folder.mkdir()
    for i, pth in enumerate(_vmtk_lines()):
        ras = pth.xyz.copy()
        ras[:, :2] *= -1
        d = {"@schema": "https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/"
                        "Schema/markups-schema-v1.0.3.json#",
             "markups": [{"type": "Curve", "coordinateSystem": "RAS",
                          "controlPoints": [{"id": str(k + 1), "position": list(map(float, x))}
                                            for k, x in enumerate(ras)],
                          "measurements": [{"name": "Radius", "enabled": False,
                                            "controlPointValues": list(map(float, pth.r))}]}]}
        (folder / f"Centerline curve ({i}).mrk.json").write_text(json.dumps(d))
    net, res = extract(folder)
    assert len(net["vessels"]) == 3
    ref = pipeline.from_centerlines(_vmtk_lines(), source="ref", src_tag="centerlines")
    assert sorted(v["length_mm"] for v in net["vessels"]) == pytest.approx(
        sorted(v.length_mm for v in ref.vessels), rel=1e-6)
    # one curve without radius: named
    bad = json.loads((folder / "Centerline curve (0).mrk.json").read_text())
    bad["markups"][0]["measurements"] = []
    (folder / "Centerline curve (0).mrk.json").write_text(json.dumps(bad))
    with pytest.raises(InputError, match="Radius"):
        extract(folder)


def test_slicer_properties_table(tmp_path):
    rows = ["CellId\tRadius\tLength\tCurvedness\tTorsion\tTortuosity\tStartPointPosition\tEndPointPosition",
            "0\t3.5\t36.2\t0.01\t0.1\t0.008\t-221.0 -177.8 21.3\t-222.5 -140.6 23.8",
            "1\t2.2\t42.5\t0.02\t0.2\t0.024\t-222.5 -140.6 23.8\t-234.4 -101.3 29.0",
            "2\t2.2\t43.6\t0.02\t0.2\t0.016\t-222.5 -140.6 23.8\t-210.2 -103.0 31.7"]
    p = tmp_path / "CenterlineProperties.tsv"
    p.write_text("\n".join(rows) + "\n")
    net, _ = extract(p)
    assert [v["length_mm"] for v in net["vessels"]] == [36.2, 42.5, 43.6]
    kinds = {n["id"]: n["kind"] for n in net["nodes"]}
    assert sorted(kinds.values()) == ["inlet", "junction", "outlet", "outlet"]
    assert net["nodes"][0]["xyz_mm"] == pytest.approx([221.0, 177.8, 21.3])  # RAS -> LPS


def test_vessel_table_passes_through(tmp_path):
    p = tmp_path / "vessels.csv"
    p.write_text("name,label,from,to,length_mm,r_proximal_mm,r_distal_mm\n"
                 "ICA,ICA,in,j,50,2.0,1.8\nMCA,MCA,j,o1,40,1.4,1.2\nACA,ACA,j,o2,35,1.1,1.0\n")
    out = tmp_path / "geometry"
    run_geometry(p, out)
    net = json.loads((out / "network.json").read_text())
    ica = next(v for v in net["vessels"] if v["name"] == "ICA")
    assert ica["length_mm"] == 50 and ica["r_distal_mm"] == 1.8
    assert ica["taper_k_per_cm"] == pytest.approx(math.log(2.0 / 1.8) / 5.0, abs=1e-6)
    assert {n["id"]: n["kind"] for n in net["nodes"]} == {"in": "inlet", "j": "junction", "o1": "outlet",
                                                          "o2": "outlet"}
    assert (out / "vessels.csv").read_text().splitlines()[0].startswith("name,label,from,to,length_mm")
    assert (out / "qc.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow  # a VMTK centerline extraction (2-6 s)
def test_network_json_round_trip(tmp_path):
    from cow_pipeline.io.network_json import read_network

    out = tmp_path / "g"
    run_geometry(CAROTID, out)
    net = read_network(out / "network.json")
    assert len(net["vessels"]) == 3
    net2, _ = extract(out / "network.json")
    assert net2 == net


@pytest.mark.slow  # a VMTK centerline extraction (2-6 s)
def test_qc_failure_is_only_a_warning(tmp_path, monkeypatch):
    monkeypatch.setenv("COW_QC_PYTHON", shutil.which("false") or "/bin/false")
    out = tmp_path / "g"
    with pytest.warns(UserWarning, match="QC render"):
        run_geometry(CAROTID, out)
    assert (out / "network.json").exists()
    assert (out / "qc.png").read_bytes()[:4] == b"\x89PNG"  # the plain fallback drawing
    net = json.loads((out / "network.json").read_text())
    assert any("QC render" in w for w in net["warnings"])


@pytest.mark.slow  # a VMTK centerline extraction (2-6 s)
def test_patient_yaml_inlet_and_names(tmp_path):
    y = tmp_path / "patient.yaml"
    y.write_text("patient: p1\ngeometry: lumen.stl\ngeometry_options:\n  inlets: [[210.2, 102.9, 30.8]]\n"
                 "  names: {V1: ICA}\n")
    net, res = extract(CAROTID, patient_yaml=y)
    inlet = next(n for n in net["nodes"] if n["kind"] == "inlet")
    assert inlet["xyz_mm"] == pytest.approx([210.19, 102.87, 30.81], abs=0.5)  # the ICA end, not the CCA
    assert net["vessels"][0]["name"] == "ICA"
    y.write_text("geometry_options:\n  inlet: R-ICA\n")
    with pytest.raises(InputError, match="unknown key"):
        extract(CAROTID, patient_yaml=y)


def test_patient_yaml_implausible_radius_accepts_keep_or_median(tmp_path):
    y = tmp_path / "patient.yaml"
    y.write_text("geometry_options:\n  implausible_radius: mean\n")
    with pytest.raises(InputError) as ei:
        extract(CAROTID, patient_yaml=y)
    msg = str(ei.value)
    assert str(y) in msg and "geometry_options.implausible_radius" in msg and "'mean'" in msg
    assert "keep" in msg and "median" in msg


@pytest.mark.slow  # a VMTK centerline extraction (2-6 s)
def test_patient_yaml_names_must_exist(tmp_path):
    """Renaming a vessel the stage did not make is a mistake in patient.yaml (an old name, a typo)."""
    y = tmp_path / "patient.yaml"
    y.write_text("geometry_options:\n  names: {V1: CCA, V7: ICA}\n")
    with pytest.raises(InputError) as ei:
        extract(CAROTID, patient_yaml=y)
    msg = str(ei.value)
    assert str(y) in msg and "geometry_options.names" in msg and "V7" in msg
    assert "['V1', 'V2', 'V3']" in msg
