"""Solver speed: seconds per cardiac cycle and nanoseconds per cell update, per case (one core).

    .venv/bin/python benchmarks/solver_speed.py [--cycles N] [--repeats N] [--clock wall|cpu] [--case TEXT]
                                               [--no-subcycle]

Cases: the bundled thesis model at the thesis's resolution (dz = 1 mm, dt = 1.6e-5 s), the network of
tests/accuracy/test_substeps.py (two tapered vessels in 4 substeps per step of the others), the Alastruey
2007 circle of Willis and ADAN56 (openBF files in tests/data/openbf) at dz = 1 mm with the CFL time
step. The first cycle of each case is run once untimed (compilation, warm caches); then `--cycles`
cycles are timed with no field storage, `--repeats` times; the best (least disturbed) run is printed,
with the median beside it. A cell update is one grid node advanced by one time step (or substep: a vessel
that takes substeps, solver/substeps.py, counts each; `--no-subcycle` runs every case with one step).
Targets (issue 2): ADAN56 under 1 s per cycle, every case under 20 ns per cell update. The last two
columns run each case as a user does (its own tolerances and max_cycles) to the periodic state: cycles
and seconds; a structured-tree run should cost at most twice the Windkessel run (issue 7).

`--clock cpu` times the timed cycles by this thread's CPU time instead of the wall clock: on a machine
shared with other work the wall clock also counts the time the process waited for a core, the CPU time
does not (both still count cache and memory contention). To compare two checkouts, run each with
PYTHONPATH=<checkout>/src, alternating (old, new, old, new) with the same arguments, and compare the best.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from cow_pipeline.cases import build_cases  # noqa: E402
from cow_pipeline.network import Network  # noqa: E402
from cow_pipeline.solver import prepare  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def at_resolution(case, dz_cm):
    vessels = tuple(replace(v, n_nodes=None) for v in case.network.vessels)
    return case.with_changes(network=Network(vessels=vessels), solver=case.solver.replace(dz_cm=dz_cm, dt_s=None))


# tests/accuracy/test_substeps.py's network: two strongly tapered vessels (0.3 and 0.5 mm cells) that take
# 4 substeps per step of the long 1 mm-cell vessels around them (solver/substeps.py)
SUBSTEP_TABLE = ROOT / "tests/data/networks/substeps.csv"


def substep_case():
    folder = Path(tempfile.mkdtemp(prefix="solver_speed_"))
    shutil.copy(SUBSTEP_TABLE, folder / "vessels.csv")
    (folder / "patient.yaml").write_text(
        "patient: substeps\nvessel_table: vessels.csv\n"
        "inlets: [{node: in, fourier: {period_s: 1.0, a: [4.0, 1.5, 0.6], b: [1.2, 0.3]}},\n"
        "         {node: in2, fourier: {period_s: 1.0, a: [1.5, 0.5], b: [0.4]}}]\n"
        "outlets_auto: {kind: windkessel3, mean_pressure_mmHg: 85, p_out_mmHg: 10}\n"
        "solver: {dz_cm: 0.1, cfl: 0.9, tol_p_mmHg: 0.01, tol_q_rel: 1.0e-4}\n")
    case = build_cases(folder / "patient.yaml")[0]
    shutil.rmtree(folder)
    return case


def cases():
    thesis = {c.scenario: c for c in build_cases(ROOT / "data/patients/kang2023_three_daughter/patient.yaml")}
    yield "kang2023 three-daughter (dz 1 mm, dt 1.6e-5 s)", thesis["mca_stenosis_00"]
    yield "  the same with structured-tree outlets", thesis["trees_mca_stenosis_00"]
    yield "two tapered vessels in 4 substeps (test_substeps)", substep_case()
    try:
        from cow_pipeline.io.openbf import load_openbf
    except ImportError:
        return
    data = ROOT / "tests/data/openbf"
    yield "Alastruey 2007 circle of Willis (dz 1 mm)", at_resolution(load_openbf(data / "circle_of_willis.yaml"), 0.1)
    yield "ADAN56 (dz 1 mm)", at_resolution(load_openbf(data / "adan56.yaml"), 0.1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-subcycle", action="store_true", help="one step for every vessel (solver.subcycle off)")
    ap.add_argument("--case", default="", help="only the cases whose name contains this text")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                    help="time the timed cycles by the wall clock or by this thread's CPU time")
    args = ap.parse_args()
    clock = time.perf_counter if args.clock == "wall" else time.thread_time
    print(f"{'case':52s} {'nodes':>6s} {'steps/cycle':>11s} {'substeps':>8s} {'dt [s]':>9s} {'s/cycle':>8s} "
          f"{'ns/update':>9s} {'(median)':>9s} {'cycles':>6s} {'s to periodic':>13s}")
    for name, case in cases():
        if args.case not in name:
            continue
        if args.no_subcycle:
            case = case.with_changes(solver=case.solver.replace(subcycle=False))
        # to the periodic state as a user runs it (tolerances of the case), after compilation
        periodic = prepare(case.with_changes(solver=case.solver.replace(min_cycles=1, max_cycles=1)))
        periodic.run(store_fields=False)
        periodic.case = case
        t0 = time.perf_counter()
        rp = periodic.run(store_fields=False)
        t_periodic = time.perf_counter() - t0
        cycles = f"{rp.cycles}" if rp.converged else f">{rp.cycles}"
        case = case.with_changes(solver=case.solver.replace(min_cycles=1, max_cycles=1))
        sim = prepare(case)
        sim.run(store_fields=False)  # compile and warm up
        sim.case = case.with_changes(solver=case.solver.replace(min_cycles=args.cycles, max_cycles=args.cycles,
                                                                tol_p_mmHg=1e-12, tol_q_rel=1e-12))
        walls = []
        for _ in range(args.repeats):
            t0 = clock()
            r = sim.run(store_fields=False)
            walls.append((clock() - t0) / r.cycles)
        n = sim.grid.n_nodes_total
        best, median = min(walls), sorted(walls)[len(walls) // 2]
        per = 1e9 / (sim.nsteps * getattr(sim, "nodes_per_step", n))
        m = getattr(getattr(sim, "plan", None), "substeps", 1)
        print(f"{name:52s} {n:6d} {sim.nsteps:11d} {m:8d} {sim.dt:9.3g} {best:8.3f} {best * per:9.2f} "
              f"{median * per:9.2f} {cycles:>6s} {t_periodic:13.2f}")


if __name__ == "__main__":
    main()
