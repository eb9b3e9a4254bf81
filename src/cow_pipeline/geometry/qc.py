"""QC render: centerlines over the translucent surface, coloured by vessel, with names (pyvista, off-screen).

Rendering runs in its own subprocess (``python .../geometry/qc_render.py IN.npz OUT.png``, a script that
imports only numpy and pyvista, not the package) so that a graphics driver failure cannot take the
geometry stage down. If it fails, a plain matplotlib drawing
of the centerlines (top view, no surface) is written instead and the failure is a warning.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import networkx as nx
import numpy as np

from ..io.surface import points_array, triangles_array
from .qc_render import VESSEL_COLOURS

#: the render script, run by its path: it imports no module of the package (qc_render.py)
RENDER_SCRIPT = Path(__file__).with_name("qc_render.py")


def render_qc(surface, vessels, out_png, *, timeout_s: float = 120.0) -> str | None:
    """Write out_png; returns None on success or the reason it could not be drawn. vessels: the
    geometry stage's MeasuredVessel records (name, centerline_mm)."""
    out_png = Path(out_png)
    with tempfile.TemporaryDirectory() as td:
        npz = Path(td) / "qc.npz"
        arrays = {"names": np.array([v.name for v in vessels])}
        if surface is not None and surface.GetNumberOfPoints():
            arrays["surf_pts"] = points_array(surface)
            arrays["surf_tri"] = triangles_array(surface)
        for i, v in enumerate(vessels):
            arrays[f"v{i}"] = np.asarray(v.centerline_mm, float)
        np.savez(npz, **arrays)
        tmp_png = out_png.with_name(f".{out_png.name}.tmp.png")
        env = dict(os.environ)
        env.setdefault("PYVISTA_OFF_SCREEN", "true")
        cmd = [os.environ.get("COW_QC_PYTHON", sys.executable), str(RENDER_SCRIPT), str(npz), str(tmp_png)]
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, env=env)
        except subprocess.TimeoutExpired:
            return f"QC render timed out after {timeout_s:.0f} s" + _fallback(vessels, out_png)
        except OSError as exc:
            return f"QC render could not start ({exc})" + _fallback(vessels, out_png)
        if p.returncode != 0 or not tmp_png.exists():
            if tmp_png.exists():
                tmp_png.unlink()
            tail = (p.stderr or p.stdout).strip().splitlines()[-1:] or [f"exit status {p.returncode}"]
            why = f"QC render (pyvista) failed: {tail[0][:200]}"
            return why + _fallback(vessels, out_png)
        os.replace(tmp_png, out_png)
    return None


def network_schematic_png(net: dict, out_png) -> None:
    """qc.png for a network with no geometry (a vessel table): the graph itself, nodes placed by a
    force-directed layout (or their xyz_mm where known), each vessel drawn with a width proportional to
    its mean radius and labelled with its name, length and radii, inlets and outlets marked."""
    import matplotlib  # deferred: matplotlib takes half a second to import, only the QC figure needs it

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt  # deferred: as matplotlib

    g = nx.MultiGraph()
    kinds = {n["id"]: n.get("kind", "junction") for n in net["nodes"]}
    for n in net["nodes"]:
        g.add_node(n["id"])
    for v in net["vessels"]:
        g.add_edge(v["from"], v["to"], vessel=v)
    xyz = {n["id"]: n.get("xyz_mm") for n in net["nodes"]}
    if all(xyz[k] for k in g.nodes):
        pos = {k: (xyz[k][0], xyz[k][1]) for k in g.nodes}
    else:
        pos = nx.kamada_kawai_layout(nx.Graph(g)) if g.number_of_nodes() > 2 else nx.spring_layout(g, seed=1)
    fig, ax = plt.subplots(figsize=(8, 6), dpi=120)
    for i, (a, b, d) in enumerate(g.edges(data=True)):
        v = d["vessel"]
        r_mean = 0.5 * (float(v["r_proximal_mm"]) + float(v.get("r_distal_mm") or v["r_proximal_mm"]))
        (x0, y0), (x1, y1) = pos[a], pos[b]
        ax.plot([x0, x1], [y0, y1], color=VESSEL_COLOURS[i % 20], lw=2.0 + 3.0 * r_mean, solid_capstyle="round")
        ax.annotate(f"{v['name']}\n{float(v['length_mm']):.1f} mm, r {float(v['r_proximal_mm']):.2f}"
                    f"-{float(v.get('r_distal_mm') or v['r_proximal_mm']):.2f} mm",
                    ((x0 + x1) / 2, (y0 + y1) / 2), fontsize=7, ha="center", va="center",
                    bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="none", alpha=0.8))
    marker = {"inlet": ("v", "tab:red"), "outlet": ("o", "tab:blue"), "junction": ("s", "0.3")}
    for k in g.nodes:
        m, c = marker.get(kinds.get(k, "junction"), ("s", "0.3"))
        ax.plot(*pos[k], marker=m, color=c, ms=7)
    ax.set_title(f"{net.get('source', 'vessel table')}: {len(net['vessels'])} vessels "
                 "(no geometry: graph layout; width ~ radius; red inlets, blue outlets)", fontsize=9)
    ax.set_axis_off()
    tmp = Path(out_png).with_name(f".{Path(out_png).name}.tmp.png")
    fig.savefig(tmp, bbox_inches="tight")
    plt.close(fig)
    os.replace(tmp, out_png)


def _fallback(vessels, out_png) -> str:
    """matplotlib top view of the centerlines; returns a note for the warning."""
    try:
        import matplotlib  # deferred: matplotlib takes half a second to import, only the fallback needs it

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt  # deferred: as matplotlib

        fig, ax = plt.subplots(figsize=(8, 6), dpi=120)
        for i, v in enumerate(vessels):
            xyz = np.asarray(v.centerline_mm)
            ax.plot(xyz[:, 0], xyz[:, 1], color=VESSEL_COLOURS[i % 20], lw=2)
            m = xyz[len(xyz) // 2]
            ax.annotate(v.name, (m[0], m[1]), fontsize=8)
        ax.set_aspect("equal")
        ax.invert_yaxis()
        ax.set_xlabel("x (mm, LPS)")
        ax.set_ylabel("y (mm, LPS)")
        ax.set_title("centerlines (fallback drawing: 3-D render unavailable)")
        tmp = out_png.with_name(f".{out_png.name}.fallback.png")
        fig.savefig(tmp)
        plt.close(fig)
        os.replace(tmp, out_png)
        return "; wrote a plain matplotlib drawing instead"
    except Exception as exc:  # noqa: BLE001 - QC must never stop the stage
        return f"; the fallback drawing failed too ({exc})"
