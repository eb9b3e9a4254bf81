"""A picture of a result folder's time series in ParaView itself: what a user sees opening network_series.pvd.

    xvfb-run -a pvbatch tools/paraview_view.py SIM_DIR OUT_PREFIX [--times 0.12 0.40]

Runs in ParaView's own Python (pvbatch; Debian's ParaView 5.11 needs an X display, hence xvfb-run), so it
imports nothing of cow_pipeline. It reads SIM_DIR/network_series.pvd with ParaView's PVDReader, draws each
vessel as a tube of its undeformed radius (`radius_mm`) coloured by the pressure `p_mmHg` at each time
asked (s, the nearest stored time), and saves OUT_PREFIX_t<ms>.png; it prints the number of time steps and,
per picture, the time and the range of p_mmHg over the points.
"""

import argparse
import os

from paraview.simple import (ColorBy, GetActiveViewOrCreate, GetColorTransferFunction, GetParaViewVersion,  # noqa
                             GetScalarBar, PVDReader, Render, ResetCamera, SaveScreenshot, Show, Text, Tube,
                             UpdatePipeline)
from paraview import servermanager


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sim_dir")
    ap.add_argument("out_prefix")
    ap.add_argument("--times", type=float, nargs="+", default=[0.12, 0.40])
    args = ap.parse_args()
    reader = PVDReader(FileName=os.path.join(args.sim_dir, "network_series.pvd"))
    times = list(reader.TimestepValues)
    v = GetParaViewVersion()
    version = f"{v.major}.{v.minor}"
    print(f"ParaView {version}: {len(times)} time steps, {times[0]:.4g} to {times[-1]:.4g} s")
    tube = Tube(Input=reader)
    tube.Scalars = ["POINTS", "radius_mm"]
    tube.VaryRadius = "By Absolute Scalar"
    tube.RadiusFactor = 1.0
    tube.NumberofSides = 16
    view = GetActiveViewOrCreate("RenderView")
    view.ViewSize = [1200, 800]
    view.OrientationAxesVisibility = 0
    shown = Show(tube, view)
    ColorBy(shown, ("POINTS", "p_mmHg"))
    lut = GetColorTransferFunction("p_mmHg")
    lut.ApplyPreset("Viridis (matplotlib)", True)
    bar = GetScalarBar(lut, view)
    bar.Title, bar.ComponentTitle, bar.Visibility = "p [mmHg]", "", 1
    # LPS mm seen from the patient's feet (superior out of the screen), anterior up
    view.CameraPosition, view.CameraFocalPoint, view.CameraViewUp = [0, 0, -1], [0, 0, 0], [0, -1, 0]
    ResetCamera(view)
    label = Text()
    Show(label, view).FontSize = 14
    for want in args.times:
        t = min(times, key=lambda s: abs(s - want))
        view.ViewTime = t
        UpdatePipeline(time=t, proxy=reader)
        p = servermanager.Fetch(reader).GetPointData().GetArray("p_mmHg").GetRange()
        lut.RescaleTransferFunction(p[0], p[1])
        folder = os.path.basename(os.path.normpath(args.sim_dir))
        label.Text = f"ParaView {version}: {folder}/network_series.pvd, t = {t:.3f} s"
        Render(view)
        out = f"{args.out_prefix}_t{round(t * 1000):04d}.png"
        SaveScreenshot(out, view, ImageResolution=[1200, 800])
        print(f"t = {t:.4f} s: p_mmHg {p[0]:.2f} to {p[1]:.2f}; wrote {out}")


if __name__ == "__main__":
    main()
