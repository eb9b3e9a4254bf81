"""Solver speed: seconds per cardiac cycle and nanoseconds per cell update, per case (one core).

    .venv/bin/python benchmarks/solver_speed.py [--cycles N]

Cases: the bundled thesis model at the thesis's resolution (dz = 1 mm, dt = 1.6e-5 s), the Alastruey
2007 circle of Willis and ADAN56 (openBF files in tests/data/openbf) at dz = 1 mm with the CFL time
step. The first cycle of each case is run once untimed (compilation, warm caches); then `--cycles`
cycles are timed with no field storage, `--repeats` times; the best (least disturbed) run is printed,
with the median beside it. A cell update is one grid node advanced by one time step (or substep: a vessel
that takes substeps, solver/substeps.py, counts each; `--no-subcycle` runs every case with one step).
Targets (issue 2): ADAN56 under 1 s per cycle, every case under 20 ns per cell update. The last two
columns run each case as a user does (its own tolerances and max_cycles) to the periodic state: cycles
and seconds; a structured-tree run should cost at most twice the Windkessel run (issue 7).
"""

from __future__ import annotations

import argparse
import os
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


def cases():
    thesis = {c.scenario: c for c in build_cases(ROOT / "data/patients/kang2023_three_daughter/patient.yaml")}
    yield "kang2023 three-daughter (dz 1 mm, dt 1.6e-5 s)", thesis["mca_stenosis_00"]
    yield "  the same with structured-tree outlets", thesis["trees_mca_stenosis_00"]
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
    args = ap.parse_args()
    print(f"{'case':52s} {'nodes':>6s} {'steps/cycle':>11s} {'substeps':>8s} {'dt [s]':>9s} {'s/cycle':>8s} "
          f"{'ns/update':>9s} {'(median)':>9s} {'cycles':>6s} {'s to periodic':>13s}")
    for name, case in cases():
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
            t0 = time.perf_counter()
            r = sim.run(store_fields=False)
            walls.append((time.perf_counter() - t0) / r.cycles)
        n = sim.grid.n_nodes_total
        best, median = min(walls), sorted(walls)[len(walls) // 2]
        per = 1e9 / (sim.nsteps * getattr(sim, "nodes_per_step", n))
        m = getattr(getattr(sim, "plan", None), "substeps", 1)
        print(f"{name:52s} {n:6d} {sim.nsteps:11d} {m:8d} {sim.dt:9.3g} {best:8.3f} {best * per:9.2f} "
              f"{median * per:9.2f} {cycles:>6s} {t_periodic:13.2f}")


if __name__ == "__main__":
    main()
