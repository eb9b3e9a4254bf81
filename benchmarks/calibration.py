"""What a calibration costs: the two demo patients' `calibrate:` blocks, in full simulations and seconds.

    python benchmarks/calibration.py

kang2023_three_daughter_calibrated (the thesis's three-daughter model to an MCA mean of 85 mmHg with its
flow split kept) and topcow_ct_roi_003_calibrated (the TopCoW CT ROI to Zarrinkoob et al. 2015's
per-side territory shares; its network from the geometry stage, run first into a temporary folder). For
each: the linear fit's evaluations and seconds, the full simulations used, the total seconds, and each
target against what the last simulation reached (calibration.py; the same table as calibration.json).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from cow_pipeline.calibration import calibrate_patient
from cow_pipeline.geometry import run_geometry
from cow_pipeline.io.network_json import read_network_spec

ROOT = Path(__file__).resolve().parents[1]
PATIENTS = ROOT / "data" / "patients"
DEMOS = ("kang2023_three_daughter_calibrated", "topcow_ct_roi_003_calibrated")


def network_of(folder: Path, tmp: Path):
    """The patient's network: its vessel table (None), or the geometry stage's network.json."""
    seg = next((p for p in folder.iterdir() if p.name.endswith(".nii.gz")), None)
    if seg is None:
        return None
    out = tmp / folder.name
    run_geometry(seg, out, patient_yaml=folder / "patient.yaml")
    return read_network_spec(out / "network.json", kind="network_json")


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        for name in DEMOS:
            folder = PATIENTS / name
            spec = network_of(folder, Path(tmp))
            t0 = time.perf_counter()
            rec = calibrate_patient(folder / "patient.yaml", network_spec=spec, say=lambda line: None)
            wall = time.perf_counter() - t0
            print(f"{name} ({rec['scenario']}): {rec['simulations']} full simulation(s), linear fit "
                  f"{rec['linear_evaluations']} evaluations in {rec['linear_seconds']:.2f} s, calibration "
                  f"{rec['seconds']:.1f} s ({wall:.1f} s with building the case); "
                  f"{'every target met' if rec['converged'] else 'missed: ' + ', '.join(rec['missed'])}")
            for t in rec["targets"]:
                print(f"    {t['name']:36s} target {t['value']:<8g} +- {t['tolerance']:<6g} linear fit "
                      f"{t['linear_fit']:<10.5g} reached {t['reached']:.5g}")
            for p in rec["parameters"]:
                print(f"    {p['name']:36s} x{p['factor']:.4g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
