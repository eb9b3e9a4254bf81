"""The render process of the report's network view: a result folder's network.vtp (io/vtk_network.py) as
tubes coloured by mean pressure, with the vessels' names (pyvista, off-screen through EGL).

Run as a script by its path (``python network_render.py network.vtp OUT.png``, report/figures.py,
network_pressure_figure), with VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow, so that a graphics driver
failure cannot take the report down. It imports only numpy and pyvista, never the package.
"""

from __future__ import annotations

import sys

if __name__ == "__main__":  # run by its path: its folder (the package's modules) must not shadow top-level ones
    sys.path.pop(0)

import numpy as np  # noqa: E402

TUBE_SCALE = 1.0  # tube radius = the vessel's radius_mm (mm): the drawing is to scale
SCHEMATIC_TUBE_MM = 1.5  # a schematic drawing (vessel table, z = 0) draws every vessel this thick [mm]


def draw(vtp_path: str, png_path: str) -> None:
    """Render vtp_path to png_path: tubes of the vessels' radius coloured by p_mean_mmHg (a colour bar in
    mmHg), each vessel's name at its middle (up to 60 vessels); LPS centerlines seen along their thinnest
    extent (`_view`), a schematic layout from the front of its plane."""
    import pyvista as pv  # deferred: pyvista (VTK rendering) is imported only in the render subprocess

    pv.OFF_SCREEN = True
    mesh = pv.read(vtp_path)
    if "to_lps_matrix" in mesh.field_data:  # an SWC tree in its file's frame: drawn in LPS
        mesh.points = mesh.points @ np.asarray(mesh.field_data["to_lps_matrix"], float).reshape(3, 3).T
    layout = str(mesh.field_data["layout"][0]) if "layout" in mesh.field_data else ""
    schematic = layout.startswith("schematic")
    names = [str(s) for s in mesh.field_data["vessel_names"]]
    if schematic:
        tubes = mesh.tube(radius=SCHEMATIC_TUBE_MM, n_sides=16)
    else:
        tubes = mesh.tube(scalars="radius_mm", absolute=True, radius_factor=TUBE_SCALE, n_sides=16)
    pl = pv.Plotter(off_screen=True, window_size=_window(tubes, mesh, schematic))
    pl.set_background("white")
    p_range = np.ptp(np.asarray(mesh.point_data["p_mean_mmHg"]))
    decimals = int(min(6, max(1, np.ceil(-np.log10(max(p_range, 1e-9) / 4.0)))))  # ticks that differ
    pl.add_mesh(tubes, scalars="p_mean_mmHg", cmap="viridis", smooth_shading=True,
                scalar_bar_args={"title": "mean pressure [mmHg]", "color": "black", "fmt": f"%.{decimals}f",
                                 "vertical": False, "position_x": 0.25, "position_y": 0.03, "width": 0.5,
                                 "title_font_size": 18, "label_font_size": 16})
    ids = np.asarray(mesh.point_data["vessel_id"])
    label_pts, label_txt = [], []
    for i, name in enumerate(names):
        pts = mesh.points[ids == i]
        if len(pts):
            label_pts.append(pts[len(pts) // 2])
            label_txt.append(name)
    if label_pts and len(label_pts) <= 60:  # more names than that cover the drawing
        pl.add_point_labels(np.array(label_pts), label_txt, font_size=14, point_size=1, shape_opacity=0.5,
                            always_visible=True, text_color="black")
    pl.add_text(_view(pl, mesh, schematic), font_size=10, color="black", position="upper_left")
    _fit(pl, tubes, mesh, schematic)
    pl.screenshot(png_path)
    pl.close()


WIDTH_PX = 1400
MARGIN_PX = (60, 60, 150, 50)  # left, right, bottom (the colour bar), top (the caption)


def _screen_axes(mesh, schematic: bool) -> tuple[int, int]:
    """The LPS axes across and up the picture in `_view`'s view."""
    return (0, 1) if schematic else {2: (0, 1), 1: (0, 2), 0: (1, 2)}[_thinnest(mesh)]


def _thinnest(mesh) -> int:
    """The LPS axis along which the network is thinnest: `_view` looks along it."""
    return int(np.argmin(np.ptp(np.asarray(mesh.points), axis=0)))


def _extent(tubes, mesh, schematic: bool) -> tuple[float, float]:
    """The drawing's width and height on the screen [mm]."""
    b = np.asarray(tubes.bounds).reshape(3, 2)
    across, up = _screen_axes(mesh, schematic)
    return max(float(np.ptp(b[across])), 1e-6), max(float(np.ptp(b[up])), 1e-6)


def _window(tubes, mesh, schematic: bool) -> tuple[int, int]:
    """A picture WIDTH_PX wide whose height follows the drawing's aspect (500 to 1100 px), so that a
    flat schematic is not a strip in a square of white."""
    w, h = _extent(tubes, mesh, schematic)
    inner = WIDTH_PX - MARGIN_PX[0] - MARGIN_PX[1]
    return WIDTH_PX, int(np.clip(inner * h / w + MARGIN_PX[2] + MARGIN_PX[3], 500, 1100))


def _fit(pl, tubes, mesh, schematic: bool) -> None:
    """Parallel projection with the drawing filling the picture inside the margins (a perspective camera's
    reset fits the bounding sphere and leaves a wide drawing small)."""
    pl.enable_parallel_projection()
    pl.reset_camera()
    w, h = _extent(tubes, mesh, schematic)
    width_px, height_px = pl.window_size
    inner_w = width_px - MARGIN_PX[0] - MARGIN_PX[1]
    inner_h = height_px - MARGIN_PX[2] - MARGIN_PX[3]
    mm_per_px = max(w / inner_w, h / inner_h)
    pl.camera.parallel_scale = 0.5 * height_px * mm_per_px  # half the picture's height [mm]
    # the colour bar below and the caption above: the drawing's centre goes to the inner area's centre
    shift_px = 0.5 * (MARGIN_PX[2] - MARGIN_PX[3])
    up = np.asarray(pl.camera.up, float)
    focal = np.asarray(pl.camera.focal_point, float) - up / np.linalg.norm(up) * shift_px * mm_per_px
    position = np.asarray(pl.camera.position, float) - up / np.linalg.norm(up) * shift_px * mm_per_px
    pl.camera.focal_point, pl.camera.position = tuple(focal), tuple(position)


def _view(pl, mesh, schematic: bool) -> str:
    """Look along the network's thinnest extent (LPS): from above (superior) for a flat circle of Willis,
    from the front for a network that runs up the neck; returns the caption of the view."""
    if schematic:
        pl.view_xy()
        return "schematic layout (no coordinates): x = path length from the inlet"
    thinnest = _thinnest(mesh)
    if thinnest == 2:
        pl.view_xy()
        pl.camera.up = (0, -1, 0)  # anterior (-P) up
        return "LPS mm, seen from above (anterior up, the patient's left on the left)"
    if thinnest == 1:
        pl.view_xz()
        pl.camera.up = (0, 0, 1)
        return "LPS mm, seen along the anterior-posterior axis (superior up)"
    pl.view_yz()
    pl.camera.up = (0, 0, 1)
    return "LPS mm, seen from the side (superior up)"


if __name__ == "__main__":
    draw(sys.argv[1], sys.argv[2])
