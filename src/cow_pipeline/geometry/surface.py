"""Label map -> lumen surface, and the checks every surface goes through before VMTK.

Surface from a label map: the binary vessel mask (all non-zero labels), padded by two voxels so that
vessels cut by the image border get closed ends, discrete marching cubes (flying edges) at the
voxel-face level, then windowed-sinc smoothing (Taubin, Zhang and Golub 1996), a low-pass filter
that removes the staircase without the shrinkage of Laplacian smoothing, so radii are kept (the
synthetic tests check radii to 5 %). Points are mapped with the image affine to LPS millimetres.

The checks (connected components, boundary and non-manifold edges, open ends, orientation, enclosed
volume, Euler characteristic and genus) work on the triangles with trimesh. VTK stays for what
trimesh does not do the same way: discrete marching cubes on the label map and windowed-sinc
smoothing (trimesh has neither; its Taubin and Laplacian filters are other filters and would move
every radius), and vtkCleanPolyData (merges exactly coincident points and drops collapsed triangles;
trimesh merges vertices by rounding, which could join distinct points). VMTK's capper closes open
ends, because its cap centre points are the seeds of VMTK's centerlines.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
import trimesh

from ..errors import InputError
from ..io.surface import points_array, set_points, to_trimesh, updated_copy, with_triangles


@dataclass
class SurfaceInfo:
    n_points: int
    n_components: int
    n_open_ends: int
    genus: int | None  # of the closed (capped) surface: the number of independent loops
    scale_factor: float  # applied to reach mm (1 = was in mm)
    radius_estimate_mm: float
    warnings: list[str] = field(default_factory=list)


def labelmap_to_surface(lm, *, smoothing_iterations: int = 30, passband: float = 0.05):
    """Closed, smoothed lumen surface (vtkPolyData, LPS mm) of all non-zero labels."""
    import vtk  # deferred: VTK takes a second to import
    from vtk.util.numpy_support import numpy_to_vtk  # deferred: VTK takes a second to import

    mask = (lm.labels > 0).astype(np.uint8)
    pad = 2
    mask = np.pad(mask, pad)
    nz, ny, nx = mask.shape
    img = vtk.vtkImageData()
    img.SetDimensions(nx, ny, nz)
    img.SetSpacing(1.0, 1.0, 1.0)
    img.SetOrigin(-pad, -pad, -pad)
    arr = numpy_to_vtk(mask.ravel(order="C"), deep=True, array_type=vtk.VTK_UNSIGNED_CHAR)
    img.GetPointData().SetScalars(arr)
    fe = vtk.vtkDiscreteFlyingEdges3D()
    fe.SetInputData(img)
    fe.SetValue(0, 1)
    fe.ComputeNormalsOff()
    fe.ComputeGradientsOff()
    fe.ComputeScalarsOff()
    fe.Update()
    surf = fe.GetOutput()
    if surf.GetNumberOfPoints() == 0:
        raise InputError("the label map gives no surface", source=lm.source)
    # smooth in index space (isotropic in voxels), then map to mm
    sm = vtk.vtkWindowedSincPolyDataFilter()
    sm.SetInputData(surf)
    sm.SetNumberOfIterations(smoothing_iterations)
    sm.SetPassBand(passband)
    sm.BoundarySmoothingOff()
    sm.FeatureEdgeSmoothingOff()
    sm.NonManifoldSmoothingOn()
    sm.NormalizeCoordinatesOn()
    out = updated_copy(sm)
    set_points(out, lm.index_to_mm(points_array(out)))
    out.GetPointData().Initialize()
    out.GetCellData().Initialize()
    return clean(out)


def clean(poly):
    """Exactly coincident points merged, unused points and collapsed triangles dropped (vtkCleanPolyData)."""
    import vtk  # deferred: VTK takes a second to import

    c = vtk.vtkCleanPolyData()
    c.SetInputData(poly)
    c.PointMergingOn()
    c.ConvertPolysToLinesOff()  # drop triangles that collapse, do not keep them as lines
    c.ConvertLinesToPointsOff()
    c.ConvertStripsToPolysOff()
    c.Update()
    t = vtk.vtkTriangleFilter()
    t.SetInputConnection(c.GetOutputPort())
    t.PassLinesOff()
    t.PassVertsOff()
    out = updated_copy(t)
    return out


def orient_outward(poly):
    """Consistent, outward-facing triangle order (VMTK removes the outer Delaunay tetrahedra by the
    surface normals; inward-facing files give wrong or one-point centerlines). The winding is made
    consistent across shared edges (trimesh.repair.fix_winding), then all triangles are reversed if
    the enclosed volume is negative; the points are kept as they are."""
    mesh = to_trimesh(poly)
    trimesh.repair.fix_winding(mesh)
    faces = mesh.faces.view(np.ndarray)
    if _signed_volume_of(mesh) < 0:
        faces = faces[:, ::-1]
    return with_triangles(poly, faces)


def _edge_use(mesh: trimesh.Trimesh) -> np.ndarray:
    """How many triangles use each distinct edge (1: boundary, 2: manifold, 3 or more: non-manifold)."""
    if len(mesh.faces) == 0:
        return np.zeros(0, dtype=int)
    return np.unique(mesh.edges_sorted, axis=0, return_counts=True)[1]


def _edge_counts(poly):
    """(boundary edges, non-manifold edges) of the surface."""
    use = _edge_use(to_trimesh(poly))
    return int((use == 1).sum()), int((use > 2).sum())


def boundary_loops(poly):
    """Open ends: list of point arrays (mm), one per connected set of boundary edges (an open end)."""
    mesh = to_trimesh(poly)
    edges, use = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    boundary = edges[use == 1]
    if len(boundary) == 0:
        return []
    loops = trimesh.graph.connected_components(boundary, min_len=1)
    # a fixed order: by the lowest point id of each open end
    loops = sorted((np.sort(lp) for lp in loops), key=lambda lp: lp[0])
    V = mesh.vertices.view(np.ndarray)
    return [V[lp] for lp in loops]


def capped(poly):
    """Close open ends with VMTK's capper (a centre point per cap). Returns (surface, cap centre ids)."""
    import vtk  # deferred: VTK takes a second to import, and VMTK is built on it
    from vmtk import vtkvmtk  # deferred: VMTK takes seconds to import; only open surfaces are capped

    cap = vtkvmtk.vtkvmtkCapPolyData()
    cap.SetInputData(poly)
    cap.SetDisplacement(0.0)
    cap.SetInPlaneDisplacement(0.0)
    cap.Update()
    out = vtk.vtkPolyData()
    out.DeepCopy(cap.GetOutput())
    ids = cap.GetCapCenterIds()
    return out, [ids.GetId(i) for i in range(ids.GetNumberOfIds())]


def _signed_volume_of(mesh: trimesh.Trimesh) -> float:
    """Volume (mm^3) enclosed by a closed triangulated surface, positive when its triangles face
    outward: V = 1/6 sum_t a . (b x c) over the triangles (a, b, c) (divergence theorem)."""
    if len(mesh.faces) == 0:
        return 0.0
    tri = mesh.triangles
    return float(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0)


def _signed_volume(poly) -> float:
    return _signed_volume_of(to_trimesh(poly))


def _reverse(poly):
    """Every triangle's point order reversed (outward <-> inward), the points kept."""
    return with_triangles(poly, to_trimesh(poly).faces.view(np.ndarray)[:, ::-1])


def _mass(poly):
    """(|enclosed volume| mm^3, surface area mm^2) of a closed surface."""
    mesh = to_trimesh(poly)
    return abs(_signed_volume_of(mesh)), float(mesh.area)


def _components(poly) -> tuple[int, list[int], np.ndarray]:
    """Pieces joined through shared points (as vtkPolyDataConnectivityFilter): (number of pieces,
    their triangle counts, the triangle ids of the largest piece in their order)."""
    mesh = to_trimesh(poly)
    groups = trimesh.graph.connected_components(mesh.edges, min_len=1, nodes=np.unique(mesh.faces))
    piece = np.empty(len(mesh.vertices), dtype=int)
    for i, g in enumerate(groups):
        piece[g] = i
    face_piece = piece[mesh.faces[:, 0]]
    sizes = np.bincount(face_piece, minlength=len(groups))
    return len(groups), [int(n) for n in sizes], np.flatnonzero(face_piece == np.argmax(sizes))


def _keep_largest_piece(poly, source: str, info_w: list[str]):
    """(surface, number of pieces): the largest piece, with a warning, when there are several."""
    n_comp, sizes, largest = _components(poly)
    if n_comp == 1:
        return poly, n_comp
    poly = clean(with_triangles(poly, to_trimesh(poly).faces.view(np.ndarray)[largest]))
    if poly.GetNumberOfCells() < 20:
        raise InputError(f"the surface is too broken to repair: {n_comp} separate pieces, the largest has only "
                         f"{poly.GetNumberOfCells()} triangles (a triangle soup, not a lumen mesh)", source=source)
    msg = (f"{source}: the surface has {n_comp} separate components (triangles: {sorted(sizes, reverse=True)}); "
           "kept the largest")
    info_w.append(msg)
    warnings.warn(msg, stacklevel=3)
    return poly, n_comp


def _check_nonmanifold(poly, source: str, info_w: list[str]) -> int:
    """Number of non-manifold edges (edges of 3 or more triangles); InputError above 1 % of the edges."""
    _, n_nonmanifold = _edge_counts(poly)
    n_edges_total = poly.GetNumberOfCells() * 1.5
    if n_nonmanifold > 0:
        if n_nonmanifold > 0.01 * n_edges_total:
            raise InputError(f"the surface is too broken to repair: {n_nonmanifold} non-manifold edges "
                             f"({100 * n_nonmanifold / n_edges_total:.1f} % of edges); export a watertight or "
                             "open-ended lumen mesh", source=source)
        msg = f"{source}: {n_nonmanifold} non-manifold edges; VMTK may give poor centerlines near them"
        info_w.append(msg)
        warnings.warn(msg, stacklevel=3)
    return n_nonmanifold


def _to_mm(poly, r_est: float, source: str, info_w: list[str]) -> tuple[float, float]:
    """(scale, radius estimate in mm): a mean radius r_est below 0.02 file units reads as metres
    (x 1000), below 0.25 as centimetres (x 10); the points of poly are scaled in place."""
    scale, unit = 1.0, ""
    if r_est < 0.02:
        scale, unit = 1000.0, "metres"
    elif r_est < 0.25:
        scale, unit = 10.0, "centimetres"
    if scale != 1.0:
        msg = (f"{source}: mean vessel radius {r_est:.4g} in file units looks like {unit}; "
               f"scaled by {scale:g} to millimetres")
        info_w.append(msg)
        warnings.warn(msg, stacklevel=3)
        set_points(poly, points_array(poly) * scale)
    return scale, r_est * scale


def check_surface(poly, *, source: str, expect_mm: bool = True):
    """Clean, keep the largest component, check manifoldness, detect metres/centimetres.

    Returns (surface in mm, SurfaceInfo). Raises InputError for a surface that cannot be repaired.
    The genus is that of the capped surface, from its Euler characteristic chi = V - E + F = 2 - 2 g
    (one closed orientable surface), None unless the capped surface is watertight (every edge in
    exactly two triangles).
    """
    info_w: list[str] = []
    poly = clean(poly)
    if poly.GetNumberOfCells() < 20:
        raise InputError(f"the surface is too broken to use: only {poly.GetNumberOfCells()} triangles after cleaning; "
                         "a vessel lumen needs a closed or open-ended tube mesh", source=source)
    poly, n_comp = _keep_largest_piece(poly, source, info_w)
    n_nonmanifold = _check_nonmanifold(poly, source, info_w)
    loops = boundary_loops(poly)
    if not loops:
        poly = orient_outward(poly)
    elif _signed_volume(capped(poly)[0]) < 0:
        poly = _reverse(poly)
    if loops and sum(len(lp) for lp in loops) > 0.2 * poly.GetNumberOfPoints():
        raise InputError(f"the surface is too broken to repair: {len(loops)} holes with "
                         f"{sum(len(lp) for lp in loops)} boundary points out of {poly.GetNumberOfPoints()}",
                         source=source)
    closed = capped(poly)[0] if loops else poly
    vol, area = _mass(closed)
    if not (area > 0 and vol > 1e-9 * area ** 1.5):
        raise InputError("the surface is too broken to use: it encloses no volume (a flat or degenerate mesh, "
                         "not a vessel lumen)", source=source)
    scale, r_est = _to_mm(poly, 2.0 * vol / area, source, info_w)  # a tube of radius r has V/A = r/2
    closed = to_trimesh(capped(poly)[0] if loops else poly)
    genus = (2 - closed.euler_number) // 2 if closed.is_watertight and n_nonmanifold == 0 else None
    return poly, SurfaceInfo(n_points=poly.GetNumberOfPoints(), n_components=n_comp, n_open_ends=len(loops),
                             genus=genus, scale_factor=scale, radius_estimate_mm=r_est, warnings=info_w)
