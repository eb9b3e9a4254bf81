"""Boileau et al. 2015 benchmark 2, the common carotid artery, run from openBF's encoding of it.

Boileau E, Nithiarasu P, Blanco PJ, Mueller LO, Fossan FE, Hellevik LR, Donders WP, Huberts W,
Willemet M, Alastruey J. A benchmark study of numerical schemes for one-dimensional arterial blood flow
modelling. Int J Numer Meth Biomed Eng 2015; 31:e02732. Data: the paper's supplementary files as
committed in INSIGNEO/openBF (commit 9e37b38, validation/), copied to tests/data/openbf (README there).

The midpoint pressure and flow of the last (periodic) cycle are compared with
* the 3-D fluid-structure reference `B3D_commoncarotid.txt`, and
* the benchmark's own 1-D finite-volume solution (`FV_carotid_last_cycle.dat`, last 1.1 s of `FV_carotid.dat`),
with the paper's error measures (n samples over one cycle, 1 ms apart; reference values with subscript r):

    pressure:  E_RMS = sqrt(1/n sum ((P_i - P_r,i) / P_r,i)^2)
               E_SYS = |max P - max P_r| / max P_r,      E_DIAS = |min P - min P_r| / min P_r
    flow:      E_RMS = sqrt(1/n sum ((Q_i - Q_r,i) / max Q_r)^2)
               E_SYS = |max Q - max Q_r| / max Q_r,      E_DIAS = |min Q - min Q_r| / max Q_r

(flow errors are normalised by the maximum reference flow because flow may pass through zero).
The benchmark's 1-D solvers lie within about 1 % of the 3-D pressure and 5 % of the 3-D flow: each error
must be within that spread. The 1-D FV solution shares the physics of the 1-D model, so it must be
closer: half the pressure band and a fifth of the flow band.

Time alignment: the 3-D file's time origin is not the inflow's. We find the circular shift (1 ms steps)
that best fits each 1-D solution to it; the FV solution and ours must need the same shift (the shared
README: about 56 ms; here 3-D(t) = 1-D(t + lag), i.e. the 3-D file's t = 0 is `lag` into the inflow cycle).
Ours and the FV solution both start at the inflow's t = 0 (FV: its time modulo the 1.1 s period), so they
are compared without a shift, and the best shift between them must be 0.

Resolution: openBF's mesh (no M: 126 nodes, dx = 1.0 mm), Ccfl = 0.9, the project's periodic-state
tolerance (0.1 mmHg, 0.1 % mean flow). Runs in about a second; the errors are grid-converged (the same to
0.01 % from 32 to 504 nodes).

Run with `-s` to print the numbers.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cow_pipeline.io.openbf import load_openbf
from cow_pipeline.solver import simulate
from cow_pipeline.units import KPA_DYN_CM2

DATA = Path(__file__).resolve().parents[1] / "data" / "openbf"
PERIOD_S = 1.1
DT_S = 1.0e-3
N = 1100  # samples per cycle at 1 ms
VESSEL = "common_carotid_artery"

# the spread of the benchmark's 1-D solvers against the 3-D solution (Boileau 2015)
TOL_3D = {"p_rms": 0.01, "p_sys": 0.01, "p_dias": 0.01, "q_rms": 0.05, "q_sys": 0.05, "q_dias": 0.05}
# against the benchmark's own 1-D FV solution: much closer
TOL_FV = {"p_rms": 0.005, "p_sys": 0.005, "p_dias": 0.005, "q_rms": 0.01, "q_sys": 0.01, "q_dias": 0.01}


def boileau_errors(p, q, p_ref, q_ref) -> dict:
    """Boileau et al. 2015 error measures (module docstring); inputs on the same time samples."""
    qmax = np.max(q_ref)
    return {
        "p_rms": float(np.sqrt(np.mean(((p - p_ref) / p_ref) ** 2))),
        "p_sys": float(abs(np.max(p) - np.max(p_ref)) / np.max(p_ref)),
        "p_dias": float(abs(np.min(p) - np.min(p_ref)) / np.min(p_ref)),
        "q_rms": float(np.sqrt(np.mean(((q - q_ref) / qmax) ** 2))),
        "q_sys": float(abs(np.max(q) - qmax) / qmax),
        "q_dias": float(abs(np.min(q) - np.min(q_ref)) / qmax),
    }


def best_lag(p, q, p_ref, q_ref) -> int:
    """Samples k minimising the squared relative misfit of p(t + k), q(t + k) against the reference."""
    cost = [np.mean(((np.roll(p, -k) - p_ref) / p_ref) ** 2) + np.mean(((np.roll(q, -k) - q_ref) / np.max(q_ref)) ** 2)
            for k in range(len(p))]
    k = int(np.argmin(cost))
    return k if k <= len(p) // 2 else k - len(p)


@pytest.fixture(scope="module")
def run():
    case = load_openbf(DATA / "cca.yaml")
    case = case.with_changes(solver=case.solver.replace(store_dt_s=DT_S))  # the references' 1 ms sampling
    r = simulate(case, store_fields=False)
    k = r.midpoint(VESSEL)
    return r, k


@pytest.fixture(scope="module")
def refs():
    b3d = np.loadtxt(DATA / "B3D_commoncarotid.txt")
    assert b3d.shape == (N, 5) and np.allclose(np.diff(b3d[:, 0]), DT_S)
    fv = np.loadtxt(DATA / "FV_carotid_last_cycle.dat")
    assert fv.shape == (N, 5)
    phase = np.round(np.mod(fv[:, 0], PERIOD_S) / DT_S).astype(int) % N
    assert len(set(phase)) == N
    fv_p, fv_q = np.empty(N), np.empty(N)
    fv_p[phase], fv_q[phase] = fv[:, 1], fv[:, 2]
    return {"b3d_p": b3d[:, 1], "b3d_q": b3d[:, 2], "fv_p": fv_p, "fv_q": fv_q}


def _ours(run):
    r, k = run
    return r.probe_p[k] / KPA_DYN_CM2, r.probe_q[k]


def test_run_is_periodic_and_sampled_like_the_references(run):
    r, k = run
    assert r.converged, r.history
    assert r.probe_x_cm[k] == pytest.approx(6.3)  # the midpoint of the 12.6 cm artery
    assert len(r.t_s) == N and np.allclose(np.diff(r.t_s), DT_S)
    assert r.mass_balance_error < 1e-3
    assert r.probe_q[k].mean() == pytest.approx(6.5, rel=2e-3)  # the inflow's mean


def test_time_alignment_matches_the_fv_solution(run, refs):
    p, q = _ours(run)
    lag_ours = best_lag(p, q, refs["b3d_p"], refs["b3d_q"])
    lag_fv = best_lag(refs["fv_p"], refs["fv_q"], refs["b3d_p"], refs["b3d_q"])
    print(f"\nbest lag against the 3-D file: ours {lag_ours} ms, FV {lag_fv} ms")
    assert 50 <= lag_fv <= 62  # the shared README: about 56 ms
    assert abs(lag_ours - lag_fv) <= 2
    assert abs(best_lag(p, q, refs["fv_p"], refs["fv_q"])) <= 1  # same time origin as the FV solution


def test_errors_against_the_3d_reference_within_the_benchmark_spread(run, refs):
    p, q = _ours(run)
    lag = best_lag(p, q, refs["b3d_p"], refs["b3d_q"])
    e = boileau_errors(np.roll(p, -lag), np.roll(q, -lag), refs["b3d_p"], refs["b3d_q"])
    lag_fv = best_lag(refs["fv_p"], refs["fv_q"], refs["b3d_p"], refs["b3d_q"])
    e_fv = boileau_errors(np.roll(refs["fv_p"], -lag_fv), np.roll(refs["fv_q"], -lag_fv), refs["b3d_p"],
                          refs["b3d_q"])
    print("\nerrors vs 3-D (%), ours:", {k: round(100 * v, 3) for k, v in e.items()})
    print("errors vs 3-D (%), benchmark FV:", {k: round(100 * v, 3) for k, v in e_fv.items()})
    for key, tol in TOL_3D.items():
        assert e[key] < tol, (key, e[key], tol)


def test_errors_against_the_benchmark_fv_solution(run, refs):
    p, q = _ours(run)
    e = boileau_errors(p, q, refs["fv_p"], refs["fv_q"])
    print("\nerrors vs FV (%):", {k: round(100 * v, 3) for k, v in e.items()})
    for key, tol in TOL_FV.items():
        assert e[key] < tol, (key, e[key], tol)
