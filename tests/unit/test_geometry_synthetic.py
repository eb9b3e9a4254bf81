"""Exact synthetic geometry: tube networks built here, as label maps and as surfaces.

Each network is a set of straight tube segments with known ends and radii (a tapered segment has
r(x) = r_p exp(-k x), thesis eq. 2.11). Its signed distance field (capped cylinders, balls at the
joints) gives the label map (voxels with sdf < 0) and the surface (the sdf = 0 contour, exact up
to interpolation). The truth the stage is checked against is the segment list itself:
lengths within 3 %, radii within 5 %, taper k within 10 %, topology exact (issue 3).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import vmtk  # noqa: E402,F401  (a missing geometry dependency must fail, not skip)

from cow_pipeline.geometry import pipeline  # noqa: E402
from cow_pipeline.io.labelmap import LabelMap  # noqa: E402

# every test here runs the geometry stage (VMTK centerlines) on a synthetic segmentation: 3-19 s each
pytestmark = pytest.mark.slow


# ------------------------------------------------------------------------------------------ builders
class Tube:
    def __init__(self, a, b, rp, rd=None):
        self.a, self.b = np.asarray(a, float), np.asarray(b, float)
        self.rp = float(rp)
        self.rd = float(rd if rd is not None else rp)
        self.L = float(np.linalg.norm(self.b - self.a))
        self.k_per_mm = math.log(self.rp / self.rd) / self.L

    @property
    def k_per_cm(self):
        return self.k_per_mm * 10.0

    def sdf(self, p):
        u = (self.b - self.a) / self.L
        q = p - self.a
        h = q @ u
        radial = np.linalg.norm(q - h[..., None] * u, axis=-1)
        r = self.rp * np.exp(-self.k_per_mm * np.clip(h, 0, self.L))
        dx = radial - r
        dz = np.maximum(-h, h - self.L)
        return np.minimum(np.maximum(dx, dz), 0) + np.hypot(np.maximum(dx, 0), np.maximum(dz, 0))


class Net:
    """Vessels = chains of tubes between named nodes; balls fill the joints."""

    def __init__(self, vessels, *, spacing):
        # vessels: list of (name, [points...], rp, rd); nodes are the first/last points
        self.vessels = vessels
        self.spacing = spacing
        self.tubes = []
        self.balls = []
        for _, pts, rp, rd in vessels:
            pts = [np.asarray(p, float) for p in pts]
            seg = [np.linalg.norm(b - a) for a, b in zip(pts[:-1], pts[1:])]
            Ltot = sum(seg)
            k = math.log(rp / rd) / Ltot
            s = 0.0
            for (a, b), l in zip(zip(pts[:-1], pts[1:]), seg):
                r0, r1 = rp * math.exp(-k * s), rp * math.exp(-k * (s + l))
                self.tubes.append(Tube(a, b, r0, r1))
                s += l
            for p, r in zip(pts[1:-1], [rp * math.exp(-k * x) for x in np.cumsum(seg)[:-1]]):
                self.balls.append((p, r))
        ends = {}
        for _, pts, rp, rd in vessels:
            for p, r in ((pts[0], rp), (pts[-1], rd)):
                key = tuple(np.round(p, 6))
                ends[key] = ends.get(key, []) + [r]
        for key, rs in ends.items():
            if len(rs) > 1:
                self.balls.append((np.array(key), max(rs)))
        self.degree = {k: len(v) for k, v in ends.items()}

    def length(self, name):
        pts = [np.asarray(p, float) for p in next(v[1] for v in self.vessels if v[0] == name)]
        return float(sum(np.linalg.norm(b - a) for a, b in zip(pts[:-1], pts[1:])))

    def sdf(self, p):
        d = np.full(p.shape[:-1], np.inf)
        for t in self.tubes:
            d = np.minimum(d, t.sdf(p))
        for c, r in self.balls:
            d = np.minimum(d, np.linalg.norm(p - c, axis=-1) - r)
        return d

    def grid(self, spacing, margin=3.0):
        allp = np.array([p for _, pts, _, _ in self.vessels for p in pts], float)
        rmax = max(max(rp, rd) for _, _, rp, rd in self.vessels)
        lo = allp.min(axis=0) - rmax - margin
        hi = allp.max(axis=0) + rmax + margin
        n = np.ceil((hi - lo) / spacing).astype(int) + 1
        zz, yy, xx = np.meshgrid(*(lo[::-1][i] + spacing * np.arange(n[::-1][i]) for i in range(3)), indexing="ij")
        return lo, n, np.stack([xx, yy, zz], axis=-1)

    def labelmap(self):
        lo, n, P = self.grid(self.spacing)
        lab = (self.sdf(P) < 0).astype(np.int32)
        return LabelMap(labels=lab, spacing=np.full(3, self.spacing), origin=lo, direction=np.eye(3),
                        source="synthetic")

    def surface(self, spacing=None, open_ends=()):
        """sdf = 0 contour; `open_ends`: [(end point, inward unit vector, cut depth)] cut open there."""
        import vtk
        from vtk.util.numpy_support import numpy_to_vtk

        sp = spacing or self.spacing
        lo, n, P = self.grid(sp)
        d = self.sdf(P)
        img = vtk.vtkImageData()
        img.SetDimensions(int(n[0]), int(n[1]), int(n[2]))
        img.SetSpacing(sp, sp, sp)
        img.SetOrigin(*lo)
        img.GetPointData().SetScalars(numpy_to_vtk(d.ravel().astype(np.float32), deep=True))
        fe = vtk.vtkFlyingEdges3D()
        fe.SetInputData(img)
        fe.SetValue(0, 0.0)
        fe.ComputeNormalsOff()
        fe.ComputeScalarsOff()
        fe.Update()
        surf = fe.GetOutput()
        for p, u, depth in open_ends:
            p, u = np.asarray(p, float), np.asarray(u, float) / np.linalg.norm(u)
            plane = vtk.vtkPlane()
            plane.SetOrigin(*(p + u * depth))
            plane.SetNormal(*u)  # positive on the kept (inner) side
            ball = vtk.vtkSphere()
            ball.SetCenter(*p)
            ball.SetRadius(3.0 * max(t.rp for t in self.tubes))
            both = vtk.vtkImplicitBoolean()
            both.SetOperationTypeToIntersection()
            both.AddFunction(plane)
            both.AddFunction(ball)
            clip = vtk.vtkClipPolyData()
            clip.SetInputData(surf)
            clip.SetClipFunction(both)
            clip.InsideOutOff()
            clip.Update()
            surf = clip.GetOutput()
        out = vtk.vtkPolyData()
        out.DeepCopy(surf)
        return out


def _deg(theta):
    return math.radians(theta)


def y_net(spacing=0.25):
    r0, r1 = 1.5, 1.2
    J = (0, 0, 0)
    e1 = (20 * math.sin(_deg(35)), 0, 20 * math.cos(_deg(35)))
    e2 = (-22 * math.sin(_deg(30)), 0, 22 * math.cos(_deg(30)))
    return Net([("parent", [(0, 0, -25), J], r0, r0), ("d1", [J, e1], r1, r1), ("d2", [J, e2], r1, r1)],
               spacing=spacing)


def tri_net(spacing=0.25):
    J = (0, 0, 0)
    vs = [("parent", [(0, 0, -25), J], 1.6, 1.6)]
    for i, phi in enumerate((0, 120, 240)):
        t = _deg(40)
        f = _deg(phi)
        L = 18 + 2 * i
        vs.append((f"d{i + 1}", [J, (L * math.sin(t) * math.cos(f), L * math.sin(t) * math.sin(f), L * math.cos(t))],
                   1.1, 1.1))
    return Net(vs, spacing=spacing)


def loop_net(spacing=0.25):
    r = 1.2
    J1, J2 = (0, 0, 0), (0, 0, 24)
    return Net([("inlet", [(0, 0, -16), J1], 1.5, 1.5), ("left", [J1, (-9, 0, 12), J2], r, r),
                ("right", [J1, (9, 0, 12), J2], r, r), ("outlet", [J2, (0, 0, 40)], 1.5, 1.5)],
               spacing=spacing)


def tapered_y_net(spacing=0.2):
    """A bifurcation whose three vessels all taper (k = 0.061, 0.153, 0.119 /cm)."""
    J = (0, 0, 0)
    e1 = (22 * math.sin(_deg(35)), 0, 22 * math.cos(_deg(35)))
    e2 = (-22 * math.sin(_deg(30)), 0, 22 * math.cos(_deg(30)))
    return Net([("parent", [(0, 0, -30), J], 1.8, 1.5), ("d1", [J, e1], 1.4, 1.0), ("d2", [J, e2], 1.3, 1.0)],
               spacing=spacing)


def taper_net(spacing=0.2):
    return Net([("tube", [(0, 0, 0), (0, 0, 40)], 2.0, 1.0)], spacing=spacing)


# ------------------------------------------------------------------------------------------ checks
def _match(res, net):
    """truth vessel name -> result vessel, matched by end positions."""
    node_xyz = {n.id: np.array(n.xyz_mm) for n in res.nodes}
    out = {}
    for name, pts, _, _ in net.vessels:
        a, b = np.asarray(pts[0], float), np.asarray(pts[-1], float)
        mid = np.asarray(pts[len(pts) // 2], float) if len(pts) > 2 else 0.5 * (a + b)

        def cost(v):
            pa, pb = node_xyz[v.from_node], node_xyz[v.to_node]
            c = min(np.linalg.norm(pa - a) + np.linalg.norm(pb - b), np.linalg.norm(pa - b) + np.linalg.norm(pb - a))
            m = v.centerline_mm[len(v.centerline_mm) // 2]
            return c + np.linalg.norm(m - mid)

        out[name] = min(res.vessels, key=cost)
    assert len({id(v) for v in out.values()}) == len(out), "two truth vessels matched one result vessel"
    return out


def _topology(res, net, *, loops=0):
    assert len(res.vessels) == len(net.vessels), [(v.name, v.length_mm) for v in res.vessels]
    kinds = [n.kind for n in res.nodes]
    n_end = sum(1 for d in net.degree.values() if d == 1)
    n_junction = sum(1 for d in net.degree.values() if d > 1)
    assert kinds.count("junction") == n_junction
    assert kinds.count("inlet") + kinds.count("outlet") == n_end
    assert kinds.count("inlet") == 1
    # cycle rank E - V + C
    import networkx as nx

    g = nx.MultiGraph()
    for v in res.vessels:
        g.add_edge(v.from_node, v.to_node)
    assert g.number_of_edges() - g.number_of_nodes() + nx.number_connected_components(g) == loops
    degs = sorted(d for d in net.degree.values() if d > 1)
    assert sorted(d for _, d in g.degree() if d > 1) == degs


def _check(res, net, *, ends_shortened=None, loops=0, plausible=True):
    """plausible: the truth has no vessel the radius QC should flag (every taper under a factor 1.4,
    no vessel wider than its parent), so every qc_flags must be empty."""
    _topology(res, net, loops=loops)
    m = _match(res, net)
    if plausible:
        assert all(v.qc_flags == "" for v in res.vessels), [(v.name, v.qc_flags) for v in res.vessels]
    ends_shortened = ends_shortened or {}
    for name, pts, rp, rd in net.vessels:
        v = m[name]
        c0, c1 = ends_shortened.get(name, (0.0, 0.0))
        L = net.length(name) - c0 - c1
        assert v.length_mm == pytest.approx(L, rel=0.03), (name, v.length_mm, L)
        # radius at both ends of the fit and the mean, against the truth at x = 0 and x = L
        flip = np.linalg.norm(v.centerline_mm[0] - np.asarray(pts[0], float)) > np.linalg.norm(
            v.centerline_mm[0] - np.asarray(pts[-1], float))
        k = math.log(rp / rd) / net.length(name)
        rp, rd = rp * math.exp(-k * c0), rd * math.exp(k * c1)  # truth at the cut ends
        t_p, t_d = (rd, rp) if flip else (rp, rd)
        assert v.r_proximal_mm == pytest.approx(t_p, rel=0.05), (name, v.r_proximal_mm, t_p)
        assert v.r_distal_mm == pytest.approx(t_d, rel=0.05), (name, v.r_distal_mm, t_d)
    return m


# ------------------------------------------------------------------------------------------ label maps
def test_y_bifurcation_labelmap():
    net = y_net()
    res = pipeline.from_labelmap(net.labelmap())
    assert _check(res, net)


def test_trifurcation_labelmap():
    net = tri_net()
    res = pipeline.from_labelmap(net.labelmap())
    assert _check(res, net)


def test_loop_labelmap():
    net = loop_net()
    res = pipeline.from_labelmap(net.labelmap())
    assert _check(res, net, loops=1)


def test_tapered_tube_labelmap():
    net = taper_net()
    res = pipeline.from_labelmap(net.labelmap())
    m = _check(res, net, plausible=False)  # r 2 -> 1: on the QC's factor-2 threshold
    t = net.tubes[0]
    assert m["tube"].taper_k_per_cm == pytest.approx(t.k_per_cm, rel=0.10)


@pytest.mark.parametrize("as_", ["labelmap", "surface"])
def test_tapered_bifurcation(as_):
    net = tapered_y_net()
    if as_ == "labelmap":
        res = pipeline.from_labelmap(net.labelmap())
    else:
        res = pipeline.from_surface(net.surface(0.25), source="synthetic-tapered-y.stl")
    m = _check(res, net)
    for name, pts, rp, rd in net.vessels:
        k = math.log(rp / rd) / net.length(name) * 10.0
        assert m[name].taper_k_per_cm == pytest.approx(k, rel=0.10), (name, m[name].taper_k_per_cm, k)


# ------------------------------------------------------------------------------------------ surfaces
def test_y_bifurcation_closed_surface():
    net = y_net()
    res = pipeline.from_surface(net.surface(0.25), source="synthetic-y.stl")
    assert _check(res, net)


def test_loop_closed_surface():
    net = loop_net()
    res = pipeline.from_surface(net.surface(0.25), source="synthetic-loop.stl")
    assert _check(res, net, loops=1)


def _open(net, cut=1.0):
    ends, short = [], {}
    for name, pts, _, _ in net.vessels:
        cuts = [0.0, 0.0]
        for i, (p, q) in enumerate(((pts[0], pts[1]), (pts[-1], pts[-2]))):
            key = tuple(np.round(p, 6))
            if net.degree[key] == 1:
                ends.append((p, np.asarray(q, float) - np.asarray(p, float), cut))
                cuts[i] = cut
        short[name] = tuple(cuts)
    return ends, short


def test_trifurcation_open_surface():
    net = tri_net()
    ends, short = _open(net)
    res = pipeline.from_surface(net.surface(0.25, open_ends=ends), source="synthetic-tri.stl")
    assert _check(res, net, ends_shortened=short)


def test_loop_open_surface():
    net = loop_net()
    ends, short = _open(net)
    res = pipeline.from_surface(net.surface(0.25, open_ends=ends), source="synthetic-loop-open.stl")
    assert _check(res, net, ends_shortened=short, loops=1)


def test_tapered_tube_open_surface():
    net = taper_net()
    ends, short = _open(net)
    res = pipeline.from_surface(net.surface(0.25, open_ends=ends), source="synthetic-taper.stl")
    m = _check(res, net, ends_shortened=short, plausible=False)  # r 2 -> 1: on the QC's factor-2 threshold
    assert m["tube"].taper_k_per_cm == pytest.approx(net.tubes[0].k_per_cm, rel=0.10)


def test_deterministic():
    net = y_net()
    lm = net.labelmap()
    a = pipeline.from_labelmap(lm)
    b = pipeline.from_labelmap(lm)
    fields = lambda vs: [{k: (x.tolist() if isinstance(x, np.ndarray) else x) for k, x in vars(v).items()}  # noqa: E731
                         for v in vs]
    assert fields(a.vessels) == fields(b.vessels)
    assert a.nodes == b.nodes


# ------------------------------------------------------------------------------------------ radius QC
def _topcow_labelmap(net, labels):
    """The net's label map with TopCoW ids: each voxel takes the label of the nearest vessel
    (`labels`: vessel name -> TopCoW id)."""
    lo, n, P = net.grid(net.spacing)
    inside = net.sdf(P) < 0
    per = np.stack([Net([v], spacing=net.spacing).sdf(P) for v in net.vessels])
    ids = np.array([labels[v[0]] for v in net.vessels])
    lab = np.where(inside, ids[np.argmin(per, axis=0)], 0).astype(np.int32)
    return LabelMap(labels=lab, spacing=np.full(3, net.spacing), origin=lo, direction=np.eye(3),
                    source="synthetic-topcow", topcow=True)


def test_radius_qc_flags_a_wide_communicating_artery():
    """An H: two ACAs (r 1.0 mm) joined by a 10 mm AComm of r 1.6 mm, wider than every vessel it joins
    and than its parent: the AComm, and only the AComm, is flagged."""
    J1, J2 = (-5.0, 0.0, 0.0), (5.0, 0.0, 0.0)
    net = Net([("R-A1", [(-5, 0, -20), J1], 1.0, 1.0), ("R-A2", [J1, (-5, 0, 20)], 1.0, 1.0),
               ("AComm", [J1, J2], 1.6, 1.6),
               ("L-A1", [(5, 0, -20), J2], 1.0, 1.0), ("L-A2", [J2, (5, 0, 20)], 1.0, 1.0)], spacing=0.2)
    lm = _topcow_labelmap(net, {"R-A1": 11, "R-A2": 11, "AComm": 10, "L-A1": 12, "L-A2": 12})
    with pytest.warns(UserWarning, match="implausible radius"):
        res = pipeline.from_labelmap(lm)
    assert len(res.vessels) == 5
    flags = {v.label + ("" if v.label == "AComm" else f":{v.name}"): v.qc_flags for v in res.vessels}
    acomm = next(v for v in res.vessels if v.label == "AComm")
    assert acomm.r_median_mm == pytest.approx(1.6, rel=0.05)
    assert set(acomm.qc_flags.split(";")) == {"comm_wider", "above_parent"}, flags
    assert all(v.qc_flags == "" for v in res.vessels if v is not acomm), flags


def test_radius_qc_median_replaces_an_implausible_taper():
    """A 40 mm tube tapering from 2.4 to 0.8 mm (a factor 3): flagged taper_2x and profile_2x; with
    `implausible_radius: median` it gets its median radius, r(L/2) = sqrt(2.4 * 0.8) = 1.386 mm (the
    measured part is symmetric: one radius off each closed end), and no taper."""
    net = Net([("tube", [(0, 0, 0), (0, 0, 40)], 2.4, 0.8)], spacing=0.2)
    with pytest.warns(UserWarning, match="replaced by their median radius"):
        res = pipeline.from_labelmap(net.labelmap(), cfg={"implausible_radius": "median"})
    (v,) = res.vessels
    assert v.qc_flags == "taper_2x;profile_2x;radius_median"
    assert v.r_proximal_mm == v.r_distal_mm == v.r_median_mm
    assert v.r_median_mm == pytest.approx(math.sqrt(2.4 * 0.8), rel=0.05)
    assert v.taper_k_per_cm == 0.0
    assert any("V1 [taper_2x, profile_2x]" in w for w in res.warnings)
