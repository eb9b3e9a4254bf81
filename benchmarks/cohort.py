"""A cohort from segmentation to cohort report: 100 patients x 5 scenarios through `snakemake --cores 2`.

    python benchmarks/cohort.py [--patients 100] [--scenarios 5] [--cores 2] [--workdir DIR] [--whole-brain]

Every patient is the TopCoW CT ROI label map (topcow_ct_roi_003: TopCoW challenge, Yang et al. 2023,
data/patients/topcow_ct_roi_003/) under its own name, with that folder's inflow and boundary conditions
and its scenarios replaced by the anatomy as segmented plus R-MCA stenoses of 25, 50, 75 and 90 %. The
whole workflow runs in a temporary folder (or --workdir): check, geometry, cases, simulate (all of a
patient's cases in one process), analyse, report, cohort. Printed: the wall time and where it goes: the
CPU and wall seconds of each stage's jobs (Snakemake's benchmark files, results/<patient>/benchmarks/),
the solver's own time inside the simulation jobs (summary.json wall_time_s), the CPU time of Snakemake's
own process, and the machine's load (other users' processes share the cores and lengthen the jobs' wall
times, not their CPU times). Issue 8's target: under 15 minutes on 2 cores. `--whole-brain`: a cohort of whole-brain arterial
trees instead (the bundled BraVa subjects in turn, data/patients/brava_*, one baseline scenario each).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "data" / "patients" / "topcow_ct_roi_003"
STAGES = ("check", "geometry", "cases", "simulate", "analyse", "report", "cohort")
STENOSES = (0.25, 0.50, 0.75, 0.90)


WHOLE_BRAIN = (ROOT / "data" / "patients" / "brava_bg0003", ROOT / "data" / "patients" / "brava_bg0002")


def build_whole_brain_cohort(workdir: Path, n_patients: int) -> list[str]:
    """n_patients whole-brain trees, the bundled BraVa subjects in turn (data/patients/brava_*: Wright et al.
    2013), each with its own patient.yaml (inflow by anatomy, automatic outlets, one baseline scenario)."""
    ids = []
    for i in range(n_patients):
        src = WHOLE_BRAIN[i % len(WHOLE_BRAIN)]
        pid = f"{src.name}_{i + 1:03d}"
        folder = workdir / "patients" / pid
        shutil.copytree(src, folder)
        p = yaml.safe_load((folder / "patient.yaml").read_text())
        (folder / "patient.yaml").write_text(yaml.safe_dump({**p, "patient": pid}, sort_keys=False))
        ids.append(pid)
    (workdir / "config").mkdir()
    (workdir / "config" / "config.yaml").write_text("patients_dir: patients\nresults_dir: results\n")
    return ids


def build_cohort(workdir: Path, n_patients: int, n_scenarios: int) -> list[str]:
    base = yaml.safe_load((SOURCE / "patient.yaml").read_text())
    scenarios = [{"name": "baseline", "description": "the segmented anatomy as it is"}]
    for k in range(n_scenarios - 1):
        ar = STENOSES[k % len(STENOSES)] if k < len(STENOSES) else round(0.1 + 0.8 * k / n_scenarios, 3)
        scenarios.append({"name": f"r_mca_stenosis_{round(100 * ar):02d}" + (f"_{k}" if k >= len(STENOSES) else ""),
                          "stenoses": [{"vessel": "R-MCA", "at": "inlet", "area_reduction": ar,
                                        "length_fraction": 0.25}]})
    ids = [f"topcow_{i:03d}" for i in range(1, n_patients + 1)]
    for pid in ids:
        folder = workdir / "patients" / pid
        folder.mkdir(parents=True)
        for f in [base["geometry"]] + [f.name for f in SOURCE.glob("*.csv")]:  # the segmentation and any table
            shutil.copy(SOURCE / f, folder / f)
        (folder / "patient.yaml").write_text(yaml.safe_dump({**base, "patient": pid, "scenarios": scenarios},
                                                            sort_keys=False))
    (workdir / "config").mkdir()
    (workdir / "config" / "config.yaml").write_text("patients_dir: patients\nresults_dir: results\n")
    return ids


def job_seconds(results: Path) -> tuple[dict, dict, dict]:
    """Wall seconds, CPU seconds and job counts per stage from Snakemake's benchmark files."""
    secs, cpu, jobs = defaultdict(float), defaultdict(float), defaultdict(int)
    for tsv in results.rglob("benchmarks/*.tsv"):
        stage = tsv.stem.split("_")[0]
        with open(tsv) as fh:
            row = next(csv.DictReader(fh, delimiter="\t"))
        secs[stage] += float(row["s"])
        cpu[stage] += float(row["cpu_time"]) if row.get("cpu_time", "NA") != "NA" else 0.0
        jobs[stage] += 1
    return secs, cpu, jobs


def run_snakemake(cmd, log_path: Path) -> tuple[int, float]:
    """Run snakemake; return its exit status and the CPU seconds of its own process (not its jobs)."""
    import psutil

    with open(log_path, "w") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
        me, own = psutil.Process(proc.pid), 0.0
        while proc.poll() is None:
            try:
                t = me.cpu_times()
                own = t.user + t.system
            except psutil.Error:
                pass
            time.sleep(1.0)
    return proc.returncode, own


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--patients", type=int, default=100)
    ap.add_argument("--scenarios", type=int, default=5)
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--workdir", type=Path, help="build and run here (default: a temporary folder, removed)")
    ap.add_argument("--whole-brain", action="store_true",
                    help="whole-brain BraVa trees (data/patients/brava_*, one baseline scenario each) instead of "
                         "the TopCoW label map; --scenarios is then ignored")
    args = ap.parse_args()
    snakemake = Path(sys.executable).with_name("snakemake")
    tmp = None
    if args.workdir is None:
        tmp = tempfile.TemporaryDirectory(prefix="cow_cohort_")
        workdir = Path(tmp.name)
    else:
        workdir = args.workdir
        if workdir.exists() and any(workdir.iterdir()):
            sys.exit(f"{workdir} is not empty; give a new or empty folder")
        workdir.mkdir(parents=True, exist_ok=True)
    try:
        if args.whole_brain:
            ids = build_whole_brain_cohort(workdir, args.patients)
            print(f"cohort: {len(ids)} whole-brain trees (BraVa BG0003 and BG0002 in turn), one scenario each; "
                  f"snakemake --cores {args.cores} in {workdir}", flush=True)
        else:
            ids = build_cohort(workdir, args.patients, args.scenarios)
            print(f"cohort: {len(ids)} patients x {args.scenarios} scenarios ({len(ids) * args.scenarios} cases), "
                  f"TopCoW CT ROI 003 label map each; snakemake --cores {args.cores} in {workdir}", flush=True)
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        cmd = [str(snakemake), "--snakefile", str(ROOT / "Snakefile"), "--directory", str(workdir), "--cores",
               str(args.cores), "--keep-going"]
        status, own = run_snakemake(cmd, workdir / "snakemake.log")
        wall = time.perf_counter() - t0
        load1 = os.getloadavg()
        results = workdir / "results"
        reports = sum((results / pid / "report.html").is_file() for pid in ids)
        summaries = [json.loads(p.read_text()) for p in results.glob("*/sim/*/summary.json")]
        solver = sum(s["wall_time_s"] for s in summaries)
        secs, cpu, jobs = job_seconds(results)
        total, total_cpu = sum(secs.values()), sum(cpu.values())
        print(f"\nwall time {wall / 60:.1f} min ({wall:.0f} s) on {args.cores} cores; snakemake exit status "
              f"{status}; {reports}/{len(ids)} patient reports, {len(summaries)} simulations, cohort report "
              f"{'written' if (results / 'cohort' / 'report.html').is_file() else 'MISSING'}")
        print(f"machine load average (1 min): {load0:.1f} at the start, {load1[0]:.1f} at the end, "
              f"{load1[2]:.1f} over the last 15 min ({args.cores} cores would be load {args.cores}.0)")
        print(f"\n{'stage':<10s} {'jobs':>5s} {'job wall s':>11s} {'job CPU s':>10s} {'CPU s/patient':>14s} "
              f"{'CPU share':>10s}")
        for st in STAGES:
            print(f"{st:<10s} {jobs[st]:5d} {secs[st]:11.0f} {cpu[st]:10.0f} {cpu[st] / len(ids):14.2f} "
                  f"{100 * cpu[st] / max(total_cpu, 1e-9):9.1f}%")
        print(f"{'all jobs':<10s} {sum(jobs.values()):5d} {total:11.0f} {total_cpu:10.0f} "
              f"{total_cpu / len(ids):14.2f}")
        print(f"\nsimulation jobs: {secs['simulate']:.0f} s, of which the solver {solver:.0f} s "
              f"({solver / max(len(summaries), 1):.2f} s per case) and {secs['simulate'] - solver:.0f} s start-up, "
              "reading cases and writing results")
        print(f"snakemake's own process: {own:.0f} CPU-s; jobs {total_cpu:.0f} CPU-s; available "
              f"{wall * args.cores:.0f} core-s ({args.cores} x wall), the rest idle or taken by other processes")
        print(f"target: under 15 min -> {'met' if wall < 900 else 'NOT met'}")
        if status != 0:
            print(f"snakemake failed; see the end of {workdir / 'snakemake.log'}"
                  + ("" if tmp is None else " (rerun with --workdir to keep it)"))
        return 0 if status == 0 else 1
    finally:
        if tmp is not None:
            tmp.cleanup()


if __name__ == "__main__":
    sys.exit(main())
