"""Speed of the read side (issue 6): analysis plus report for a 5-scenario patient, and the cohort report
over 20 patients. Prints figures; not a test.

    .venv/bin/python benchmarks/report_speed.py

The bundled three-daughter thesis patient (5 stenosis scenarios, probes at every solver step) is
simulated first (not timed); `analyse` and `report` are then timed as the CLI runs them, and the
patient's results are copied under 20 names for `cohort`.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

from cow_pipeline.cli import main

ROOT = Path(__file__).resolve().parents[1]
PATIENT = ROOT / "data" / "patients" / "kang2023_three_daughter"
SCENARIOS = ("mca_stenosis_00", "mca_stenosis_25", "mca_stenosis_50", "mca_stenosis_75", "mca_stenosis_90")


def timed(argv) -> float:
    t0 = time.perf_counter()
    assert main(argv) == 0, argv
    return time.perf_counter() - t0


def main_benchmark() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        results = Path(tmp) / "results"
        pres = results / PATIENT.name
        for sc in SCENARIOS:
            timed(["simulate", str(PATIENT / "patient.yaml"), "--scenario", sc, "--out", str(pres / "sim" / sc)])
        sims = [str(pres / "sim" / sc) for sc in SCENARIOS]
        npz_mb = sum((pres / "sim" / sc / "fields.npz").stat().st_size for sc in SCENARIOS) / 1e6
        t_an = timed(["analyse", *sims, "--out", str(pres / "analysis")])
        t_rep = timed(["report", str(pres), "--out", str(pres / "report.html"), "--patient-dir", str(PATIENT)])
        size = (pres / "report.html").stat().st_size / 1e6
        for i in range(1, 20):
            shutil.copytree(pres, results / f"{PATIENT.name}_{i:02d}")
        t_coh = timed(["cohort", str(results), "--out", str(results / "cohort")])
        print()
        print("| step | s | target |")
        print("|---|---|---|")
        print(f"| analyse, 5 scenarios ({npz_mb:.0f} MB of fields.npz) | {t_an:.2f} | |")
        print(f"| report, 5 scenarios | {t_rep:.2f} | |")
        print(f"| analyse + report | {t_an + t_rep:.2f} | < 10 |")
        print(f"| cohort, 20 patients x 5 scenarios | {t_coh:.2f} | < 20 |")
        print(f"\nreport.html: {size:.2f} MB (target < 5 MB)")


if __name__ == "__main__":
    main_benchmark()
