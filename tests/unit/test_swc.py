"""SWC input (io/swc.py, geometry/swc.py): synthetic trees with known topology, lengths and radii.

Every expected number is the construction's own: straight segments of known length, radii written
into the file, a taper r(x) = r_p exp(-k x) (thesis eq. 2.11) rounded to 0.31 mm steps as BraVa's
BG0003 is, and a small circle-of-Willis tree whose territories are placed at their anatomical
positions (ACA anterior-superior-medial, MCA lateral, PCA posterior) in a right-handed frame.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import warnings

import numpy as np
import pytest

from cow_pipeline.errors import InputError
from cow_pipeline.geometry import extract, radius_qc, run_geometry
from cow_pipeline.geometry.records import MeasuredVessel
from cow_pipeline.geometry.swc import fit_taper, from_swc, radius_step
from cow_pipeline.io.network_json import read_network
from cow_pipeline.io.swc import read_swc

Q = 0.31  # BraVa's radius step (BG0003): half its 0.62 mm voxel


class Tree:
    """An SWC file under construction: `line(...)` appends points along a straight segment."""

    def __init__(self):
        self.rows = []  # (id, type, x, y, z, r, parent)

    def point(self, xyz, r, parent, code=0):
        i = len(self.rows) + 1
        self.rows.append((i, code, *map(float, xyz), float(r), parent))
        return i

    def line(self, start_id, end_xyz, n, r, code=0, *, dup=False):
        """n segments from the point start_id to end_xyz; r: a number or a function of the arc length
        from the start. dup: begin with a copy of the start point (BraVa's raw export)."""
        a = np.array(self.rows[start_id - 1][2:5])
        b = np.asarray(end_xyz, float)
        rf = r if callable(r) else (lambda s: r)
        last = start_id
        if dup:
            last = self.point(a, rf(0.0), last, code)
        for k in range(1, n + 1):
            p = a + (b - a) * k / n
            last = self.point(p, rf(float(np.linalg.norm(p - a))), last, code)
        return last

    def write(self, path):
        path.write_text("# synthetic tree\n" + "".join(
            f"{i} {t} {x:.6f} {y:.6f} {z:.6f} {r:.6f} {p}\n" for i, t, x, y, z, r, p in self.rows))
        return path


def _y_tree(dup=False):
    """A trunk of 40 mm (r 2.0) from the root up to a branch point, two children of 30 mm (r 1.3)."""
    t = Tree()
    root = t.point((0.0, 0.0, 0.0), 2.0, -1)
    b = t.line(root, (0.0, 0.0, 40.0), 20, 2.0)
    t.line(b, (30.0, 0.0, 40.0), 15, 1.3, dup=dup)
    t.line(b, (0.0, 30.0, 40.0), 15, 1.3, dup=dup)
    return t


def _quiet(fn, *a, **k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*a, **k)


def _by_length(res):
    return sorted(res.vessels, key=lambda v: -v.length_mm)


@pytest.mark.parametrize("dup", [False, True], ids=["standard", "duplicated-branch-points"])
def test_y_tree_gives_exactly_that_network(tmp_path, dup):
    tree = read_swc(_y_tree(dup).write(tmp_path / "y.swc"))
    assert radius_step(tree.radius, tree.xyz) == 0.0  # continuous radii: the QC as for segmentations
    res = _quiet(from_swc, tree)
    kinds = sorted(n.kind for n in res.nodes)
    assert kinds == ["inlet", "junction", "outlet", "outlet"]
    trunk, c1, c2 = _by_length(res)
    assert trunk.length_mm == pytest.approx(40.0, abs=1e-9)
    assert c1.length_mm == pytest.approx(30.0, abs=1e-9) and c2.length_mm == pytest.approx(30.0, abs=1e-9)
    inlet = next(n.id for n in res.nodes if n.kind == "inlet")
    assert trunk.from_node == inlet and c1.from_node == c2.from_node == trunk.to_node  # oriented from the inlet
    assert np.allclose(res.nodes[0].xyz_mm, [0, 0, 0])
    for v, r in ((trunk, 2.0), (c1, 1.3), (c2, 1.3)):
        assert v.r_proximal_mm == pytest.approx(r, rel=1e-9) and v.r_distal_mm == pytest.approx(r, rel=1e-9)
        assert v.taper_k_per_cm == 0.0 and v.qc_flags == ""
        assert len(v.centerline_mm) == len({tuple(p) for p in np.round(v.centerline_mm, 9)})  # no duplicated point left
    assert len({v.name for v in res.vessels}) == 3


def test_root_inside_a_trunk_is_no_node(tmp_path):
    """BraVa's roots lie inside the ICA (two children: a short run down to the inflow end and the rest
    of the tree): the ICA is one vessel through the root, its lower end the inlet."""
    t = Tree()
    root = t.point((0.0, 0.0, 10.0), 2.0, -1)
    t.line(root, (0.0, 0.0, 0.0), 5, 2.0, dup=True)  # down to the inflow end, starting with a copy (BG0002)
    b = t.line(root, (0.0, 0.0, 40.0), 15, 2.0, dup=True)
    t.line(b, (25.0, 0.0, 40.0), 10, 1.3)
    t.line(b, (0.0, 25.0, 40.0), 10, 1.3)
    res = _quiet(from_swc, read_swc(t.write(tmp_path / "r.swc")))
    assert len(res.vessels) == 3
    trunk = _by_length(res)[0]
    assert trunk.length_mm == pytest.approx(40.0, abs=1e-9)
    inlet = next(n for n in res.nodes if n.kind == "inlet")
    assert np.allclose(inlet.xyz_mm, [0, 0, 0]) and trunk.from_node == inlet.id


def test_quantised_exponential_taper_is_recovered(tmp_path):
    """r(x) = 2.0 exp(-k x), k = ln 2 / 40 mm (2 -> 1 mm over 40 mm, 0.1733 /cm), one point per mm,
    rounded to 0.31 mm steps: the profile is a staircase of four steps (1.86, 1.55, 1.24, 0.93 mm; its
    first point is 7 % below r_p), a per-point profile jumps by up to 1.24 / 0.93 = 1.33, and the fit
    must not follow it.

    Tolerance: three standard errors of a least-squares line when the rounding errors are uniform on
    +-q/2 (standard deviation q / sqrt 12, in r): the value at x = 0 has sd 2 sigma / sqrt n, the slope
    sigma sqrt(12 / n) / L, i.e. sd(k) = that / (mean r)."""
    rp, L, n = 2.0, 40.0, 40
    k = math.log(2.0) / L
    t = Tree()
    rounded = lambda s: Q * round(rp * math.exp(-k * s) / Q)  # noqa: E731
    root = t.point((0, 0, 0), rounded(0.0), -1)
    t.line(root, (0.0, 0.0, L), n, rounded)
    tree = read_swc(t.write(tmp_path / "taper.swc"))
    assert radius_step(tree.radius, tree.xyz) == pytest.approx(Q)
    assert sorted(set(np.round(tree.radius, 6))) == [0.93, 1.24, 1.55, 1.86]  # the staircase
    res = _quiet(from_swc, tree)
    (v,) = res.vessels
    sigma = Q / math.sqrt(12.0)
    npts = n + 1
    tol_rp = 3 * 2 * sigma / math.sqrt(npts)
    r_mean = rp * (1 - math.exp(-k * L)) / (k * L)
    tol_k = 3 * sigma * math.sqrt(12.0 / npts) / L / r_mean
    assert v.r_proximal_mm == pytest.approx(rp, abs=tol_rp)
    assert v.taper_k_per_cm / 10.0 == pytest.approx(k, abs=tol_k)
    assert v.r_distal_mm == pytest.approx(rp * math.exp(-k * L), abs=tol_rp)
    assert v.qc_flags == ""


def test_fit_without_rounding_is_exact():
    x = np.linspace(0.0, 50.0, 26)
    r = 1.8 * np.exp(-0.012 * x)
    f = fit_taper(x, r, 50.0)
    assert f.kind == "fit"
    assert f.r_proximal_mm == pytest.approx(1.8, rel=1e-9) and f.k_per_mm == pytest.approx(0.012, rel=1e-9)


def test_alternating_steps_are_no_taper():
    """Radii that flip between two steps (0.62, 0.31) in blocks, as along many BraVa vessels: every value
    is within q/2 of 0.465 mm, so the data do not resolve a taper (a least-squares line through
    [0.62, 0.62, 0.31, 0.31, 0.31, 0.31, 0.62] falls to 0.20 mm, below the lowest step); the fit gives
    k = 0 and 0.465 mm."""
    x = np.array([1.0, 4.0, 7.0, 10.0, 13.0, 16.0, 19.0])
    r = np.array([0.62, 0.62, 0.31, 0.31, 0.31, 0.31, 0.62])
    assert fit_taper(x, r, 20.0).r_distal_mm < 0.31  # without the rounding: a taper below the lowest step
    f = fit_taper(x, r, 20.0, resolution_mm=Q)
    assert f.k_per_mm == 0.0 and f.kind == "constant"
    assert f.r_proximal_mm == pytest.approx(0.465)  # the one radius both steps allow


def _chain(t, start, end_xyz, length_step, r, code=0):
    n = max(2, int(round(np.linalg.norm(np.asarray(end_xyz) - np.array(t.rows[start - 1][2:5])) / length_step)))
    return t.line(start, end_xyz, n, r, code)


#: code -> territory of the synthetic circle (a permutation, so nothing follows from the numbers)
CODES = {5: "R-MCA", 2: "L-MCA", 7: "R-ACA", 3: "L-ACA", 4: "R-PCA", 6: "L-PCA"}


def _cow_tree(transform=lambda p: p):
    """A circle-of-Willis tree in RAS mm (x right, y anterior, z superior), given to `transform`.
    Root at the R-ICA's lower end; the L-ICA and the basilar end as leaves; the tree is cut open at
    the anterior communicating artery. MCA 110-120 mm per side, ACA 80, PCA 67 (Wright 2013: MCA longest)."""
    code = {v: k for k, v in CODES.items()}
    t = Tree()
    T = lambda p: transform(np.asarray(p, float))  # noqa: E731

    def seg(start, end, r, c=0, step=2.0):
        return _chain(t, start, T(end), step, r, c)

    root = t.point(T((15, 5, -60)), 2.0, -1)
    jr = seg(root, (15, 5, 0), 2.0)
    m1 = seg(jr, (45, 5, 5), 1.2, code["R-MCA"])
    seg(m1, (80, 25, 30), 0.9, code["R-MCA"])
    seg(m1, (80, -25, 30), 0.9, code["R-MCA"])
    seg(jr, (5, 60, 50), 1.0, code["R-ACA"])
    jpr = seg(jr, (10, -15, 0), 0.7)  # R-PComm
    seg(jpr, (20, -80, 10), 1.0, code["R-PCA"])
    top = seg(jpr, (0, -15, 0), 1.0)  # R-P1 to the basilar top
    seg(top, (0, -15, -50), 1.5)  # basilar, down to its inflow end
    jpl = seg(top, (-10, -15, 0), 1.0)  # L-P1
    seg(jpl, (-20, -80, 10), 1.0, code["L-PCA"])
    jl = seg(jpl, (-15, 5, 0), 0.7)  # L-PComm
    seg(jl, (-15, 5, -60), 2.0)  # L-ICA, down to its inflow end
    m1l = seg(jl, (-45, 5, 5), 1.2, code["L-MCA"])
    seg(m1l, (-80, 25, 30), 0.9, code["L-MCA"])
    seg(m1l, (-80, -25, 30), 0.9, code["L-MCA"])
    seg(jl, (-5, 60, 50), 1.0, code["L-ACA"])
    return t


def _labels_at(res, transform=lambda p: p):
    """label of the vessel through each anatomical end point (RAS)."""
    out = {}
    for name, p in {"R-MCA": (80, 25, 30), "L-MCA": (-80, 25, 30), "R-ACA": (5, 60, 50), "L-ACA": (-5, 60, 50),
                    "R-PCA": (20, -80, 10), "L-PCA": (-20, -80, 10), "R-ICA": (15, 5, -60), "L-ICA": (-15, 5, -60),
                    "BA": (0, -15, -50)}.items():
        q = transform(np.asarray(p, float))
        v = min(res.vessels, key=lambda v: float(np.min(np.linalg.norm(v.centerline_mm - q, axis=1))))
        out[name] = v.label
    return out


BRAVA_FRAME = lambda p: np.array([p[0], p[2], -p[1]]) + 100.0  # noqa: E731  (x right, y superior, z posterior)
MIRROR = lambda p: np.array([-p[0], p[1], p[2]])  # noqa: E731


@pytest.mark.parametrize("frame", ["RAS", "BraVa"])
def test_territories_inlets_and_labels_from_the_coordinates(tmp_path, frame):
    tf = BRAVA_FRAME if frame == "BraVa" else (lambda p: p)
    res = _quiet(from_swc, read_swc(_cow_tree(tf).write(tmp_path / "cow.swc")))
    assert {r["code"]: r["territory"] for r in res.info["territory_codes"]} == CODES
    assert _labels_at(res, tf) == {k: k for k in ("R-MCA", "L-MCA", "R-ACA", "L-ACA", "R-PCA", "L-PCA", "R-ICA",
                                                   "L-ICA", "BA")}
    inlets = [n for n in res.nodes if n.kind == "inlet"]
    assert len(inlets) == 3
    assert sorted(i["label"] for i in res.info["inlets"]) == ["BA", "L-ICA", "R-ICA"]
    # the two comm arteries and the P1s are "CoW"; names are unique and numbered per label
    assert sum(v.label == "CoW" for v in res.vessels) == 4  # the two PComms and the two P1s
    names = [v.name for v in res.vessels]
    assert len(set(names)) == len(names) and "R-ICA" in names and "R-MCA-1" in names
    for v in res.vessels:
        assert v.territory == (v.label if v.label in CODES.values() else "")
    assert np.allclose(res.info["frame"]["right"], tf(np.array([1.0, 0, 0])) - tf(np.zeros(3)), atol=0.15)


def test_mirrored_file_swaps_the_sides(tmp_path):
    """Left and right come from the frame's handedness (right = anterior x superior): a mirrored file
    (x -> -x, a left-handed frame) gives every code the other side's name."""
    res = _quiet(from_swc, read_swc(_cow_tree(MIRROR).write(tmp_path / "m.swc")))
    got = {r["code"]: r["territory"] for r in res.info["territory_codes"]}
    swap = {t: ("L" if t[0] == "R" else "R") + t[1:] for t in CODES.values()}
    assert got == {c: swap[t] for c, t in CODES.items()}


def test_inlet_points_are_all_honoured(tmp_path):
    t = _cow_tree()
    path = t.write(tmp_path / "cow.swc")
    pts = [[15, 5, -59], [0, -15, -49], [-15, 5, -58]]
    res = _quiet(from_swc, read_swc(path), cfg={"inlets": pts})
    got = sorted(tuple(n.xyz_mm) for n in res.nodes if n.kind == "inlet")
    assert got == sorted([(15.0, 5.0, -60.0), (0.0, -15.0, -50.0), (-15.0, 5.0, -60.0)])
    # four given points give four inlets (one at an MCA end)
    res4 = _quiet(from_swc, read_swc(path), cfg={"inlets": pts + [[80, 25, 30]]})
    assert sum(n.kind == "inlet" for n in res4.nodes) == 4
    with pytest.raises(InputError, match=r"inlets\[1\]"):
        from_swc(read_swc(path), cfg={"inlets": [[15, 5, -59], [15, 5, -61]]})  # both nearest one end
    res2 = _quiet(from_swc, read_swc(path), cfg={"inlets": ["R-ICA", "BA"]})
    assert sorted(i["label"] for i in res2.info["inlets"]) == ["BA", "R-ICA"]
    with pytest.raises(InputError, match="R-VA"):
        from_swc(read_swc(path), cfg={"inlets": ["R-VA"]})


def _parent_child(tmp_path, r_parent, r_child):
    """A 30 mm parent and two 30 mm children (one point per mm), radii on 0.31 mm steps (the second
    child has the smallest, 0.31 mm)."""
    t = Tree()
    root = t.point((0, 0, 0), r_parent, -1)
    b = t.line(root, (0.0, 0.0, 30.0), 30, r_parent)
    t.line(b, (30.0, 0.0, 30.0), 30, r_child)
    t.line(b, (0.0, 30.0, 30.0), 30, Q)
    return _quiet(from_swc, read_swc(t.write(tmp_path / "pc.swc")))


def test_qc_fires_on_a_child_three_times_its_parent(tmp_path):
    """A child of 1.86 mm under a 0.62 mm parent (both on the 0.31 mm steps): wider than the parent
    whatever the rounding (1.86 - q/2 > 1.1 (0.62 + q/2)): above_parent. Equal steps: no flag."""
    res = _parent_child(tmp_path, 0.62, 1.86)
    assert res.info["radius_step_mm"] == pytest.approx(Q)
    flagged = {v.name: v.qc_flags for v in res.vessels if v.qc_flags}
    assert list(flagged.values()) == ["above_parent"]
    assert next(v for v in res.vessels if v.qc_flags).r_median_mm == pytest.approx(1.86)
    assert _parent_child(tmp_path, 0.62, 0.62).vessels[0].qc_flags == ""


def test_qc_taper_resolution(tmp_path):
    """2.48 -> 0.62 mm (a factor 4) over 40 mm on 0.31 mm steps is a proven taper above 2: taper_2x;
    the resolution-free comparison of radius_qc is unchanged for continuous radii."""
    t = Tree()
    root = t.point((0, 0, 0), 2.48, -1)  # 8 steps
    k = math.log(4.0) / 40.0
    t.line(root, (0.0, 0.0, 40.0), 40, lambda s: Q * round(2.48 * math.exp(-k * s) / Q))
    (v,) = _quiet(from_swc, read_swc(t.write(tmp_path / "t4.swc"))).vessels
    assert "taper_2x" in v.qc_flags
    plain = [MeasuredVessel(name="a", from_node="n1", to_node="n2", r_proximal_mm=1.0, r_distal_mm=0.45,
                            length_mm=10, taper_k_per_cm=0.8, r_median_mm=0.7, r_mean_mm=0.7, tortuosity=0.0,
                            source="test", centerline_mm=np.zeros((2, 3)), radius_mm=np.array([1.0, 0.45]))]
    assert [c for c, _ in radius_qc.flags_of(plain)["a"]] == ["taper_2x"]
    assert "a" not in radius_qc.flags_of(plain, resolution_mm=0.31)


def test_network_json_and_csv(tmp_path):
    path = _cow_tree().write(tmp_path / "cow.swc")
    _quiet(run_geometry, path, tmp_path / "out", qc=False)
    net = read_network(tmp_path / "out" / "network.json")
    res = _quiet(from_swc, read_swc(path))
    by_name = {v.name: v for v in res.vessels}
    for v in net["vessels"]:
        cl = np.asarray(v["centerline_mm"])
        assert cl.shape == by_name[v["name"]].centerline_mm.shape
        assert np.allclose(cl, by_name[v["name"]].centerline_mm, atol=0.005 + 1e-9)
        assert v["territory"] == by_name[v["name"]].territory
    header = (tmp_path / "out" / "vessels.csv").read_text().splitlines()[0].split(",")
    assert "territory" in header and "centerline_mm" not in header
    assert net["frame"]["superior"] and net["units"]["coordinates"].startswith("SWC file frame")


@pytest.mark.slow  # the geometry CLI in a subprocess (6 s)
def test_cli_and_patient_yaml(tmp_path):
    path = _cow_tree().write(tmp_path / "cow.swc")
    (tmp_path / "patient.yaml").write_text("id: synth\ngeometry: cow.swc\ngeometry_options:\n"
                                           "  inlets: [[15, 5, -59], [-15, 5, -58]]\n")
    out = tmp_path / "geo"
    p = subprocess.run([sys.executable, "-m", "cow_pipeline", "geometry", str(path), "--out", str(out), "--patient",
                        str(tmp_path / "patient.yaml")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    net = json.loads((out / "network.json").read_text())
    assert sum(n["kind"] == "inlet" for n in net["nodes"]) == 2
    assert (out / "qc.png").stat().st_size > 10_000
    bad = tmp_path / "bad.swc"
    bad.write_text("1 0 0 0 0 1.0 -1\n2 0 0 0 1 1.0 7\n")
    p = subprocess.run([sys.executable, "-m", "cow_pipeline", "geometry", str(bad), "--out", str(tmp_path / "b")],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "Traceback" not in p.stderr and "line 2" in p.stderr
    assert not (tmp_path / "b" / "network.json").exists()


GOOD = ["1 0 0 0 0 1.0 -1", "2 0 0 0 1 1.0 1", "3 0 0 0 2 1.0 2"]


@pytest.mark.parametrize("lines, line, field, what", [
    (["1 0 0 0 0 1.0 -1", "2 0 0 0 1 1.0"], 2, "parent", "columns"),
    (["1 0 0 0 0 1.0 -1", "2 0 0 0 1 1.0 1 9"], 2, "parent", "columns"),
    (["1 0 0 0 0 1.0 -1", "2 0 zero 0 1 1.0 1"], 2, "x", "not a number"),
    (["1 0 0 0 0 1.0 -1", "2 0 0 0 1 1.0 1.5"], 2, "parent", "integer"),
    (["1 0 0 0 0 1.0 -1", "2 0 0 0 1 1.0 5"], 2, "parent", "not the id"),
    (["1 0 0 0 0 1.0 -1", "2 0 0 0 1 1.0 3", "3 0 0 0 2 1.0 2"], 2, "parent", "cycle"),
    (["1 0 0 0 0 1.0 2", "2 0 0 0 1 1.0 1"], 1, "parent", "no root"),
    (["1 0 0 0 0 1.0 -1", "2 0 0 0 1 1.0 -1"], 2, "parent", "2 roots"),
    (["1 0 0 0 0 1.0 -1", "2 0 0 0 1 0 1"], 2, "radius", "positive"),
    (["1 0 0 0 0 1.0 -1", "2 0 0 0 1 -0.3 1"], 2, "radius", "positive"),
    (["1 0 0 0 0 1.0 -1", "2 0 0 0 1 nan 1"], 2, "radius", "finite"),
    (["1 0 0 0 0 1.0 -1", "2 0 0 inf 1 1.0 1"], 2, "y", "finite"),
    (["1 0 0 0 0 1.0 -1", "1 0 0 0 1 1.0 1"], 2, "id", "used again"),
])
def test_bad_swc(tmp_path, lines, line, field, what):
    p = tmp_path / "bad.swc"
    p.write_text("# header comment\n" + "\n".join(lines) + "\n")
    with pytest.raises(InputError, match=what) as e:
        read_swc(p)
    assert e.value.source == str(p)
    # one comment line above: file line = list index + 2
    assert e.value.field == f"line {line + 1}: {field}"
    with pytest.raises(InputError):
        extract(p)


def test_comments_and_empty(tmp_path):
    p = tmp_path / "c.swc"
    p.write_text("# a\n\n" + "\n".join(GOOD[:1]) + "  # root\n" + "\n".join(GOOD[1:]) + "\n")
    t = read_swc(p)
    assert t.ids.tolist() == [1, 2, 3] and t.line.tolist() == [3, 4, 5]
    (tmp_path / "e.swc").write_text("# nothing\n")
    with pytest.raises(InputError, match="no points"):
        read_swc(tmp_path / "e.swc")


def test_a_widening_fit_is_no_taper():
    """BG0003 R-PCA-15's radii (0.31 / 0.62 mm steps over 17 mm) fit a widening 0.21 -> 0.77 mm; arteries
    narrow from branch to branch, so a widening from a few quantised radii is the rounding's: constant, its
    radius the samples' robust mean (between the two steps)."""
    x = np.linspace(1.0, 16.0, 10)
    r = np.array([0.31, 0.694, 0.31, 0.31, 0.31, 0.62, 0.31, 0.62, 0.62, 0.62])
    f = fit_taper(x, r, 17.0, resolution_mm=Q)
    assert f.kind == "constant" and f.k_per_mm == 0.0
    assert 0.31 < f.r_proximal_mm == f.r_distal_mm < 0.62
    # and a genuine narrowing of the same data mirrored is still fitted
    g = fit_taper(x, r[::-1], 17.0, resolution_mm=Q)
    assert g.kind == "fit" and g.k_per_mm > 0
