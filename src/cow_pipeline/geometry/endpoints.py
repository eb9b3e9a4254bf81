"""Automatic endpoints of a closed vessel surface, headless and deterministic.

The vessel mask (the label map, or the surface voxelised) is searched for geodesic extremities
(`mask_ends`, after TEASAR): vessel ends that stand out of the lumen of the centerlines traced so far
by more than 1.5 local radii (shorter ones are wall bumps, corners of flat ends, or the place where
the two fronts of a loop meet). Each end's axis (principal direction of the last few radii of lumen)
is followed to the lumen surface, and the surface point there is the VMTK seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from ..io.surface import points_array


@dataclass
class Endpoint:
    xyz: np.ndarray  # surface seed point, LPS mm
    point_id: int  # id on the surface
    radius_mm: float  # lumen radius near the end (distance transform)
    label: int = 0
    component: int = 0


_OFFSETS = np.array([(dz, dy, dx) for dz in (-1, 0, 1) for dy in (-1, 0, 1) for dx in (-1, 0, 1)
                     if (dz, dy, dx) != (0, 0, 0)])


def voxelize(surface, spacing_mm: float):
    """Binary mask (z, y, x) of a closed surface, with index->mm affine (4x4), spacing isotropic."""
    import vtk  # deferred: VTK takes a second to import; only closed surfaces are voxelised
    from vtk.util.numpy_support import vtk_to_numpy  # deferred: as vtk

    b = np.array(surface.GetBounds()).reshape(3, 2)
    origin = b[:, 0] - 2 * spacing_mm
    dims = np.ceil((b[:, 1] - b[:, 0]) / spacing_mm).astype(int) + 5
    img = vtk.vtkImageData()
    img.SetSpacing(spacing_mm, spacing_mm, spacing_mm)
    img.SetOrigin(*origin)
    img.SetDimensions(*dims)
    img.AllocateScalars(vtk.VTK_UNSIGNED_CHAR, 1)
    img.GetPointData().GetScalars().Fill(1)
    st = vtk.vtkPolyDataToImageStencil()
    st.SetInputData(surface)
    st.SetOutputOrigin(*origin)
    st.SetOutputSpacing(spacing_mm, spacing_mm, spacing_mm)
    st.SetOutputWholeExtent(img.GetExtent())
    st.Update()
    cut = vtk.vtkImageStencil()
    cut.SetInputData(img)
    cut.SetStencilConnection(st.GetOutputPort())
    cut.ReverseStencilOff()
    cut.SetBackgroundValue(0)
    cut.Update()
    arr = vtk_to_numpy(cut.GetOutput().GetPointData().GetScalars()).reshape(dims[2], dims[1], dims[0])
    aff = np.eye(4)
    aff[:3, :3] = np.eye(3) * spacing_mm
    aff[:3, 3] = origin
    return arr.astype(bool), aff


@dataclass
class VoxelGraph:
    """The mask's voxels as a graph for geodesic paths: `mm` (n, 3) voxel centres in mm, `r_vox` (n,)
    the distance to the background (mm, the lumen radius there), `local` (n,) the largest radius within
    1.5 radii (mm), `weights` the sparse (n, n) matrix of 26-neighbour steps in mm times the centring
    penalty, `spacing` (x, y, z) mm, `edt` the distance transform on the mask's grid (mm)."""

    vox: np.ndarray
    mm: np.ndarray
    r_vox: np.ndarray
    local: np.ndarray
    weights: object
    spacing: np.ndarray
    edt: np.ndarray


def mask_ends(mask: np.ndarray, affine: np.ndarray, *, spur_factor: float = 1.5):
    """Vessel ends of a mask: list of (end point mm, outward axis direction (unit), radius mm).

    Geodesic extremities (as in TEASAR, Sato et al. 2000): the voxel farthest from an arbitrary
    voxel is an end (the root); then repeatedly the voxel farthest from the root that no accepted
    path's tube covers is a candidate, and its path back to the root is followed until it enters a
    covered tube. The candidate is a vessel end if it stands out of the lumen of the centerlines
    traced so far (distance to the nearest traced centerline voxel minus the lumen radius there) by
    at least `spur_factor` local radii; else it is a bump, the corner of a flat end, or the place
    where the two fronts of a loop meet. Deterministic; no thinning (scikit-image's 3-D
    skeletonize deletes straight tubes of even voxel diameter outright).
    """
    vg = _voxel_graph(mask, affine)
    if vg is None:
        sp = np.linalg.norm(affine[:3, :3], axis=0)
        return [], ndimage.distance_transform_edt(mask, sampling=(sp[2], sp[1], sp[0]))
    tree = cKDTree(vg.mm)
    ends = _geodesic_ends(vg, tree, spur_factor)
    return [_end_axis(vg, tree, e) for e in dict.fromkeys(ends)], vg.edt


def _voxel_graph(mask: np.ndarray, affine: np.ndarray) -> VoxelGraph | None:
    """The VoxelGraph of a mask (index -> mm `affine`); None for fewer than two voxels."""
    sp = np.linalg.norm(affine[:3, :3], axis=0)
    edt = ndimage.distance_transform_edt(mask, sampling=(sp[2], sp[1], sp[0]))
    vox = np.argwhere(mask)
    if len(vox) < 2:
        return None
    mm = vox[:, ::-1].astype(float) @ affine[:3, :3].T + affine[:3, 3]
    lin = np.full(mask.shape, -1, dtype=np.int64)
    lin[tuple(vox.T)] = np.arange(len(vox))
    rows, cols, w = [], [], []
    pad = np.pad(lin, 1, constant_values=-1)
    for off in _OFFSETS:
        if tuple(off) <= (0, 0, 0):
            continue
        shifted = pad[1 + off[0]:pad.shape[0] - 1 + off[0], 1 + off[1]:pad.shape[1] - 1 + off[1],
                      1 + off[2]:pad.shape[2] - 1 + off[2]]
        nb = shifted[tuple(vox.T)]
        ok = nb >= 0
        rows.append(np.flatnonzero(ok))
        cols.append(nb[ok])
        w.append(np.full(ok.sum(), float(np.linalg.norm(off[::-1] * sp))))
    rows, cols, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(w)
    r_vox = edt[tuple(vox.T)]
    # TEASAR-like penalty keeps the paths central: 1 on the axis, ~21 at the wall, relative to the
    # largest radius nearby (so small vessels next to large ones still have a centre)
    k = 2 * int(np.ceil(1.5 * edt.max() / sp.min())) + 1
    local = ndimage.maximum_filter(edt, size=k)[tuple(vox.T)]
    pen = 1.0 + 20.0 * (1.0 - r_vox / np.maximum(local, 1e-9)) ** 2
    w = w * 0.5 * (pen[rows] + pen[cols])
    A = coo_matrix((w, (rows, cols)), shape=(len(vox), len(vox))).tocsr()
    return VoxelGraph(vox=vox, mm=mm, r_vox=r_vox, local=local, weights=A, spacing=sp, edt=edt)


def _geodesic_ends(vg: VoxelGraph, tree: cKDTree, spur_factor: float) -> list[int]:
    """Voxel indices of the vessel ends, the root first (mask_ends)."""
    mm, r_vox, local, sp = vg.mm, vg.r_vox, vg.local, vg.spacing
    d0 = dijkstra(vg.weights, directed=False, indices=0)
    d0[~np.isfinite(d0)] = -1
    root = int(np.argmax(d0))
    dist, pred = dijkstra(vg.weights, directed=False, indices=root, return_predecessors=True)
    reach = np.isfinite(dist)
    covered = ~reach
    ends = [root]

    def to_root(c, stop_at_covered):
        path = [int(c)]
        j = int(c)
        while j != root and not (stop_at_covered and covered[j]):
            j = int(pred[j])
            if j < 0:
                break
            path.append(j)
        return path

    order = np.argsort(-np.where(reach, dist, -1), kind="stable")
    accepted: list[int] = []  # voxels of accepted paths (the traced centerlines)
    acc_tree = None
    for c in order:
        if covered[c] or not reach[c]:
            continue
        path = to_root(c, True)
        if acc_tree is None:
            ok = True  # the first path: root to the farthest voxel
        else:
            # how far the candidate stands out of the lumen of the centerlines traced so far
            dq, iq = acc_tree.query(mm[c])
            q = accepted[int(iq)]
            ok = dq - float(r_vox[q]) >= spur_factor * max(float(local[c]), float(r_vox[q]) * 0.5, sp.max())
        if ok:
            ends.append(int(c))
            accepted.extend(to_root(c, False))
            acc_tree = cKDTree(mm[np.array(accepted)])
        # cover the path's tube
        for p, rr in zip(mm[path], 1.0 * local[path] + 1.5 * sp.max()):
            covered[tree.query_ball_point(p, rr)] = True
        if covered.all():
            break
    return ends


def _end_axis(vg: VoxelGraph, tree: cKDTree, e: int) -> tuple[np.ndarray, np.ndarray, float]:
    """(centre mm, outward unit axis, radius mm) of the vessel end at voxel e: the part of the mask
    within 3 local radii of the end voxel that is connected to it inside that ball; its principal
    axis is the vessel's direction at the end."""
    vox, mm, sp = vg.vox, vg.mm, vg.spacing
    R = 3.0 * max(float(vg.local[e]), sp.max())
    idx = np.asarray(tree.query_ball_point(mm[e], R), dtype=int)
    sub = vox[idx]
    lo = sub.min(axis=0)
    crop = np.zeros(sub.max(axis=0) - lo + 1, bool)
    crop[tuple((sub - lo).T)] = True
    lab, _ = ndimage.label(crop, structure=np.ones((3, 3, 3)))
    keep = lab[tuple((sub - lo).T)] == lab[tuple(vox[e] - lo)]
    near = idx[keep]
    pts = mm[near]
    c = pts.mean(axis=0)
    d = np.zeros(3)
    if len(pts) >= 3:
        _, _, vt = np.linalg.svd(pts - c, full_matrices=False)
        d = vt[0] if vt[0] @ (mm[e] - c) >= 0 else -vt[0]
    return c, d, float(np.max(vg.r_vox[near]))


def find_endpoints(surface, mask: np.ndarray, affine: np.ndarray, *, labels: np.ndarray | None = None,
                   components: np.ndarray | None = None) -> list[Endpoint]:
    """Endpoints (seed ids on `surface`) of the vessel mask. `labels`, `components`: same grid."""
    import vtk  # deferred: VTK takes a second to import; only the stages that run VTK need it

    ends, _ = mask_ends(mask, affine)
    pts = points_array(surface)
    tree = cKDTree(pts)
    obb = vtk.vtkOBBTree()
    obb.SetDataSet(surface)
    obb.BuildLocator()
    out: list[Endpoint] = []
    used: set[int] = set()
    inv = np.linalg.inv(affine)
    for p, d, r in ends:
        zyx = tuple(np.clip(np.rint((inv[:3, :3] @ p + inv[:3, 3])[::-1]).astype(int), 0,
                            np.array(mask.shape) - 1))
        hit = vtk.vtkPoints()
        q = p
        if np.linalg.norm(d) > 0:
            obb.IntersectWithLine(p.tolist(), (p + d * (6 * r + 2 * np.abs(affine[:3, :3]).max())).tolist(), hit, None)
            if hit.GetNumberOfPoints():
                q = np.array(hit.GetPoint(0))
        _, pid = tree.query(q)
        if int(pid) in used:
            continue
        used.add(int(pid))
        lab = int(labels[tuple(zyx)]) if labels is not None else 0
        comp = int(components[tuple(zyx)]) if components is not None else 0
        out.append(Endpoint(xyz=pts[pid], point_id=int(pid), radius_mm=r, label=lab, component=comp))
    return out
