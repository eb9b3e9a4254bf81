"""Many cases in one process: `cow-pipeline simulate-batch CASE... --out-root DIR [--manifest FILE]`.

One process pays the start-up once (Python imports, loading the compiled kernels from numba's cache:
about 0.8 s, as much as a small case's whole run) and reuses a prepared simulation (grid, start state,
time step) for a case whose network, boundary conditions and solver settings equal an earlier case's.
Each case is written to `DIR/<case file name without .json>/` as `cow-pipeline simulate` writes it
(io/results.py: the folder appears complete or not at all).

Dependability: every case is read and checked before anything is written; the result folders of the
batch's cases (and temporaries left by a killed run) are removed before the first case runs, so after an
interruption every folder present is a finished case of this run; a case that fails is reported and the
others still run; the manifest (the workflow's output of the batch) is written last, atomically, and only
when every case succeeded. Progress goes to stdout line by line: the change of each cycle and one line
per case.
"""

from __future__ import annotations

import json
import shutil
import sys
import time
from pathlib import Path

from . import provenance
from .case_files import load_case_any
from .errors import CowError, InputError, NumericalError
from .io.atomic import atomic_write_text
from .io.vtk_network import SERIES_EVERY
from .solver import prepare

MANIFEST_FORMAT = "cow_pipeline.batch/1"


def say(msg: str) -> None:
    print(msg, flush=True)


def with_cycles(case, cycles: int | None):
    """The case with its maximum number of cycles overridden (`--cycles`)."""
    if cycles is None:
        return case
    return case.with_changes(solver=case.solver.replace(max_cycles=cycles, min_cycles=min(case.solver.min_cycles,
                                                                                          cycles)))


def physics_key(case) -> str:
    """Everything the solver uses: cases with equal keys differ only in name and metadata."""
    d = case.to_dict()
    return json.dumps({k: v for k, v in d.items() if k not in ("name", "metadata")}, sort_keys=True)


def progress_printer(case, *, indent: str = "  "):
    """An `on_cycle` callback that prints the cycle's change against the convergence tolerances."""
    s = case.solver

    def on_cycle(cycle: int, dp_mmHg: float, dq_rel: float) -> None:
        say(f"{indent}{case.name} cycle {cycle}: max change p {dp_mmHg:.3g} mmHg (tol {s.tol_p_mmHg:g}), "
            f"q {100 * dq_rel:.3g} % (tol {100 * s.tol_q_rel:g} %)")

    return on_cycle


def result_line(case, result, out_dir) -> str:
    state = "converged" if result.converged else "NOT converged"
    return (f"{case.name}: {state} after {result.cycles} cycles, dt = {result.dt_s:.3g} s, {result.n_cells} cells, "
            f"mass balance {result.mass_balance_error:.2g}, {result.wall_time_s:.2f} s; wrote {out_dir}")


def run_case(case, out_dir: Path, *, store_fields: bool = True, series_every: int = SERIES_EVERY, prepared=None,
             indent: str = "  "):
    """Run one case (reusing `prepared`, a Simulation of the same physics, if given) and write its folder
    (`series_every`: result.SimulationResult.write's)."""
    sim = prepared if prepared is not None else prepare(case)
    sim.case = case  # same physics (physics_key); only the name and metadata differ
    result = sim.run(store_fields=store_fields, on_cycle=progress_printer(case, indent=indent))
    result.write(Path(out_dir), series_every=series_every)
    return sim, result


def result_name(path: Path) -> str:
    name = Path(path).name
    return name[:-5] if name.lower().endswith(".json") else Path(path).stem


def _remove_previous(out_root: Path, name: str) -> None:
    """A case's earlier result folder and temporaries a killed write left (atomic_dir's .NAME.*)."""
    target = out_root / name
    if target.is_dir():
        shutil.rmtree(target)
    elif target.exists():
        target.unlink()
    for tmp in out_root.glob(f".{name}.*"):
        shutil.rmtree(tmp, ignore_errors=True) if tmp.is_dir() else tmp.unlink(missing_ok=True)


def simulate_batch(case_paths, out_root: Path, *, manifest: Path | None = None, store_fields: bool = True,
                   series_every: int = SERIES_EVERY, cycles: int | None = None) -> dict:
    """Run every case; return the manifest dict. Raises InputError before writing anything if a case is
    bad input, NumericalError after the others ran if some cases failed (InputError if every failure was
    bad input); that error's `cases` attribute holds the manifest's rows (the status file lists them)."""
    t0 = time.perf_counter()
    out_root = Path(out_root)
    paths = [Path(p) for p in case_paths]
    if not paths:
        raise InputError("no cases given; accepted: one or more case files (.json)", source=str(out_root))
    names = [result_name(p) for p in paths]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"two cases would both write {out_root / dup[0]}; accepted: case files with distinct "
                         "names", source=str(paths[names.index(dup[0])]))
    cases = [with_cycles(load_case_any(p), cycles) for p in paths]  # every case checked before any output
    out_root.mkdir(parents=True, exist_ok=True)
    for name in names:
        _remove_previous(out_root, name)
    say(f"batch of {len(cases)} case(s) -> {out_root}/: {', '.join(names)}")
    prepared: dict[str, object] = {}
    rows, failures = [], []
    for k, (path, name, case) in enumerate(zip(paths, names, cases), 1):
        out_dir = out_root / name
        key = physics_key(case)
        reuse = key in prepared
        say(f"case {k}/{len(cases)} {case.name}: {'reusing the prepared grid' if reuse else 'preparing the grid'}")
        try:
            sim, result = run_case(case, out_dir, store_fields=store_fields, series_every=series_every,
                                   prepared=prepared.get(key))
        except CowError as e:
            kind = "bad input" if isinstance(e, InputError) else "numerical failure"
            say(f"case {k}/{len(cases)} {case.name}: FAILED: {kind}: {e}")
            failures.append((f"{case.name} ({path}): {kind}: {e}", isinstance(e, InputError)))
            rows.append({"case": str(path), "name": case.name, "out": str(out_dir), "status": "failed",
                         "reason": f"{kind}: {e}"})
            continue
        prepared[key] = sim
        say(f"case {k}/{len(cases)} {result_line(case, result, out_dir)}")
        if not result.converged:
            print(f"warning: {case.name} did not reach the periodic state within {result.cycles} cycles "
                  f"(last changes {result.history[-1] if result.history else 'n/a'}); summary.json says "
                  "converged: false", file=sys.stderr, flush=True)
        rows.append({"case": str(path), "name": case.name, "out": str(out_dir),
                     "status": "converged" if result.converged else "not converged", "cycles": int(result.cycles),
                     "wall_time_s": round(float(result.wall_time_s), 3)})
    wall = time.perf_counter() - t0
    ok = len(cases) - len(failures)
    say(f"batch done: {ok} of {len(cases)} case(s) ran, {len(failures)} failed, {wall:.1f} s")
    if failures:
        msg = (f"{len(failures)} of {len(cases)} cases failed, the others were written to {out_root}/: "
               + "; ".join(f for f, _ in failures))
        error = InputError(msg) if all(bad for _, bad in failures) else NumericalError(msg)
        error.cases = rows
        raise error
    record = {"format": MANIFEST_FORMAT, "finished": provenance.now_utc(), "wall_time_s": round(wall, 3),
              "cases": rows}
    if manifest is not None:
        atomic_write_text(Path(manifest), json.dumps(record, indent=1))
    return record
