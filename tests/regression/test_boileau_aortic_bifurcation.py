"""Boileau et al. 2015 benchmark 4, the aortic bifurcation (issue 7), beside the carotid benchmark.

An aorta (L 8.6 cm, r 8.6 mm, h 1.032 mm, E 500 kPa) splits into two iliacs (L 8.5 cm, r 6.0 mm,
h 0.72 mm, E 700 kPa) with three-element Windkessels; T = 1.1 s. `ibif.yaml` is the benchmark's own
parameterisation in openBF's format: radii and thickness at the reference (diastolic) pressure
Pext = 9.4667 kPa, where the benchmark's 1-D solutions have zero wall displacement. `ibif_openbf.yaml` is
openBF's models/boileau2015/ibif, which re-expresses them as zero-pressure radii (7.581 / 5.492 mm,
h0 0.9 / 0.68 mm) and so stiffens the walls (docs/openbf.md). Data: the paper's supplementary files as
committed in INSIGNEO/openBF (commit 9e37b38, validation/ibif), copied to tests/data/openbf (README there).

At the aortic and the iliac midpoint the last cycle is compared with the 3-D fluid-structure reference
(`B3D_AortaMid.txt`, `B3D_IliacMid.txt`) and the benchmark's finite-volume 1-D solution
(`FV_aorta-bif_last_cycle.dat`, `FV_iliac-bif_last_cycle.dat`), with the error measures and bands of the
carotid test (tests/regression/test_boileau_cca.py). The FV files share the 3-D files' time origin and
ours (the best shift between ours and FV is 0, and both lie within 1 ms of the 3-D file), so no shift
is applied. The transmission-line start reaches its periodic state in 3 cycles (the lumped start needed 13).

Run with `-s` to print the numbers.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cow_pipeline.io.openbf import load_openbf
from cow_pipeline.solver import simulate
from cow_pipeline.units import KPA_DYN_CM2

from .test_boileau_cca import TOL_3D, TOL_FV, best_lag, boileau_errors

DATA = Path(__file__).resolve().parents[1] / "data" / "openbf"
N, DT_S, PERIOD_S = 1100, 1.0e-3, 1.1
SITES = {"parent": ("B3D_AortaMid.txt", "FV_aorta-bif_last_cycle.dat", 4.3),
         "d1": ("B3D_IliacMid.txt", "FV_iliac-bif_last_cycle.dat", 4.25)}


def run_file(name):
    case = load_openbf(DATA / name)
    case = case.with_changes(solver=case.solver.replace(store_dt_s=DT_S, max_cycles=40))
    return simulate(case, store_fields=False)


def reference(name):
    a = np.loadtxt(DATA / name)
    assert a.shape[0] == N
    phase = np.round(np.mod(a[:, 0], PERIOD_S) / DT_S).astype(int) % N
    assert len(set(phase)) == N
    p, q = np.empty(N), np.empty(N)
    p[phase], q[phase] = a[:, 1], a[:, 2]
    return p, q


@pytest.fixture(scope="module")
def benchmark_run():
    return run_file("ibif.yaml")


def ours(r, vessel):
    k = r.midpoint(vessel)
    assert r.probe_x_cm[k] == pytest.approx(SITES[vessel][2])
    return r.probe_p[k] / KPA_DYN_CM2, r.probe_q[k]


def test_periodic_and_mass_conserving(benchmark_run):
    r = benchmark_run
    print(f"\n{r.cycles} cycles, mass balance {r.mass_balance_error:.2e}")
    assert r.converged and r.mass_balance_error < 1e-3
    assert len(r.t_s) == N


@pytest.mark.parametrize("vessel", ["parent", "d1"])
def test_errors_against_the_3d_reference_and_the_fv_solution(benchmark_run, vessel):
    p, q = ours(benchmark_run, vessel)
    b3d = np.loadtxt(DATA / SITES[vessel][0])
    fv_p, fv_q = reference(SITES[vessel][1])
    assert abs(best_lag(p, q, fv_p, fv_q)) <= 1 and abs(best_lag(p, q, b3d[:, 1], b3d[:, 2])) <= 1
    e3 = boileau_errors(p, q, b3d[:, 1], b3d[:, 2])
    efv = boileau_errors(p, q, fv_p, fv_q)
    efv3 = boileau_errors(fv_p, fv_q, b3d[:, 1], b3d[:, 2])
    print(f"\n{vessel}: ours vs 3-D (%)", {k: round(100 * v, 3) for k, v in e3.items()})
    print(f"{vessel}: FV vs 3-D (%)  ", {k: round(100 * v, 3) for k, v in efv3.items()})
    print(f"{vessel}: ours vs FV (%) ", {k: round(100 * v, 3) for k, v in efv.items()})
    for key, tol in TOL_3D.items():
        assert e3[key] < tol, (key, e3[key], tol)
    for key, tol in TOL_FV.items():
        assert efv[key] < tol, (key, efv[key], tol)


def test_openbf_zero_pressure_file_overestimates_the_pulse_pressure(benchmark_run):
    """openBF's zero-pressure re-expression stiffens the walls: the aortic pulse pressure comes out about 5 %
    above the 3-D reference, while the benchmark's own parameters are within 2 % (as its solvers are)."""
    b3d = np.loadtxt(DATA / SITES["parent"][0])
    pulse_3d = np.ptp(b3d[:, 1])
    p_bench, _ = ours(benchmark_run, "parent")
    p_obf, _ = ours(run_file("ibif_openbf.yaml"), "parent")
    rel_bench, rel_obf = np.ptp(p_bench) / pulse_3d - 1, np.ptp(p_obf) / pulse_3d - 1
    print(f"\naortic pulse pressure vs 3-D: benchmark parameters {100 * rel_bench:+.2f} %, openBF file "
          f"{100 * rel_obf:+.2f} %")
    assert abs(rel_bench) < 0.02
    assert 0.035 < rel_obf < 0.07
