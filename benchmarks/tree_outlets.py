"""Structured-tree outlets against Windkessels of the same zero-frequency resistances, in one run (issue 15).

    .venv/bin/python benchmarks/tree_outlets.py [--cycles N] [--repeats N] [--case thesis|topcow] [--no-periodic]

Pairs (each the same network, the outlets' Z(0) equal):
* the thesis three-daughter patient (data/patients/kang2023_three_daughter): mca_stenosis_00 (Windkessels,
  Table 5.1) against trees_mca_stenosis_00 (trees with Z(0) = R1 + R2);
* TopCoW MRA 003 (data/patients/topcow_mr_roi_003): its geometry stage run here into a temporary folder,
  the baseline scenario (automatic Windkessels) against the same with a tree at every outlet, each built
  in memory as `outlets_auto: {kind: structured_tree}` builds it (boundaries/outlets.py auto_tree: rooted at the outlet
  vessel's radius, Z(0) = the Windkessel's R1 + R2).

For each run: the timed cycles (after one untimed cycle: compilation, warm caches) with no field storage,
`--repeats` times alternating Windkessel and tree, best of each by the wall clock and by this thread's CPU
time; ns per cell update as benchmarks/solver_speed.py counts it; the tree/Windkessel ratio (issue 15:
at most 1.3). Then, unless --no-periodic, each run as a user runs it (its tolerances, max_cycles) to the
periodic state: cycles and wall seconds, and that ratio. Last, for every tree outlet: its fit's real terms
and conjugate pairs, the recursion's real states, and the fit's largest relative error at harmonics 1-32.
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

from cow_pipeline.boundaries.outlets import auto_tree  # noqa: E402
from cow_pipeline.cases import build_cases  # noqa: E402
from cow_pipeline.geometry import run_geometry  # noqa: E402
from cow_pipeline.io.network_json import read_network_spec  # noqa: E402
from cow_pipeline.physics.boundary import Windkessel3  # noqa: E402
from cow_pipeline.solver import prepare  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def thesis_pair():
    cases = {c.scenario: c for c in build_cases(ROOT / "data/patients/kang2023_three_daughter/patient.yaml")}
    return "kang2023 three-daughter", cases["mca_stenosis_00"], cases["trees_mca_stenosis_00"]


def with_trees(case):
    """The case with each Windkessel outlet replaced by a structured tree of the same Z(0) (R1 + R2), rooted at
    the radius of its vessel's end (boundaries/outlets.py auto_tree, as `outlets_auto: {kind: structured_tree}` does)."""
    inc = case.network.incidence()
    blood = case.blood
    out = []
    for b in case.boundaries:
        if isinstance(b, Windkessel3):
            vi, e = inc[b.node][0]
            v = case.network.vessels[vi]
            r_root = float(v.r0_cm(v.length_cm if e == 1 else 0.0))
            b = auto_tree(b.node, r_root, b.R1_dyn_s_cm5 + b.R2_dyn_s_cm5, b.p_out_dyn_cm2, {}, blood=blood,
                           src=str(case.source))
        out.append(b)
    return case.with_changes(boundaries=tuple(out))


def topcow_pair():
    patient = ROOT / "data/patients/topcow_mr_roi_003"
    folder = Path(tempfile.mkdtemp(prefix="tree_outlets_"))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the geometry stage's notes on this label map (its README)
            run_geometry(patient / "topcow_mr_roi_003.nii.gz", folder, patient_yaml=patient / "patient.yaml",
                         qc=False)
            spec = read_network_spec(folder / "network.json", kind="network_json")
            wk = build_cases(patient / "patient.yaml", network_spec=spec)[0]
    finally:
        shutil.rmtree(folder)
    return "TopCoW MRA 003", wk, with_trees(wk)


def timed(sim, case, cycles):
    """(wall s, cpu s) per cycle of `cycles` cycles of the prepared simulation."""
    sim.case = case.with_changes(solver=case.solver.replace(min_cycles=cycles, max_cycles=cycles, tol_p_mmHg=1e-12,
                                                            tol_q_rel=1e-12))
    w0, c0 = time.perf_counter(), time.thread_time()
    r = sim.run(store_fields=False)
    return (time.perf_counter() - w0) / r.cycles, (time.thread_time() - c0) / r.cycles


def to_periodic(case):
    """(cycles, converged, wall s) of the case run as a user runs it, after a compiled first cycle."""
    sim = prepare(case.with_changes(solver=case.solver.replace(min_cycles=1, max_cycles=1)))
    sim.run(store_fields=False)
    sim.case = case
    t0 = time.perf_counter()
    r = sim.run(store_fields=False)
    return r.cycles, r.converged, time.perf_counter() - t0


def compare(name, wk, tree, args):
    sims = {}
    for label, case in (("Windkessel", wk), ("tree", tree)):
        sim = prepare(case.with_changes(solver=case.solver.replace(min_cycles=1, max_cycles=1)))
        sim.run(store_fields=False)  # compile and warm up
        sims[label] = (sim, case, [])
    for _ in range(args.repeats):  # alternating, so that a slower spell of the machine hits both
        for label, (sim, case, times) in sims.items():
            times.append(timed(sim, case, args.cycles))
    best = {}
    for label, (sim, case, times) in sims.items():
        wall, cpu = min(t[0] for t in times), min(t[1] for t in times)
        per = 1e9 / (sim.nsteps * sim.nodes_per_step)
        best[label] = (wall, cpu)
        print(f"{name + ', ' + label:44s} {sim.grid.n_nodes_total:6d} {sim.nsteps:11d} {wall:8.3f} {cpu:8.3f} "
              f"{wall * per:9.2f} {cpu * per:9.2f}")
    ratio_wall = best["tree"][0] / best["Windkessel"][0]
    ratio_cpu = best["tree"][1] / best["Windkessel"][1]
    print(f"{name + ': tree / Windkessel per cycle':44s} wall {ratio_wall:.3f}, cpu {ratio_cpu:.3f}")
    if not args.no_periodic:
        (cw, okw, sw), (ct, okt, sti) = to_periodic(wk), to_periodic(tree)
        print(f"{name + ': to the periodic state':44s} Windkessel {cw}{'' if okw else ' (not converged)'} cycles "
              f"{sw:.2f} s, tree {ct}{'' if okt else ' (not converged)'} cycles {sti:.2f} s: ratio {sti / sw:.3f}")
    sim = sims["tree"][0]
    for b in tree.boundaries:
        if b.kind == "structured_tree":
            f = b.fit(sim.grid.boundary_ctx)
            print(f"    tree at {b.node:24s} r_root {b.r_root_cm:.4f} cm, r_min {b.r_min_cm:g}, lrr {b.lrr:.1f}: "
                  f"{len(f.R)} real + {len(f.R_pair)} pairs ({f.n_states} states), largest error at harmonics "
                  f"1-32 {100 * f.fit_error:.4f} %, min Re Z_fit / Z(0) {f.min_re_z:.3f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=1, help="timed cycles per repeat")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--case", default="", help="thesis or topcow: only that pair")
    ap.add_argument("--no-periodic", action="store_true", help="skip the runs to the periodic state")
    args = ap.parse_args()
    print(f"{'case':44s} {'nodes':>6s} {'steps/cycle':>11s} {'wall s':>8s} {'cpu s':>8s} {'ns/update':>9s} "
          f"{'(cpu)':>9s}   (per cycle, best of {args.repeats})")
    for make in (thesis_pair, topcow_pair):
        if args.case and args.case.lower() not in make.__name__:
            continue
        name, wk, tree = make()
        compare(name, wk, tree, args)


if __name__ == "__main__":
    main()
