"""What the last cycle's time series (network_series.pvd, io/vtk_network.py) costs a simulation, in one run.

    .venv/bin/python benchmarks/vtk_series.py [--repeats N] [--case thesis|topcow|brava]

The case is simulated once (two cycles, fields stored): the thesis three-daughter patient's mca_stenosis_50
(data/patients/kang2023_three_daughter), TopCoW MRA 003's baseline (its geometry stage run into a
temporary folder) or BraVa BG0002's baseline (likewise; slow). Then, `--repeats` times, alternating, each
into a fresh temporary folder:
* `write 0`: result.write(series_every=0), the result folder without the series;
* `write 1`: result.write(series_every=1), the default: a frame at every stored time;
* `vtk per frame`: the series' frames each written by VTK's XML writer (io/vtk_network.write_frame_vtp),
  the way they were written before the writer patched one VTK-written frame (for comparison only).
Printed: best wall seconds of each, the series' share (write 1 - write 0) against the simulation's wall
time, the frames, points and bytes on disk.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
import warnings
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from cow_pipeline.analysis.metrics import midpoint_statistics  # noqa: E402
from cow_pipeline.cases import build_cases  # noqa: E402
from cow_pipeline.geometry import run_geometry  # noqa: E402
from cow_pipeline.io.network_json import read_network_spec  # noqa: E402
from cow_pipeline.io.vtk_network import (SERIES_DIR, frame_name, network_polydata, point_samples,  # noqa: E402
                                         series_frame_arrays, series_polydata, write_frame_vtp)
from cow_pipeline.solver import simulate  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CASES = {"thesis": ("kang2023_three_daughter", "mca_stenosis_50", None),  # patient, scenario, geometry input
         "topcow": ("topcow_mr_roi_003", "baseline", "topcow_mr_roi_003.nii.gz"),
         "brava": ("brava_bg0002", "baseline", "BG0002records.swc")}


def the_case(name: str, scratch: Path):
    patient, scenario, geometry = CASES[name]
    folder = ROOT / "data" / "patients" / patient
    if geometry:  # the network from the geometry stage, into the scratch folder
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the geometry stage's notes on these inputs (their READMEs)
            run_geometry(folder / geometry, scratch, patient_yaml=folder / "patient.yaml", qc=False)
        spec = read_network_spec(scratch / "network.json", kind="network_json")
        cases = build_cases(folder / "patient.yaml", network_spec=spec)
    else:
        cases = build_cases(folder / "patient.yaml")
    case = next(c for c in cases if c.scenario == scenario)
    return case.with_changes(solver=case.solver.replace(min_cycles=2, max_cycles=2))


def vtk_per_frame(result, out: Path) -> None:
    samples = point_samples(result, midpoint_statistics)
    base, _ = network_polydata(result.case, samples, None)
    arrays = series_frame_arrays(samples)
    (out / SERIES_DIR).mkdir(parents=True)
    for k in range(len(samples.t_s)):
        write_frame_vtp(series_polydata(base, {n: a[:, k] for n, a in arrays.items()}), out / SERIES_DIR / frame_name(k))


def disk_bytes(folder: Path) -> int:
    return sum(f.stat().st_size for f in folder.rglob("*") if f.is_file())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--case", choices=sorted(CASES), default="thesis")
    args = ap.parse_args()
    scratch = Path(tempfile.mkdtemp(prefix="vtk_series_"))
    try:
        case = the_case(args.case, scratch)
        t0 = time.perf_counter()
        result = simulate(case)
        solve = time.perf_counter() - t0
        runs = {"write 0": lambda out: result.write(out, series_every=0),
                "write 1": lambda out: result.write(out, series_every=1),
                "vtk per frame": lambda out: vtk_per_frame(result, out)}
        best = {k: float("inf") for k in runs}
        sizes = {}
        for rep in range(args.repeats):
            for name, run in runs.items():
                out = scratch / f"out_{rep}_{name.replace(' ', '_')}"
                t = time.perf_counter()
                run(out)
                best[name] = min(best[name], time.perf_counter() - t)
                sizes[name] = disk_bytes(out)
                shutil.rmtree(out)
        n_t, n_points = len(result.field_t_s), len(point_samples(result, midpoint_statistics).x_cm)
        print(f"{case.name}: {len(case.network.vessels)} vessels, {n_points} points, {n_t} stored times; "
              f"simulation (2 cycles, compiled on first use) {solve:.2f} s wall")
        for name in runs:
            print(f"  {name:14s} best {best[name]:7.3f} s  {sizes[name] / 1e6:8.1f} MB")
        series = best["write 1"] - best["write 0"]
        print(f"  the series adds {series:.3f} s ({series / n_t * 1e3:.3f} ms a frame), {series / solve:.2f} of the "
              f"simulation's time, and {(sizes['write 1'] - sizes['write 0']) / 1e6:.1f} MB; VTK's writer per frame "
              f"took {best['vtk per frame'] / max(series, 1e-9):.1f} times as long")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
