"""Centerlines with VMTK (vtkvmtkPolyDataCenterlines, Antiga et al. 2003), headless and deterministic.

Seeds are point ids of the (capped) surface: cap centres on open ends (the barycentres of the open
profiles, VMTK's `profileidlist` selection) or surface points found automatically on closed surfaces
(`endpoints.py`). The Delaunay tessellation and Voronoi diagram are computed once and reused when
more than one source is needed (several inlets, loop closure), so every run sees the same diagram.

A path is an ordered polyline (n, 3) in LPS mm with the maximum inscribed sphere radius (n,) in mm,
from its source to its target.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..io.centerlines import CenterlinePath as Path  # the path of a centerline, as every reader gives it
from ..io.surface import points_array, set_points, triangles_array


def resample(xyz: np.ndarray, r: np.ndarray, ds: float):
    """Uniform arc-length resampling (linear); keeps both ends."""
    seg = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-9])
    xyz, r = xyz[keep], r[keep]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xyz, axis=0), axis=1))])
    if s[-1] <= 0:
        return xyz[:1], r[:1]
    n = max(int(np.ceil(s[-1] / ds)), 1)
    t = np.linspace(0.0, s[-1], n + 1)
    out = np.column_stack([np.interp(t, s, xyz[:, k]) for k in range(3)])
    return out, np.interp(t, s, r)


def _jittered(surface, rel: float):
    """A copy with every point moved by a fixed pseudo-random 1e-3 of the mean edge length.

    Exactly symmetric surfaces (a synthetic tube on a grid, a CAD part) make the Delaunay
    tessellation degenerate (co-spherical points) and VMTK's steepest descent stops short
    ("Degenerate descent detected. Target not reached."). The seeded jitter removes the degeneracy,
    changes radii by about 1e-3 edge lengths and keeps runs repeatable.
    """
    import vtk  # deferred: VTK takes a second to import; only the VMTK runs need it

    out = vtk.vtkPolyData()
    out.DeepCopy(surface)
    if rel <= 0:
        return out
    P = points_array(out)
    T = triangles_array(out)
    h = float(np.linalg.norm(P[T[:, 0]] - P[T[:, 1]], axis=1).mean()) if len(T) else 0.0
    rng = np.random.default_rng(12345)
    set_points(out, P + rng.uniform(-1.0, 1.0, P.shape) * rel * h)
    return out


class VmtkCenterlines:
    """One Delaunay/Voronoi computation, any number of single-source centerline runs on it."""

    RADIUS = "MaximumInscribedSphereRadius"

    def __init__(self, surface, cap_center_ids=None, *, source: str = "", jitter: float = 1e-3):
        self.surface = _jittered(surface, jitter)
        self.cap_center_ids = list(cap_center_ids or [])
        self.source_name = source
        self._delaunay = None
        self._voronoi = None
        self._poles = None

    def run(self, source_id: int, target_ids: list[int], *, append_end_points: bool = True) -> list[Path]:
        import vtk  # deferred: VTK and VMTK take seconds to import; only the VMTK runs need them
        from vmtk import vtkvmtk  # deferred: as vtk
        from vtk.util.numpy_support import vtk_to_numpy  # deferred: as vtk

        src = vtk.vtkIdList()
        src.InsertNextId(int(source_id))
        tgt = vtk.vtkIdList()
        for t in target_ids:
            tgt.InsertNextId(int(t))
        f = vtkvmtk.vtkvmtkPolyDataCenterlines()
        f.SetInputData(self.surface)
        if self.cap_center_ids:
            caps = vtk.vtkIdList()
            for c in self.cap_center_ids:
                caps.InsertNextId(int(c))
            f.SetCapCenterIds(caps)
        f.SetSourceSeedIds(src)
        f.SetTargetSeedIds(tgt)
        f.SetRadiusArrayName(self.RADIUS)
        f.SetCostFunction("1/R")
        f.SetFlipNormals(0)
        f.SetAppendEndPointsToCenterlines(1 if append_end_points else 0)
        f.SetSimplifyVoronoi(0)
        f.SetCenterlineResampling(0)
        if self._delaunay is not None:
            f.GenerateDelaunayTessellationOff()
            f.SetDelaunayTessellation(self._delaunay)
            f.GenerateVoronoiDiagramOff()
            f.SetVoronoiDiagram(self._voronoi)
            f.SetPoleIds(self._poles)
        f.Update()
        if self._delaunay is None:
            self._delaunay = vtk.vtkUnstructuredGrid()
            self._delaunay.DeepCopy(f.GetDelaunayTessellation())
            self._voronoi = vtk.vtkPolyData()
            self._voronoi.DeepCopy(f.GetVoronoiDiagram())
            self._poles = vtk.vtkIdList()
            self._poles.DeepCopy(f.GetPoleIds())
        out = f.GetOutput()
        paths: list[Path] = []
        if out.GetNumberOfPoints() == 0:
            return paths
        pts = vtk_to_numpy(out.GetPoints().GetData()).astype(float)
        rad_arr = out.GetPointData().GetArray(self.RADIUS)
        rad = vtk_to_numpy(rad_arr).astype(float) if rad_arr is not None else np.zeros(len(pts))
        lines = out.GetLines()
        lines.InitTraversal()
        idl = vtk.vtkIdList()
        n = 0
        while lines.GetNextCell(idl):
            ids = np.array([idl.GetId(i) for i in range(idl.GetNumberOfIds())], dtype=int)
            tgt_i = target_ids[n] if n < len(target_ids) else -1
            xyz, r = pts[ids].copy(), rad[ids].copy()
            paths.append(Path(xyz=xyz, r=r, source=int(source_id), target=int(tgt_i)))
            n += 1
        return orient_paths(paths, self.seed_xyz(source_id))

    def seed_xyz(self, seed: int) -> np.ndarray:
        pid = self.cap_center_ids[seed] if self.cap_center_ids else seed
        return np.array(self.surface.GetPoint(int(pid)))


def orient_paths(paths: list[Path], source_xyz: np.ndarray) -> list[Path]:
    """Make each path start at the end nearest the source point."""
    for p in paths:
        if np.linalg.norm(p.xyz[-1] - source_xyz) < np.linalg.norm(p.xyz[0] - source_xyz):
            p.xyz = p.xyz[::-1].copy()
            p.r = p.r[::-1].copy()
    return paths


def check_paths(paths: list[Path], *, expected: int, source: str, seeds_xyz=None) -> None:
    """An endpoint VMTK cannot reach gives no line or a one-point line: name it."""
    bad = [i for i, p in enumerate(paths) if len(p.xyz) < 3 or p.length <= 0]
    if len(paths) < expected or bad:
        raise InputError(
            f"VMTK could not reach {max(expected - len(paths), len(bad))} of {expected} endpoints "
            "(no or one-point centerline). Common causes: a surface in metres, a self-intersecting or "
            "disconnected mesh, or an endpoint on a separate piece", source=source)
