"""The QC render process: centerlines over the translucent surface, coloured by vessel, with names
(pyvista, off-screen).

Run as a script by its path (``python qc_render.py IN.npz OUT.png``, geometry/qc.py), so that a
graphics driver failure cannot take the geometry stage down, and imported by qc.py for the colours.
It imports only numpy (and pyvista when drawing), never the package: the render process starts in a
fraction of the stage's own import time.
"""

from __future__ import annotations

import sys

if __name__ == "__main__":  # run by its path: its folder (the package's modules) must not shadow top-level ones
    sys.path.pop(0)

import numpy as np  # noqa: E402

# matplotlib's "tab20" colours, one per vessel in every QC drawing; written out so that the pyvista
# render process need not import matplotlib (0.4 s) for them
VESSEL_COLOURS = ("#1f77b4", "#aec7e8", "#ff7f0e", "#ffbb78", "#2ca02c", "#98df8a", "#d62728", "#ff9896",
                  "#9467bd", "#c5b0d5", "#8c564b", "#c49c94", "#e377c2", "#f7b6d2", "#7f7f7f", "#c7c7c7",
                  "#bcbd22", "#dbdb8d", "#17becf", "#9edae5")


def draw(npz_path: str, png_path: str) -> None:
    """Render the centerlines (arrays v0, v1, ... with their `names`) over the surface (surf_pts,
    surf_tri) of npz_path, viewed from above (LPS: superior, anterior up), to png_path."""
    import pyvista as pv  # deferred: pyvista (VTK rendering) is imported only in the render subprocess

    pv.OFF_SCREEN = True
    d = np.load(npz_path)
    names = list(d["names"])
    pl = pv.Plotter(off_screen=True, window_size=(1200, 900))
    pl.set_background("white")
    if "surf_pts" in d:
        tri = d["surf_tri"]
        faces = np.column_stack([np.full(len(tri), 3), tri]).ravel()
        pl.add_mesh(pv.PolyData(d["surf_pts"], faces), color="lightgray", opacity=0.25)
    label_pts, label_txt = [], []
    for i, name in enumerate(names):
        xyz = d[f"v{i}"]
        if len(xyz) < 2:
            continue
        line = pv.lines_from_points(xyz)
        pl.add_mesh(line, color=VESSEL_COLOURS[i % 20], line_width=5)
        label_pts.append(xyz[len(xyz) // 2])
        label_txt.append(str(name))
    if label_pts:
        pl.add_point_labels(np.array(label_pts), label_txt, font_size=14, point_size=1, shape_opacity=0.6,
                            always_visible=True)
    # LPS: view from above (superior), anterior up
    pl.view_xy()
    pl.camera.up = (0, -1, 0)
    pl.reset_camera()
    pl.screenshot(png_path)
    pl.close()


if __name__ == "__main__":
    draw(sys.argv[1], sys.argv[2])
