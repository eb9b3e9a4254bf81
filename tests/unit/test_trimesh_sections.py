"""Cross-sections and surface checks on exact synthetic meshes (trimesh primitives).

The truth is the geometry of the primitive, not the code: a cylinder of radius R with n sides is a
prism over the regular n-gon of circumradius R, area (n / 2) R^2 sin(2 pi / n), apothem
R cos(pi / n); cut at an angle theta to its cross-section the area is that over cos(theta); a cone
of base radius R and height H has circumradius R (1 - z / H) at height z; an extruded L-shaped
polygon keeps its own area in every normal cut. Topology: a torus has genus 1, a sphere genus 0,
two disjoint spheres are 2 pieces, a tube without caps is open at both ends.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import pyvista as pv
import shapely
import trimesh

from cow_pipeline.errors import InputError
from cow_pipeline.geometry.sections import SectionSampler, section_radii
from cow_pipeline.geometry.surface import boundary_loops, check_surface
from cow_pipeline.io.surface import points_array, triangles_array


def poly_of(mesh: trimesh.Trimesh) -> pv.PolyData:
    faces = np.column_stack([np.full(len(mesh.faces), 3), mesh.faces]).ravel()
    return pv.PolyData(np.asarray(mesh.vertices, dtype=float), faces)


def ngon_area(n: int, R: float) -> float:
    return 0.5 * n * R * R * math.sin(2 * math.pi / n)


Z = np.array([0.0, 0.0, 1.0])


def open_prism(ring: np.ndarray, z: np.ndarray) -> trimesh.Trimesh:
    """Side walls (no caps) of the prism over the closed polygon ring (m, 2), with rings at heights z."""
    m, k = len(ring), len(z)
    V = np.vstack([np.column_stack([ring, np.full(m, zi)]) for zi in z])
    i = np.arange(m)[None, :] + m * np.arange(k - 1)[:, None]
    j = (np.arange(m)[None, :] + 1) % m + m * np.arange(k - 1)[:, None]
    i, j = i.ravel(), j.ravel()
    F = np.vstack([np.column_stack([i, j, j + m]), np.column_stack([i, j + m, i + m])])
    return trimesh.Trimesh(V, F, process=False)


# ---------------------------------------------------------------------------------------- sections
@pytest.mark.parametrize("n", [8, 32, 64])
def test_cylinder_section_is_the_regular_polygon(n):
    R = 1.7
    s = SectionSampler(poly_of(trimesh.creation.cylinder(radius=R, height=20.0, sections=n)))
    sec = s.section(np.array([0.0, 0.0, 1.3]), Z, R)
    assert sec.area_mm2 == pytest.approx(ngon_area(n, R), rel=1e-12)
    assert sec.r_equivalent_mm == pytest.approx(math.sqrt(ngon_area(n, R) / math.pi), rel=1e-12)
    assert sec.r_min_mm == pytest.approx(R * math.cos(math.pi / n), rel=1e-12)  # the apothem
    assert s.radius(np.array([0.0, 0.0, 1.3]), Z, R) == sec.r_equivalent_mm


def test_oblique_cut_and_off_centre_point():
    """The area is that of the polygon the plane cuts, wherever c lies inside it."""
    n, R, theta = 48, 2.0, math.radians(25.0)
    s = SectionSampler(poly_of(trimesh.creation.cylinder(radius=R, height=30.0, sections=n)))
    t = np.array([math.sin(theta), 0.0, math.cos(theta)])
    sec = s.section(np.array([0.0, 0.0, -2.0]), t, R)
    assert sec.area_mm2 == pytest.approx(ngon_area(n, R) / math.cos(theta), rel=1e-12)
    # off the axis, normal to it: same area; nearest wall = apothem - offset along the apothem (edge
    # midpoint direction: trimesh's cylinder puts vertices at angles 2 pi k / n, midpoints between)
    d = 0.6
    phi = math.pi / n
    c = np.array([d * math.cos(phi), d * math.sin(phi), 4.0])
    sec = s.section(c, Z, R)
    assert sec.area_mm2 == pytest.approx(ngon_area(n, R), rel=1e-12)
    assert sec.r_min_mm == pytest.approx(R * math.cos(math.pi / n) - d, rel=1e-12)


def test_cone_sections_follow_the_taper():
    n, R, H = 40, 3.0, 12.0
    cone = trimesh.creation.cone(radius=R, height=H, sections=n)  # base at z = 0, apex at z = H
    s = SectionSampler(poly_of(cone))
    for z in (1.0, 4.5, 8.0):
        r = R * (1.0 - z / H)
        sec = s.section(np.array([0.0, 0.0, z]), Z, r)
        assert sec.area_mm2 == pytest.approx(ngon_area(n, r), rel=1e-12)


def test_section_that_is_not_star_shaped_from_the_centre():
    """A prism over an L: its normal sections are the L itself (area 3 mm^2: 2 x 2 less a 1 x 1
    corner). From a point in one arm the end of the other arm is hidden behind the inner corner, so
    rays from c to the first wall would miss part of it."""
    L = np.array([(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)], dtype=float)
    assert shapely.Polygon(L).area == 3.0
    s = SectionSampler(poly_of(open_prism(L, np.linspace(0.0, 10.0, 11))))
    sec = s.section(np.array([1.7, 0.5, 5.0]), Z, 1.0)
    assert sec.area_mm2 == pytest.approx(3.0, rel=1e-12)
    assert sec.r_min_mm == pytest.approx(0.3, rel=1e-12)  # to the wall x = 2


def test_no_section_past_an_open_end_or_outside():
    n, R = 32, 1.0
    tube = trimesh.creation.cylinder(radius=R, height=10.0, sections=n)  # z in [-5, 5]
    s = SectionSampler(poly_of(tube))
    assert math.isnan(s.radius(np.array([0.0, 0.0, 7.0]), Z, R))  # beyond the end: the plane misses
    assert math.isnan(s.radius(np.array([3.0, 0.0, 0.0]), Z, R))  # outside the lumen: no loop around c


def test_section_radii_of_a_straight_tube_are_the_polygon_radius():
    n, R = 64, 1.2
    s = SectionSampler(poly_of(trimesh.creation.cylinder(radius=R, height=20.0, sections=n)))
    xyz = np.column_stack([np.zeros(41), np.zeros(41), np.linspace(-6.0, 6.0, 41)])
    r = section_radii(s, xyz, np.full(41, R))
    assert r.shape == (41,)
    assert np.allclose(r, math.sqrt(ngon_area(n, R) / math.pi), rtol=1e-12)


# ------------------------------------------------------------------------------------ surface checks
def test_torus_has_genus_one_and_a_sphere_genus_zero():
    torus = trimesh.creation.torus(major_radius=10.0, minor_radius=2.0, major_sections=48, minor_sections=16)
    _, info = check_surface(poly_of(torus), source="torus")
    assert (info.genus, info.n_components, info.n_open_ends) == (1, 1, 0)
    _, info = check_surface(poly_of(trimesh.creation.icosphere(subdivisions=3, radius=5.0)), source="sphere")
    assert (info.genus, info.n_components, info.n_open_ends) == (0, 1, 0)


def test_two_disjoint_spheres_are_two_components_and_the_larger_is_kept():
    big = trimesh.creation.icosphere(subdivisions=3, radius=5.0)  # 1280 triangles
    small = trimesh.creation.icosphere(subdivisions=2, radius=3.0)  # 320 triangles
    small.apply_translation([20.0, 0.0, 0.0])
    with pytest.warns(UserWarning, match=r"2 separate components \(triangles: \[1280, 320\]\); kept the largest"):
        out, info = check_surface(poly_of(trimesh.util.concatenate([small, big])), source="two")
    assert info.n_components == 2 and info.genus == 0
    assert out.GetNumberOfCells() == 1280
    assert np.allclose(np.linalg.norm(points_array(out), axis=1), 5.0)


def test_open_tube_is_not_watertight_and_has_two_open_ends():
    n, R, H = 32, 2.0, 20.0
    th = 2 * np.pi * np.arange(n) / n
    tube = open_prism(np.column_stack([R * np.cos(th), R * np.sin(th)]), np.linspace(-H / 2, H / 2, 21))
    assert not tube.is_watertight
    poly = poly_of(tube)
    loops = boundary_loops(poly)
    assert sorted(len(lp) for lp in loops) == [n, n]
    assert sorted(float(lp[:, 2].mean()) for lp in loops) == [-H / 2, H / 2]
    _, info = check_surface(poly, source="tube")
    assert (info.n_open_ends, info.genus) == (2, 0)  # capped at both ends: a sphere's topology


def test_box_volume_and_outward_orientation():
    """A 20 x 30 x 40 mm box: V = 24000 mm^3, A = 5200 mm^2, so the radius estimate 2 V / A is
    exact; given inside out, its triangles come back facing outward (positive enclosed volume)."""
    box = trimesh.creation.box(extents=[20.0, 30.0, 40.0])
    box = box.subdivide().subdivide()  # more than the 20 triangles a surface needs
    inside_out = trimesh.Trimesh(box.vertices, box.faces[:, ::-1], process=False)
    for mesh in (box, inside_out):
        out, info = check_surface(poly_of(mesh), source="box")
        assert info.radius_estimate_mm == pytest.approx(2 * 24000.0 / 5200.0, rel=1e-12)
        assert info.scale_factor == 1.0 and info.genus == 0
        back = trimesh.Trimesh(points_array(out), triangles_array(out), process=False)
        assert back.volume == pytest.approx(24000.0, rel=1e-12)


def test_box_in_metres_is_scaled_to_millimetres():
    box = trimesh.creation.box(extents=[0.02, 0.03, 0.04]).subdivide().subdivide()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out, info = check_surface(poly_of(box), source="box_m")
    assert info.scale_factor == 1000.0
    assert info.radius_estimate_mm == pytest.approx(2 * 24000.0 / 5200.0, rel=1e-9)
    assert np.ptp(points_array(out), axis=0) == pytest.approx([20.0, 30.0, 40.0], rel=1e-6)  # float32 points


def test_flat_sheet_is_rejected():
    sheet = trimesh.creation.box(extents=[10.0, 10.0, 0.0]).subdivide().subdivide()
    with pytest.raises(InputError, match="encloses no volume|non-manifold|too broken"):
        check_surface(poly_of(sheet), source="sheet")
