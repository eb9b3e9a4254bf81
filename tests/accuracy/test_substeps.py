"""Local time stepping (issue 13, solver/substeps.py): vessels whose own CFL bound is below the network's
step take several substeps per step. Held to the same grid run with one step everywhere (closer to it than that run is to itself at half its
step) and to a twice finer grid (the issue's 0.5 % bound on mean pressures and flows).

The network is a piece of BraVa BG0003 as the geometry stage gives it: a strongly tapered internal vessel
(8.6 mm, r 1.08 -> 0.37 mm, R-MCA-17) and a strongly tapered terminal one with its own Windkessel
(14.7 mm, r 0.78 -> 0.28 mm, R-ACA-26). At no more than 7 % area change per cell they get 0.3 and 0.5 mm
cells and bound the step of every other cell at a third of what the 1 mm cells allow. The other vessels are
long (30 cm) so that, as in a tree of 8,000 cells, the tapered ones are a small part of the work (6 % of the
cells): substeps pay only then (solver/substeps.py)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from cow_pipeline.cases import build_cases
from cow_pipeline.solver import simulate
from cow_pipeline.solver.periodic import prepare

# two strongly tapered vessels (0.3 and 0.5 mm cells) among 1 mm-cell vessels (also benchmarks/solver_speed.py)
TABLE = Path(__file__).resolve().parents[1] / "data" / "networks" / "substeps.csv"


def _case(tmp_path, *, dz=0.1, subcycle=True, cfl=0.9):
    shutil.copy(TABLE, tmp_path / "vessels.csv")
    (tmp_path / "patient.yaml").write_text(
        "patient: substeps\nvessel_table: vessels.csv\n"
        "inlets: [{node: in, fourier: {period_s: 1.0, a: [4.0, 1.5, 0.6], b: [1.2, 0.3]}},\n"
        "         {node: in2, fourier: {period_s: 1.0, a: [1.5, 0.5], b: [0.4]}}]\n"
        "outlets_auto: {kind: windkessel3, mean_pressure_mmHg: 85, p_out_mmHg: 10}\n"
        f"solver: {{dz_cm: {dz}, subcycle: {str(subcycle).lower()}, cfl: {cfl}, probe_sampling: step,"
        " tol_p_mmHg: 0.01, tol_q_rel: 1.0e-4}\n")
    return build_cases(tmp_path / "patient.yaml")[0]


def _midpoints(case, result):
    """Per vessel: the midpoint's pressure [mmHg] and flow [ml/s] over the last cycle."""
    out = {}
    for v in case.network.vessels:
        k = result.midpoint(v.name)
        out[v.name] = (result.probe_p[k] / 1333.22, result.probe_q[k])
    return out


def _run(case):
    r = simulate(case, store_fields=False)
    assert r.converged
    return r, _midpoints(case, r)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("substeps")
    out = {}
    for name, kw in {"lts": {}, "single": {"subcycle": False}, "single_half": {"subcycle": False, "cfl": 0.45},
                     "fine": {"dz": 0.05, "subcycle": False}}.items():
        (d / name).mkdir()
        case = _case(d / name, **kw)
        out[name] = (case, *_run(case))
    return out


def test_the_tapered_vessels_take_substeps_and_the_rest_a_step_three_times_longer(runs):
    case_l, lts, _ = runs["lts"]
    case_s, single, _ = runs["single"]
    assert single.substeps == 1 and single.substepped_vessels == []
    assert lts.substeps >= 2
    assert set(lts.substepped_vessels) >= {"TAP", "TT"}
    assert "ICA" not in lts.substepped_vessels and "A" not in lts.substepped_vessels
    # the rest's step: dx / (|u| + c) of 1 mm cells, against the tapered vessels' 0.3 mm
    assert lts.dt_s > 2.5 * single.dt_s
    per_cycle_l = lts.cell_updates / lts.cycles
    per_cycle_s = single.cell_updates / single.cycles
    assert per_cycle_l < per_cycle_s / 1.5
    # every substepped vessel's Courant number stays within the bound: the plan's substep is within cfl
    sim = prepare(case_l)
    fast = sim.plan.fast
    assert np.all(sim.dt / sim.plan.substeps <= case_l.solver.cfl * sim.segment_bounds[fast] * (1 + 1e-12))
    assert np.all(sim.dt <= case_l.solver.cfl * sim.segment_bounds[~fast] * (1 + 1e-12))


def test_substeps_keep_the_one_step_solution(runs):
    """Same grid, same physics: the only difference is the coupling of the substeps at the tapered vessels'
    junctions and outlet (their one-step neighbours interpolated in time). Waveforms agree to a small fraction
    of the pulse, means to far better than the grid's own error below."""
    _, lts, m_l = runs["lts"]
    _, single, m_s = runs["single"]
    t_l = lts.t_s
    t_s = single.t_s
    for name in m_s:
        p_l, q_l = m_l[name]
        p_s, q_s = m_s[name]
        p_li = np.interp(t_s, t_l, p_l, period=1.0)
        q_li = np.interp(t_s, t_l, q_l, period=1.0)
        pulse = np.ptp(p_s)
        assert np.max(np.abs(p_li - p_s)) < 0.02 * pulse, name
        assert np.max(np.abs(q_li - q_s)) < 0.02 * max(np.ptp(q_s), 0.1), name
        assert p_l.mean() == pytest.approx(p_s.mean(), rel=1e-3), name
        assert abs(q_l.mean() - q_s.mean()) <= 1e-3 * max(abs(q_s.mean()), 0.55), name
    # what goes in comes out: the cycle's mean outflow balances the mean inflow as in the one-step run
    assert lts.mass_balance_error < max(10 * single.mass_balance_error, 1e-4)


def test_substeps_keep_means_within_half_a_percent_of_a_fine_grid(runs):
    _, _, m_l = runs["lts"]
    _, _, m_f = runs["fine"]
    q_in = 5.5
    for name in m_f:
        p_l, q_l = m_l[name]
        p_f, q_f = m_f[name]
        assert p_l.mean() == pytest.approx(p_f.mean(), rel=5e-3), name
        assert abs(q_l.mean() - q_f.mean()) <= 5e-3 * max(abs(q_f.mean()), 0.1 * q_in), name


def test_substeps_change_means_less_than_halving_the_one_step(runs):
    """The one-step scheme's mean pressures themselves depend on its step at a fixed grid (the Courant number
    sets Lax-Wendroff's error and where the end characteristics' feet fall: 0.15 mmHg in B between cfl 0.9
    and 0.45). The substeps move every mean by less than that."""
    _, _, m_l = runs["lts"]
    _, _, m_s = runs["single"]
    _, _, m_h = runs["single_half"]
    worst_sub = max(abs(m_l[n][0].mean() - m_s[n][0].mean()) for n in m_s)
    worst_half = max(abs(m_h[n][0].mean() - m_s[n][0].mean()) for n in m_s)
    print(f"\nmean pressures [mmHg]: substepped - one step {worst_sub:.4f}, one step at cfl 0.45 - 0.9 "
          f"{worst_half:.4f}")
    assert worst_sub < worst_half


def test_a_cfl_violation_with_substeps_lowers_every_bound_and_runs_again(runs):
    """The start's bounds 1.6 times too optimistic (the waves faster than it expected): the run meets the CFL
    bound, lowers every segment's bound by the factor seen where it failed, plans again and converges."""
    case, _, _ = runs["lts"]
    sim = prepare(case.with_changes(solver=case.solver.replace(cfl_check_every=1)))
    sim._set_time_step(sim._plan(sim.segment_bounds * 1.6))
    assert sim.plan.subcycled
    r = sim.run(store_fields=False)
    assert r.converged and r.dt_reductions >= 1 and r.substeps >= 2
    assert sim.dt <= case.solver.cfl * sim.segment_bounds[~sim.plan.fast].min() * (1 + 1e-12)
