"""Whole-brain arterial trees (BraVa, issue 13): each bundled subject from its SWC file to its report, time
per stage, and the solver's cost per cycle before and after the grid change, measured in one run.

    .venv/bin/python benchmarks/whole_brain.py [--subjects brava_bg0003 brava_bg0002] [--workdir DIR]

Per subject (data/patients/brava_*: Wright et al. 2013, BraVa, SWC trees), the stages are the CLI commands
the workflow runs, each timed as a whole process (what a user waits for): geometry, cases, simulate,
analyse, report. The solver's cost is measured on the same case built three ways and run to the periodic
state: "before" (`fit_short_vessels: false, subcycle: false`: every vessel its usual cells, one step),
"grid fit" (short vessels given fewer cells or merged into their junctions, short_vessels.py; one step)
and "after" (the defaults: the grid fit and substeps for the vessels whose own bound is below the step,
solver/substeps.py): cells, time step, substeps, cell updates per cycle, seconds, and the largest
difference of the vessels' mean pressures and flows from "before". Printed, not asserted: machines here vary up to 3x from day to day; compare the columns of one run.
Issue 13's targets: at least 5 times fewer cell updates per cycle than the 2.2e9 of a hand conversion of
BG0003, and the whole subject under 60 s on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
COW = [sys.executable, "-m", "cow_pipeline"]


def run(args, log: Path) -> float:
    t = time.perf_counter()
    with log.open("w") as f:
        p = subprocess.run(COW + [str(a) for a in args], stdout=f, stderr=subprocess.STDOUT)
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, args))} failed: see {log}")
    return time.perf_counter() - t


def summary(sim: Path) -> dict:
    return json.loads((sim / "summary.json").read_text())


def cost(s: dict, period_s: float) -> tuple[int, float]:
    """(steps per cycle, cell updates per cycle: cells times their steps or substeps)."""
    steps = round(period_s / s["dt_s"])
    return steps, float(s.get("cell_updates_per_cycle") or steps * s["n_cells"])


def subject(pid: str, work: Path) -> None:
    src = ROOT / "data" / "patients" / pid
    folder = work / pid
    shutil.copytree(src, folder)
    p = yaml.safe_load((folder / "patient.yaml").read_text())
    out = work / "results" / pid
    logs = out / "logs"
    logs.mkdir(parents=True)
    times = {}
    times["geometry"] = run(["geometry", folder / p["geometry"], "--out", out / "geometry", "--patient",
                             folder / "patient.yaml"], logs / "geometry.log")
    times["cases"] = run(["cases", folder / "patient.yaml", "--network", out / "geometry" / "network.json", "--out",
                          out / "cases"], logs / "cases.log")
    case = out / "cases" / "baseline.json"
    times["simulate"] = run(["simulate", case, "--out", out / "sim" / "baseline"], logs / "simulate.log")
    times["analyse"] = run(["analyse", out / "sim" / "baseline", "--out", out / "analysis"], logs / "analyse.log")
    times["report"] = run(["report", out, "--out", out / "report.html", "--patient-dir", folder], logs / "report.log")
    # the solver before the changes, and with the grid fit alone: the same patient, other solver settings
    variants = {"before": {"fit_short_vessels": False, "subcycle": False}, "grid fit": {"subcycle": False}}
    sums, secs = {}, {}
    for name, solver in variants.items():
        tag = name.replace(" ", "_")
        p_v = dict(p, solver={**(p.get("solver") or {}), **solver})
        (folder / f"patient_{tag}.yaml").write_text(yaml.safe_dump(p_v, sort_keys=False))
        run(["cases", folder / f"patient_{tag}.yaml", "--network", out / "geometry" / "network.json", "--out",
             out / f"cases_{tag}"], logs / f"cases_{tag}.log")
        secs[name] = run(["simulate", out / f"cases_{tag}" / "baseline.json", "--out", out / f"sim_{tag}"],
                         logs / f"simulate_{tag}.log")
        sums[name] = summary(out / f"sim_{tag}")
    sums["after"], secs["after"] = summary(out / "sim" / "baseline"), times["simulate"]
    after, before = sums["after"], sums["before"]
    period = json.loads(case.read_text())["boundaries"][0]["waveform"].get("period_s") or 1.1
    net = json.loads((out / "geometry" / "network.json").read_text())
    kinds = [n["kind"] for n in net["nodes"]]
    meta = json.loads(case.read_text())["metadata"]
    print(f"\n{pid}: {len(net['vessels'])} vessels, {kinds.count('inlet')} inlets, {kinds.count('outlet')} outlets; "
          f"{len(meta.get('short_vessels', []))} vessels fitted by the grid change")
    print("  stage times [s] (whole processes): " + ", ".join(f"{k} {v:.1f}" for k, v in times.items())
          + f"; total {sum(times.values()):.1f}")
    size = (out / "report.html").stat().st_size / 1e6
    print(f"  report.html {size:.2f} MB")
    print(f"  {'solver':8s} {'cells':>6s} {'dt [s]':>9s} {'steps/cycle':>11s} {'substeps':>8s} {'updates/cycle':>13s} "
          f"{'cycles':>6s} {'solver s':>8s} {'process s':>9s}")
    for name in ("before", "grid fit", "after"):
        s = sums[name]
        steps, upd = cost(s, period)
        print(f"  {name:8s} {s['n_cells']:6d} {s['dt_s']:9.3g} {steps:11d} {s.get('substeps', 1):8d} {upd:13.3g} "
              f"{s['cycles']:6d} {s['wall_time_s']:8.1f} {secs[name]:9.1f}")
    print(f"  substepped vessels: {', '.join(after.get('substepped_vessels', [])) or 'none'}")
    print(f"  cell updates per cycle: {cost(before, period)[1] / cost(after, period)[1]:.2f} times fewer after; "
          f"{2.2e9 / cost(after, period)[1]:.2f} times fewer than the hand conversion's 2.2e9")
    va, vb = after["vessels"], before["vessels"]
    common = [n for n in va if n in vb]
    dp = max(abs(va[n]["p_mean_mmHg"] / vb[n]["p_mean_mmHg"] - 1) for n in common)
    q_in = sum(-b["q_mean_out_ml_s"] for b in after["boundaries"].values() if b["kind"] == "flow") or 1.0
    dq = max(abs(va[n]["q_mean_ml_s"] - vb[n]["q_mean_ml_s"]) / max(abs(vb[n]["q_mean_ml_s"]), 0.01 * q_in)
             for n in common)
    ps = [v["p_mean_mmHg"] for v in va.values()]
    print(f"  after vs before: mean pressures within {100 * dp:.3f} %, mean flows within {100 * dq:.3f} % "
          f"(of max(|q|, 1 % of the inflow)); mean pressures {min(ps):.1f}-{max(ps):.1f} mmHg")
    terr = out / "analysis" / "territories.csv"
    if terr.exists():
        print("  territories (analysis/territories.csv):")
        for line in terr.read_text().splitlines():
            print("    " + line)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subjects", nargs="*", default=["brava_bg0003", "brava_bg0002"])
    ap.add_argument("--workdir", default=None)
    args = ap.parse_args()
    work = Path(args.workdir or tempfile.mkdtemp(prefix="whole_brain_"))
    work.mkdir(parents=True, exist_ok=True)
    print(f"work folder: {work}")
    for pid in args.subjects:
        subject(pid, work)


if __name__ == "__main__":
    main()
