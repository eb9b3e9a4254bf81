"""Radii of the geometry stage with two versions of the package: per vessel, old vs new, relative difference.

    python tools/compare_sections.py [--old /work/main/src | --old-json old.json] [--new src] [--json out.json]
    PYTHONPATH=/work/main/src python tools/compare_sections.py --dump old.json   # radii of one version

Runs ``cow_pipeline.geometry.extract`` on the bundled patients whose geometry goes through the
cross-section sampler (the VMTK carotid surface, the TopCoW CT and MR label maps) once with each
source tree on PYTHONPATH, each in its own process, and prints for every vessel the mean radius
(r_mean_mm, over the measured part), the proximal and distal radii of the taper fit, and the largest
relative difference of the radius profile along the centerline (the section radius at every
centerline point). The centerlines come from VMTK and are the same in both runs, so the differences
are those of the cross-section method alone.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PATIENTS = ("vmtk_carotid_surface", "topcow_ct_roi_003", "topcow_mr_roi_003")
FIELDS = ("r_mean_mm", "r_proximal_mm", "r_distal_mm")


def _geometry_file(patient_dir: Path) -> Path:
    for line in (patient_dir / "patient.yaml").read_text().splitlines():
        if line.startswith("geometry:"):
            return patient_dir / line.split(":", 1)[1].strip()
    raise SystemExit(f"{patient_dir / 'patient.yaml'}: no 'geometry:' line")


def dump(out_json: Path) -> None:
    """Worker: run the geometry stage with the package on PYTHONPATH, write the radii as JSON."""
    import warnings

    import cow_pipeline
    from cow_pipeline.geometry import extract

    warnings.simplefilter("ignore")
    out = {"package": cow_pipeline.__file__, "patients": {}}
    for p in PATIENTS:
        d = ROOT / "data" / "patients" / p
        _, res = extract(_geometry_file(d), patient_yaml=d / "patient.yaml")
        out["patients"][p] = [
            {"name": v["name"], **{f: v[f] for f in FIELDS}, "profile": [float(r) for r in v["_r"]]}
            for v in res.vessels]
    out_json.write_text(json.dumps(out))


def _run(src: Path, out_json: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src))
    subprocess.run([sys.executable, __file__, "--dump", str(out_json)], env=env, check=True)
    return json.loads(out_json.read_text())


def _rel(a: float, b: float) -> float:
    return abs(b - a) / abs(a) if a else float("inf")


def compare(old: dict, new: dict) -> dict:
    """Print the table; return {patient: max relative difference of r_mean_mm and of the profiles}."""
    summary = {}
    for p in PATIENTS:
        vo, vn = old["patients"][p], new["patients"][p]
        print(f"\n== {p}: {len(vo)} vessels (old) / {len(vn)} (new)")
        if [v["name"] for v in vo] != [v["name"] for v in vn]:
            print("   the vessel lists differ; compared by name")
        by_name = {v["name"]: v for v in vn}
        print(f"   {'vessel':14s} {'r_mean old':>10s} {'new':>8s} {'rel':>8s}   {'r_prox rel':>10s} "
              f"{'r_dist rel':>10s} {'profile max rel':>15s}")
        worst_mean = worst_profile = 0.0
        for a in vo:
            b = by_name.get(a["name"])
            if b is None:
                print(f"   {a['name']:14s} missing in the new run")
                continue
            rel = {f: _rel(a[f], b[f]) for f in FIELDS}
            prof = max((_rel(x, y) for x, y in zip(a["profile"], b["profile"])), default=0.0)
            worst_mean, worst_profile = max(worst_mean, rel["r_mean_mm"]), max(worst_profile, prof)
            print(f"   {a['name']:14s} {a['r_mean_mm']:10.4f} {b['r_mean_mm']:8.4f} {100 * rel['r_mean_mm']:7.3f}%"
                  f"   {100 * rel['r_proximal_mm']:9.3f}% {100 * rel['r_distal_mm']:9.3f}% {100 * prof:14.3f}%")
        summary[p] = {"r_mean_max_rel": worst_mean, "profile_max_rel": worst_profile}
        print(f"   max relative difference: r_mean {100 * worst_mean:.3f} %, profile {100 * worst_profile:.3f} %")
    return summary


def _old_sections_module(old_src: Path):
    """The old sections.py loaded beside the new package (its relative imports resolve to the new io)."""
    import importlib.util

    path = old_src / "cow_pipeline" / "geometry" / "sections.py"
    spec = importlib.util.spec_from_file_location("cow_pipeline.geometry._old_sections", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _system_surfaces(res) -> list:
    """The surface of each system (res.surface appends them; a label map's pieces are separate)."""
    import vtk  # deferred: VTK takes a second to import

    conn = vtk.vtkPolyDataConnectivityFilter()
    conn.SetInputData(res.surface)
    conn.SetExtractionModeToAllRegions()
    conn.Update()
    n = conn.GetNumberOfExtractedRegions()
    if n == 1:
        return [res.surface]
    out = []
    for i in range(n):
        c = vtk.vtkPolyDataConnectivityFilter()
        c.SetInputData(res.surface)
        c.SetExtractionModeToSpecifiedRegions()
        c.AddSpecifiedRegion(i)
        c.Update()
        clean = vtk.vtkCleanPolyData()
        clean.SetInputConnection(c.GetOutputPort())
        clean.Update()
        out.append(clean.GetOutput())
    return out


def per_section(old_src: Path) -> None:
    """Every sampled section of every vessel with both samplers, on the same (new) centerlines:
    how many sections each finds, and the relative difference where both find one."""
    import warnings

    import numpy as np
    from scipy.spatial import cKDTree

    from cow_pipeline.geometry import extract
    from cow_pipeline.geometry import sections as new
    from cow_pipeline.io.surface import points_array

    old = _old_sections_module(old_src)
    warnings.simplefilter("ignore")
    for p in PATIENTS:
        d = ROOT / "data" / "patients" / p
        _, res = extract(_geometry_file(d), patient_yaml=d / "patient.yaml")
        # one sampler per system surface, as the pipeline has (the systems' surfaces are separate)
        surfaces = _system_surfaces(res)
        samplers = [(old.SectionSampler(x), new.SectionSampler(x)) for x in surfaces]
        trees = [cKDTree(points_array(x)) for x in surfaces]
        print(f"\n== {p}: sections (every 0.4 mm) old vs new on the same centerlines")
        print(f"   {'vessel':14s} {'n':>4s} {'both':>5s} {'old only':>8s} {'new only':>8s} {'median rel':>10s} "
              f"{'max rel':>8s} {'measured':>9s}  worst at s (mm): old, new r (mm)")
        for v in res.vessels:
            xyz, r_insc = v["_xyz"], v["_r_insc"]
            so, sn = samplers[int(np.argmin([t.query(xyz[len(xyz) // 2])[0] for t in trees]))]
            s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xyz, axis=0), axis=1))])
            k = np.searchsorted(s, np.linspace(0, s[-1], max(int(s[-1] / 0.4), 2) + 1)).clip(0, len(s) - 1)
            win = max(1, int(round(0.5 * np.median(r_insc) / max(s[-1] / max(len(s) - 1, 1), 1e-9))))
            ro, rn = [], []
            for i in k:
                t = xyz[min(i + win, len(xyz) - 1)] - xyz[max(i - win, 0)]
                g = max(float(r_insc[i]), 1e-3)
                ro.append(so.radius(xyz[i], t, g))
                rn.append(sn.radius(xyz[i], t, g))
            ro, rn = np.array(ro), np.array(rn)
            both = np.isfinite(ro) & np.isfinite(rn)
            rel = np.abs(rn[both] - ro[both]) / ro[both]
            worst = ""
            if both.any():
                j = np.flatnonzero(both)[np.argmax(rel)]
                worst = f"{s[k[j]]:6.1f}: {ro[j]:.3f}, {rn[j]:.3f}"
            # the measured part (outside the junction regions): what r_mean and the taper fit use
            trim_a, trim_b = v["_trim_mm"]
            inside = (s[k][both] >= trim_a) & (s[k][both] <= s[-1] - trim_b)
            rel_measured = 100 * rel[inside].max() if inside.any() else np.nan
            print(f"   {v['name']:14s} {len(k):4d} {both.sum():5d} {(np.isfinite(ro) & ~np.isfinite(rn)).sum():8d} "
                  f"{(~np.isfinite(ro) & np.isfinite(rn)).sum():8d} "
                  f"{100 * np.median(rel) if both.any() else np.nan:9.3f}% "
                  f"{100 * rel.max() if both.any() else np.nan:7.3f}% {rel_measured:8.3f}%  {worst}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", type=Path, default=Path("/work/main/src"), help="source tree of the old code")
    ap.add_argument("--new", type=Path, default=ROOT / "src", help="source tree of the new code")
    ap.add_argument("--old-json", type=Path, help="radii of the old code from an earlier --dump (skips its run)")
    ap.add_argument("--json", type=Path, help="also write the summary here")
    ap.add_argument("--sections", action="store_true",
                    help="instead: every section with the old and the new sampler on the same centerlines")
    ap.add_argument("--dump", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.sections:
        per_section(args.old)
        return
    if args.dump:
        dump(args.dump)
        return
    with tempfile.TemporaryDirectory() as td:
        old = json.loads(args.old_json.read_text()) if args.old_json else _run(args.old, Path(td) / "old.json")
        new = _run(args.new, Path(td) / "new.json")
    print(f"old: {old['package']}\nnew: {new['package']}")
    summary = compare(old, new)
    if args.json:
        args.json.write_text(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
