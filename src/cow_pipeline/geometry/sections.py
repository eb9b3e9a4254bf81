"""Cross-sections of the lumen normal to the centerline: area-equivalent radius sqrt(A / pi).

The 1-D model needs the lumen area A0 = pi r0^2, so the radius it is given is the radius of the
circle with the cross-section's area (as VMTK's vmtkcenterlinesections `CenterlineSectionArea`).
VMTK's MaximumInscribedSphereRadius is the distance to the nearest wall point, which on a
segmented surface sits on the innermost bump of the voxel staircase and reads low by the surface
roughness (about 6 % for a 1.5 mm tube at 0.25 mm voxels), and in any oval section it is the
semi-minor axis.

Here the surface is cut by the plane through the centerline point c normal to the centerline
tangent t (trimesh's plane intersection, ``trimesh.intersections.mesh_plane``, on the triangles
near c). The cut segments are joined into closed loops in the plane (shapely's polygonize), and the
section is the face of that arrangement that contains c: the innermost closed loop around c, less
any island inside it. Its area A is the exact area of that polygon (shoelace formula), so on a
triangulated tube the radius is exact for the polygon the triangles cut, e.g. a regular n-gon of
circumradius R has A = (n / 2) R^2 sin(2 pi / n). Sections with no closed loop around c (past an
open end, or where the loop leaves the neighbourhood searched) are left out.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import shapely
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..io.surface import to_trimesh

SEARCH_RADII = 3.0  # a section must lie within SEARCH_RADII * r_guess + the longest triangle edge of c


class Section(NamedTuple):
    """One lumen cross-section: area (mm^2), area-equivalent radius sqrt(A / pi) (mm), and the
    distance from the centerline point to the nearest point of the section's boundary (mm; the
    in-plane inscribed radius about c, the semi-minor axis of an oval section centred on c)."""

    area_mm2: float
    r_equivalent_mm: float
    r_min_mm: float


NO_SECTION = Section(np.nan, np.nan, np.nan)


def _plane_basis(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit normal t and two unit in-plane axes a, b with (a, b, t) right-handed."""
    t = t / np.linalg.norm(t)
    a = np.cross(t, [1.0, 0.0, 0.0])
    if np.linalg.norm(a) < 0.1:
        a = np.cross(t, [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    return t, a, np.cross(t, a)


def _snapped_segments(seg2d: np.ndarray, tol: float) -> np.ndarray:
    """Segments (k, 2, 2) with endpoints closer than tol made identical, so that the segments of
    neighbouring triangles (the same mesh edge, computed from either side) meet exactly."""
    pts = seg2d.reshape(-1, 2)
    pairs = cKDTree(pts).query_pairs(tol, output_type="ndarray")
    n = len(pts)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, group = connected_components(graph, directed=False)
    _, first = np.unique(group, return_index=True)  # the first point of each group stands for it
    seg = pts[first[group]].reshape(-1, 2, 2)
    return seg[(seg[:, 0] != seg[:, 1]).any(axis=1)]  # a segment through a vertex on the plane may collapse


class SectionSampler:
    """Plane sections of one lumen surface (vtkPolyData, mm)."""

    def __init__(self, surface, n_rays: int | None = None):
        """``n_rays`` is accepted for callers of the earlier ray-cast version and not used: the
        section polygon is exact."""
        self.mesh = to_trimesh(surface)
        V, T = self.mesh.vertices.view(np.ndarray), self.mesh.faces.view(np.ndarray)
        self.size = np.linalg.norm(V[T[:, 0]] - V[T[:, 1]], axis=1).max() if len(T) else 0
        self.tree = cKDTree(self.mesh.triangles_center)

    def section(self, c: np.ndarray, t: np.ndarray, r_guess: float) -> Section:
        """The lumen section through c (mm) normal to t; NO_SECTION (nan) if no closed loop encloses c.

        r_guess (mm) sets the neighbourhood searched: a loop reaching farther from c than
        3 r_guess + the longest triangle edge is not taken (as the ray-cast version before it)."""
        c = np.asarray(c, dtype=float)
        reach = SEARCH_RADII * r_guess + self.size
        # every triangle with a point within reach has its centre within reach + its longest edge,
        # so a loop that stays within reach is cut whole
        idx = self.tree.query_ball_point(c, reach + self.size)
        if not idx:
            return NO_SECTION
        t, a, b = _plane_basis(np.asarray(t, dtype=float))
        seg = trimesh.intersections.mesh_plane(self.mesh, t, c, local_faces=np.asarray(idx))
        if len(seg) < 3:
            return NO_SECTION
        rel = seg - c
        seg2d = np.stack([rel @ a, rel @ b], axis=-1)  # (k, 2 ends, 2) in-plane coordinates, c at 0
        seg2d = _snapped_segments(seg2d, 1e-9 * reach)
        faces = shapely.get_parts(shapely.polygonize(shapely.linestrings(seg2d)))
        if len(faces) == 0:
            return NO_SECTION
        around = faces[shapely.contains_xy(faces, 0.0, 0.0)]
        if len(around) == 0:
            return NO_SECTION
        face = around[np.argmin(shapely.area(around))]  # the faces do not overlap; guard all the same
        ring = np.asarray(face.exterior.coords)
        if np.sqrt((ring ** 2).sum(axis=1)).max() > reach:
            return NO_SECTION
        area = float(face.area)
        return Section(area, float(np.sqrt(area / np.pi)), float(face.boundary.distance(shapely.Point(0.0, 0.0))))

    def radius(self, c: np.ndarray, t: np.ndarray, r_guess: float) -> float:
        """Area-equivalent radius sqrt(A / pi) (mm) of the section through c normal to t (nan if not closed)."""
        return self.section(c, t, r_guess).r_equivalent_mm


def section_radii(sampler: SectionSampler, xyz: np.ndarray, r_insc: np.ndarray, step_mm: float = 0.4):
    """Area-equivalent radius at every point of a polyline (interpolated between sections)."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xyz, axis=0), axis=1))])
    if s[-1] <= 0:
        return r_insc.copy()
    n = max(int(s[-1] / step_mm), 2)
    at = np.linspace(0, s[-1], n + 1)
    k = np.searchsorted(s, at).clip(0, len(s) - 1)
    win = max(1, int(round(0.5 * np.median(r_insc) / max(s[-1] / max(len(s) - 1, 1), 1e-9))))
    out_s, out_r = [], []
    for i in k:
        lo, hi = max(i - win, 0), min(i + win, len(xyz) - 1)
        t = xyz[hi] - xyz[lo]
        if np.linalg.norm(t) == 0:
            continue
        r = sampler.radius(xyz[i], t, max(float(r_insc[i]), 1e-3))
        if np.isfinite(r):
            out_s.append(s[i])
            out_r.append(r)
    if len(out_r) < 2:
        return r_insc.copy()
    return np.interp(s, np.array(out_s), np.array(out_r))
