"""Lumen surfaces in and out: STL, VTP, VTK, PLY, OBJ (VTK readers), and their arrays as trimesh meshes.

Coordinates inside the package are LPS millimetres. 3D Slicer writes ``SPACE=RAS`` or ``SPACE=LPS``
in the file header (Slicer >= 4.11 saves LPS); a RAS file is turned to LPS by negating x and y.
Scale (metres, centimetres) is detected in ``cow_pipeline.geometry.surface.check_surface``.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ..errors import InputError
from .atomic import atomic_path

SURFACE_SUFFIXES = (".stl", ".vtp", ".vtk", ".ply", ".obj")


class _ErrorCatcher:
    """Collect VTK error messages (readers report truncation through the error observer)."""

    def __init__(self):
        self.messages: list[str] = []

    def __call__(self, obj, event, *args):
        self.messages.append(event)


def _vtk_silence():
    import vtk  # deferred: VTK takes a second to import

    out = vtk.vtkStringOutputWindow()
    vtk.vtkOutputWindow.SetInstance(out)
    return out


def header_space(path) -> str | None:
    """'RAS' or 'LPS' if the file's header says so (3D Slicer), else None."""
    with open(path, "rb") as fh:
        head = fh.read(2048)
    for space in ("RAS", "LPS"):
        if f"SPACE={space}".encode() in head:
            return space
    return None


def read_surface(path):
    """Read a surface as vtkPolyData (triangles) in LPS; InputError if empty, truncated or unreadable."""
    import vtk  # deferred: VTK takes a second to import

    path = Path(path)
    if not path.exists():
        raise InputError("file not found", source=str(path))
    suffix = path.suffix.lower()
    if suffix not in SURFACE_SUFFIXES:
        raise InputError(f"unknown surface format '{suffix}'; accepted: {', '.join(SURFACE_SUFFIXES)}",
                         source=str(path))
    if path.stat().st_size == 0:
        raise InputError("the file is empty (0 bytes)", source=str(path))
    log = _vtk_silence()
    reader = {".stl": vtk.vtkSTLReader, ".vtp": vtk.vtkXMLPolyDataReader, ".vtk": vtk.vtkPolyDataReader,
              ".ply": vtk.vtkPLYReader, ".obj": vtk.vtkOBJReader}[suffix]()
    reader.SetFileName(str(path))
    catcher = _ErrorCatcher()
    reader.AddObserver("ErrorEvent", catcher)
    reader.Update()
    poly = reader.GetOutput()
    text = log.GetOutput() if hasattr(log, "GetOutput") else ""
    if suffix == ".stl" and path.stat().st_size >= 84:
        _check_binary_stl_size(path)
    if catcher.messages or poly is None or poly.GetNumberOfPoints() == 0 or poly.GetNumberOfCells() == 0:
        why = "VTK could not read it" if catcher.messages else "it holds no points or no faces"
        detail = (" (" + text.strip().splitlines()[-1][:160] + ")") if text.strip() else ""
        raise InputError(f"not a usable {suffix[1:].upper()} surface: {why}{detail}; the file may be truncated",
                         source=str(path))
    tri = vtk.vtkTriangleFilter()
    tri.SetInputData(poly)
    tri.PassLinesOff()
    tri.PassVertsOff()
    out = updated_copy(tri)
    if out.GetNumberOfCells() == 0:
        raise InputError("the file holds no surface faces (only lines or points?)", source=str(path))
    if header_space(path) == "RAS":
        pts = points_array(out)
        pts[:, :2] *= -1.0
        set_points(out, pts)
        warnings.warn(f"{path}: header says SPACE=RAS; converted to LPS (x, y negated)", stacklevel=2)
    return out


def _check_binary_stl_size(path: Path) -> None:
    with open(path, "rb") as fh:
        head = fh.read(84)
    if head[:5].lower() == b"solid":
        # ASCII STL, or a binary one whose header starts with 'solid'; accept the binary size test only
        # when the counts make sense
        pass
    n = int.from_bytes(head[80:84], "little")
    size = path.stat().st_size
    if head[:5].lower() != b"solid" and size != 84 + 50 * n:
        raise InputError(f"binary STL declares {n} triangles ({84 + 50 * n} bytes) but the file has {size} bytes: "
                         "truncated", source=str(path))


def points_array(poly) -> np.ndarray:
    from vtk.util.numpy_support import vtk_to_numpy  # deferred: VTK takes a second to import

    return vtk_to_numpy(poly.GetPoints().GetData()).astype(float).copy()


def set_points(poly, pts: np.ndarray) -> None:
    import vtk  # deferred: VTK takes a second to import
    from vtk.util.numpy_support import numpy_to_vtk  # deferred: VTK takes a second to import

    p = vtk.vtkPoints()
    p.SetData(numpy_to_vtk(np.ascontiguousarray(pts, dtype=float), deep=True))
    poly.SetPoints(p)
    poly.Modified()


def triangles_array(poly) -> np.ndarray:
    from vtk.util.numpy_support import vtk_to_numpy  # deferred: VTK takes a second to import

    conn = vtk_to_numpy(poly.GetPolys().GetConnectivityArray())
    return conn.reshape(-1, 3).astype(np.int64)


def to_trimesh(poly):
    """The triangles of a vtkPolyData as a trimesh.Trimesh, points and faces as they are (no merging,
    no reordering: process=False), so face i and vertex j are the polydata's cell i and point j."""
    import trimesh  # deferred: trimesh takes two seconds to import; io.centerlines imports this module

    return trimesh.Trimesh(points_array(poly), triangles_array(poly), process=False)


def with_triangles(poly, triangles: np.ndarray):
    """A new vtkPolyData with a deep copy of poly's points (their data type kept) and the given
    triangles (m, 3) of point ids: the way back from a face-level change made with trimesh."""
    import vtk  # deferred: VTK takes a second to import
    from vtk.util.numpy_support import numpy_to_vtkIdTypeArray  # deferred: VTK takes a second to import

    out = vtk.vtkPolyData()
    pts = vtk.vtkPoints()
    pts.SetDataType(poly.GetPoints().GetDataType())  # DeepCopy alone converts into the default float
    pts.DeepCopy(poly.GetPoints())
    out.SetPoints(pts)
    cells = vtk.vtkCellArray()
    conn = np.ascontiguousarray(np.asarray(triangles, dtype=np.int64).ravel())
    cells.SetData(3, numpy_to_vtkIdTypeArray(conn, deep=True))
    out.SetPolys(cells)
    return out


def write_surface(poly, path) -> None:
    """Write STL/VTP/VTK/PLY (atomic). STL headers get SPACE=LPS like 3D Slicer's."""
    import vtk  # deferred: VTK takes a second to import

    path = Path(path)
    suffix = path.suffix.lower()
    with atomic_path(path, suffix=suffix) as tmp:
        if suffix == ".stl":
            w = vtk.vtkSTLWriter()
            w.SetFileTypeToBinary()
            w.SetHeader("SPACE=LPS")
        elif suffix == ".vtp":
            w = vtk.vtkXMLPolyDataWriter()
        elif suffix == ".vtk":
            w = vtk.vtkPolyDataWriter()
            w.SetHeader("SPACE=LPS")
        elif suffix == ".ply":
            w = vtk.vtkPLYWriter()
        else:
            raise InputError(f"cannot write '{suffix}'", source=str(path))
        w.SetFileName(str(tmp))
        w.SetInputData(poly)
        if not w.Write():
            raise OSError(f"could not write {path}")


def updated_copy(alg):
    """Run a VTK filter and return a deep copy of its output polydata (so the filter can be freed)."""
    import vtk  # deferred: VTK takes a second to import

    alg.Update()
    out = vtk.vtkPolyData()
    out.DeepCopy(alg.GetOutput())
    return out
