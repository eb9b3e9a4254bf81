"""Seconds per stage of the geometry stage (issue 3 target: under 10 s per input on this machine).

    python benchmarks/geometry_speed.py [--repeat N]

Inputs: the TopCoW CT and MR ROI label maps (topcow_ct_roi_003, topcow_mr_roi_003, TopCoW challenge,
Yang et al. 2023; the MR map is in three separate systems) and the VMTK carotid surface with open ends (vmtk/vmtk-test-data), both from tests/data/geometry/. Stages:
read, surface (label map -> surface, checks), endpoints, centerlines (VMTK, loop closure), network
(branch splitting, labels, sections, taper fit), and the whole run_geometry including writing
network.json, vessels.csv and the QC render (which runs in its own process).
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "geometry"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per input; the fastest is reported")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    from cow_pipeline.geometry import pipeline, run_geometry
    from cow_pipeline.io.labelmap import read_labelmap
    from cow_pipeline.io.surface import read_surface

    cases = [
        ("topcow_ct_roi_003 (label map)", DATA / "topcow_ct_roi_003.nii.gz",
         lambda p: pipeline.from_labelmap(read_labelmap(p))),
        ("topcow_mr_roi_003 (3 systems)", DATA / "topcow_mr_roi_003.nii.gz",
         lambda p: pipeline.from_labelmap(read_labelmap(p))),
        ("VMTK carotid (open surface)", DATA / "aorta-surface-open-ends.stl",
         lambda p: pipeline.from_surface(read_surface(p), source=str(p))),
    ]
    print(f"{'input':32s} {'read':>6s} {'surface':>8s} {'endpts':>7s} {'vmtk':>7s} {'network':>8s} "
          f"{'stage':>7s} {'run_geometry':>13s}  vessels")
    for name, path, fn in cases:
        best = None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            if path.name.endswith(".nii.gz"):
                read_labelmap(path)
            else:
                read_surface(path)
            t_read = time.perf_counter() - t0
            res = fn(path)
            t = dict(res.timings)
            with tempfile.TemporaryDirectory() as td:
                t1 = time.perf_counter()
                run_geometry(path, Path(td) / "geometry")
                t["run"] = time.perf_counter() - t1
            t["read"] = t_read
            if best is None or t["run"] < best[0]["run"]:
                best = (t, len(res.vessels))
        t, nv = best
        print(f"{name:32s} {t['read']:6.2f} {t.get('surface', 0):8.2f} {t.get('endpoints', 0):7.2f} "
              f"{t.get('centerlines', 0):7.2f} {t.get('network', 0):8.2f} {t['total']:7.2f} {t['run']:13.2f}  {nv}")


if __name__ == "__main__":
    main()
