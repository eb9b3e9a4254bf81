"""Centerline files users bring: VMTK .vtp, 3D Slicer centerline model, curves, properties table.

- VMTK (.vtp/.vtk): polylines with point array ``MaximumInscribedSphereRadius``; after
  vmtkbranchextractor the cells are tracts with ``CenterlineIds``/``TractIds``/``GroupIds``/``Blanking``:
  the tracts of each centerline are joined back into one line (branch splitting is redone here).
- 3D Slicer "Extract Centerline" model (.vtp/.vtk): the same with point array ``Radius``; LPS unless the
  header says ``SPACE=RAS``.
- Slicer curves ``Centerline curve (N).mrk.json`` (one file, a folder of them, or several markups in
  one file): ``markups[].controlPoints[].position`` in ``markups[].coordinateSystem`` (LPS or RAS),
  radius from ``measurements[]`` named ``Radius`` (``controlPointValues``).
- Slicer centerline properties table (.tsv/.csv): one row per branch, columns ``Radius``, ``Length``,
  ``Tortuosity`` and start/end positions (RAS); gives vessels with a constant radius.

All readers return LPS millimetres and raise InputError naming the file and the problem.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from .network_json import network_dict
from .surface import header_space

RADIUS_ARRAYS = ("MaximumInscribedSphereRadius", "Radius")


@dataclass
class CenterlinePath:
    """A centerline: an ordered polyline xyz (n, 3) in LPS mm with the radius r (n,) in mm (VMTK's maximum
    inscribed sphere), from the seed `source` to the seed `target` (-1: not from a seed)."""

    xyz: np.ndarray
    r: np.ndarray
    source: int = -1  # seed index it starts from
    target: int = -1

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.diff(self.xyz, axis=0), axis=1).sum()) if len(self.xyz) > 1 else 0.0


def read_centerline_polydata(path, poly=None):
    """Polylines with radius -> list of CenterlinePath (LPS mm)."""
    import vtk  # deferred: VTK takes a second to import, and only centerline files need it here
    from vtk.util.numpy_support import vtk_to_numpy  # deferred: as above

    path = Path(path)
    if poly is None:
        if path.stat().st_size == 0:
            raise InputError("the file is empty (0 bytes)", source=str(path))
        r = vtk.vtkXMLPolyDataReader() if path.suffix.lower() == ".vtp" else vtk.vtkPolyDataReader()
        r.SetFileName(str(path))
        r.Update()
        poly = r.GetOutput()
    if poly is None or poly.GetNumberOfPoints() == 0 or poly.GetNumberOfLines() == 0:
        raise InputError("no centerline polylines in the file (truncated, or a surface?)", source=str(path))
    pd = poly.GetPointData()
    name = next((n for n in RADIUS_ARRAYS if pd.GetArray(n) is not None), None)
    if name is None:
        have = [pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays())]
        raise InputError(f"the centerline has no radius array; expected point array "
                         f"'MaximumInscribedSphereRadius' (VMTK) or 'Radius' (3D Slicer), found {have or 'none'}",
                         source=str(path), field="PointData")
    pts = vtk_to_numpy(poly.GetPoints().GetData()).astype(float)
    rad = vtk_to_numpy(pd.GetArray(name)).astype(float)
    if header_space(path) == "RAS":
        pts = pts.copy()
        pts[:, :2] *= -1
    cells = []
    lines = poly.GetLines()
    lines.InitTraversal()
    idl = vtk.vtkIdList()
    while lines.GetNextCell(idl):
        cells.append(np.array([idl.GetId(i) for i in range(idl.GetNumberOfIds())], dtype=int))
    cd = poly.GetCellData()
    cl_ids = cd.GetArray("CenterlineIds")
    tr_ids = cd.GetArray("TractIds")
    if cl_ids is not None and tr_ids is not None and len(cells) == poly.GetNumberOfCells():
        cl = vtk_to_numpy(cl_ids)
        tr = vtk_to_numpy(tr_ids)
        joined = []
        for c in np.unique(cl):
            idx = sorted(np.flatnonzero(cl == c), key=lambda i: tr[i])
            ids = np.concatenate([cells[i] if k == 0 else cells[i][1:] if cells[i][0] == cells[idx[k - 1]][-1]
                                  else cells[i] for k, i in enumerate(idx)])
            joined.append(ids)
        cells = joined
    paths = []
    for k, ids in enumerate(cells):
        if len(ids) < 2 or np.linalg.norm(np.diff(pts[ids], axis=0), axis=1).sum() <= 0:
            raise InputError(f"centerline {k} has {len(ids)} point(s) and no length; a one-point line usually "
                             "means VMTK ran on a surface in metres or could not reach an endpoint",
                             source=str(path))
        r = rad[ids]
        if not np.all(np.isfinite(r)) or np.any(r <= 0):
            raise InputError(f"centerline {k} has non-positive or missing radius values", source=str(path),
                             field=name)
        paths.append(CenterlinePath(xyz=pts[ids].copy(), r=r.copy()))
    return paths


def _markup_files(path: Path):
    if path.is_dir():
        files = sorted(path.glob("*.mrk.json"))
        if not files:
            raise InputError("folder holds no *.mrk.json curve", source=str(path))
        return files
    return [path]


def read_markups_curves(path):
    """Slicer curve markups -> list of CenterlinePath (LPS mm)."""
    path = Path(path)
    paths = []
    for f in _markup_files(path):
        if f.stat().st_size == 0:
            raise InputError("the file is empty (0 bytes)", source=str(f))
        try:
            d = json.loads(f.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InputError(f"not valid JSON (truncated?): {exc}", source=str(f)) from None
        markups = d.get("markups") if isinstance(d, dict) else None
        if not markups:
            raise InputError("no 'markups' list; expected a 3D Slicer .mrk.json curve", source=str(f),
                             field="markups")
        for m_i, m in enumerate(markups):
            cps = m.get("controlPoints") or []
            pos = np.array([cp.get("position") for cp in cps], dtype=float) if cps else np.zeros((0, 3))
            if len(pos) < 2:
                raise InputError(f"curve has {len(pos)} control point(s); a centerline needs at least two",
                                 source=str(f), field=f"markups[{m_i}].controlPoints")
            rad = None
            for meas in m.get("measurements") or []:
                if str(meas.get("name", "")).lower() == "radius" and meas.get("controlPointValues"):
                    rad = np.array(meas["controlPointValues"], dtype=float)
            if rad is None:
                raise InputError("curve has no 'Radius' measurement (controlPointValues); export the "
                                 "centerline curve from SlicerVMTK with radius", source=str(f),
                                 field=f"markups[{m_i}].measurements")
            if len(rad) != len(pos):
                raise InputError(f"{len(rad)} radius values for {len(pos)} control points", source=str(f),
                                 field=f"markups[{m_i}].measurements")
            if str(m.get("coordinateSystem", "LPS")).upper() == "RAS":
                pos[:, :2] *= -1
            paths.append(CenterlinePath(xyz=pos, r=rad))
    return paths


def read_properties_table(path) -> dict:
    """Slicer centerline properties table -> network dict (constant radius per branch)."""
    path = Path(path)
    text = path.read_text()
    if not text.strip():
        raise InputError("the table is empty", source=str(path))
    dialect = "excel-tab" if "\t" in text.splitlines()[0] else "excel"
    rows = list(csv.DictReader(io.StringIO(text), dialect=dialect))
    if not rows:
        raise InputError("the table has no rows", source=str(path))
    cols = set(rows[0])
    need = {"Radius", "Length"}
    if need - cols:
        raise InputError(f"missing column(s) {sorted(need - cols)}; a Slicer centerline properties table has "
                         "CellId, Radius, Length, Curvedness, Torsion, Tortuosity, StartPointPosition, "
                         "EndPointPosition", source=str(path))

    def pos(row, key):
        for k in (key, key + "_R", key + " [RAS]"):
            if k in row and row[k]:
                vals = [float(x) for x in row[k].replace(",", " ").split()]
                if len(vals) == 3:
                    return np.array([-vals[0], -vals[1], vals[2]])  # RAS -> LPS
        return None

    ends = []
    vessels = []
    for i, row in enumerate(rows):
        try:
            L, r = float(row["Length"]), float(row["Radius"])
        except ValueError:
            raise InputError("Length/Radius not numbers", source=str(path), field=f"row {i + 1}") from None
        if not (L > 0 and r > 0):
            raise InputError(f"non-positive Length {L} or Radius {r}", source=str(path), field=f"row {i + 1}")
        a, b = pos(row, "StartPointPosition"), pos(row, "EndPointPosition")
        if a is None or b is None:
            raise InputError("missing StartPointPosition/EndPointPosition (needed to connect branches)",
                             source=str(path), field=f"row {i + 1}")
        ends.append((a, b))
        vessels.append({"name": f"V{i + 1}", "label": "", "length_mm": L, "r_proximal_mm": r, "r_distal_mm": r,
                        "taper_k_per_cm": 0.0, "source": "slicer_table",
                        "tortuosity": float(row["Tortuosity"]) if row.get("Tortuosity") else None})
    # nodes: cluster the end positions (Slicer's branches share their end points exactly)
    node_xyz: list[np.ndarray] = []

    def node_of(p):
        for k, q in enumerate(node_xyz):
            if np.linalg.norm(p - q) < 0.5:
                return k
        node_xyz.append(p)
        return len(node_xyz) - 1

    for v, (a, b) in zip(vessels, ends):
        v["from"], v["to"] = f"n{node_of(a) + 1}", f"n{node_of(b) + 1}"
        if v["tortuosity"] is None:
            del v["tortuosity"]
    deg = {}
    for v in vessels:
        for k in ("from", "to"):
            deg[v[k]] = deg.get(v[k], 0) + 1
    first = vessels[0]["from"]
    nodes = [{"id": f"n{k + 1}", "xyz_mm": list(map(float, p)),
              "kind": "junction" if deg[f"n{k + 1}"] > 1 else ("inlet" if f"n{k + 1}" == first else "outlet")}
             for k, p in enumerate(node_xyz)]
    return network_dict(nodes, vessels, source=path.name)
