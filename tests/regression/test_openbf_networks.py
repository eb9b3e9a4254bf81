"""openBF networks imported and run: Alastruey 2007 circle of Willis and ADAN56.

Alastruey J, Parker KH, Peiro J, Byrd SM, Sherwin SJ. Modelling the circle of Willis to assess the effects
of anatomical variations and occlusions on cerebral flows. J Biomech 2007; 40:1794-1805 (33 arteries,
both loops of the circle, 11 Windkessel outlets); ADAN56 as in Boileau et al. 2015 benchmark 6. Both as
encoded in INSIGNEO/openBF, copied to tests/data/openbf (README there).

Both run as the files ask (openBF's Ccfl = 0.9 -> solver.cfl; the time step then follows the solver's
CFL bound over the cycle's expected pressures).

Timings here (one core): circle of Willis to its periodic state at the file's resolution, 3 cycles (8 before the
periodic start of issue 7), a few seconds; ADAN56, 2 cycles,
about 3 s including set-up. Neither needs the `slow` mark.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from cow_pipeline.io.openbf import OpenBFWarning, load_openbf
from cow_pipeline.physics.boundary import Windkessel3
from cow_pipeline.solver import simulate
from cow_pipeline.units import MMHG_DYN_CM2, PA_S_M3_DYN_S_CM5

DATA = Path(__file__).resolve().parents[1] / "data" / "openbf"


def _load(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OpenBFWarning)  # gamma profile, digitised inlet: unit-tested
        return load_openbf(DATA / f"{name}.yaml")


@pytest.fixture(scope="module")
def cow():
    case = _load("circle_of_willis")
    assert case.solver.cfl == 0.9  # openBF's Ccfl, as given
    return case, simulate(case, store_fields=False)


def test_circle_of_willis_reaches_its_periodic_state(cow):
    case, r = cow
    assert r.converged and r.cycles <= 20, r.history
    print(f"\ncircle of Willis: {r.cycles} cycles, {r.wall_time_s:.1f} s, dt {r.dt_s:.3g} s, "
          f"mass balance {r.mass_balance_error:.2e}")


def test_circle_of_willis_mass_balance(cow):
    """Inflow against the 11 outflows over the last cycle, at the periodic state: < 0.1 %."""
    case, r = cow
    assert r.mass_balance_error < 1e-3
    inflow = -r.boundary_mean_flow["1"]
    assert inflow == pytest.approx(case.inlets[0].waveform.mean(), rel=1e-3)
    outflow = sum(q for n, q in r.boundary_mean_flow.items() if n != "1")
    assert outflow == pytest.approx(inflow, rel=1e-3)


def test_circle_of_willis_outlets_follow_the_papers_total_resistances(cow):
    """Each outlet's mean pressure over mean flow is the paper's total peripheral resistance RT (the file's
    R1, given alone), to 0.5 %: the Windkessels were read as Alastruey et al. meant them."""
    case, r = cow
    raw = {v["label"]: v for v in yaml.safe_load((DATA / "circle_of_willis.yaml").read_text())["network"]}
    n = 0
    for b in case.boundaries:
        if not isinstance(b, Windkessel3):
            continue
        v = next(v for v in case.network.vessels if v.to_node == b.node)
        rt = raw[v.name]["R1"] * PA_S_M3_DYN_S_CM5
        ratio = r.boundary_mean_pressure[b.node] / r.boundary_mean_flow[b.node]
        assert ratio == pytest.approx(rt, rel=5e-3), v.name
        n += 1
    assert n == 11


def test_circle_of_willis_mean_aortic_pressure(cow):
    """Mean aortic pressure is at least mean inflow times the parallel total peripheral resistance
    (1 / sum 1/RT = 1.347e8 Pa s/m^3, times 95.70 ml/s = 96.7 mmHg: the arteries can only add resistance),
    and only a few per cent above it; a physiological ~100 mmHg."""
    case, r = cow
    cfg = yaml.safe_load((DATA / "circle_of_willis.yaml").read_text())["network"]
    r_par = 1.0 / sum(1.0 / (v["R1"] * PA_S_M3_DYN_S_CM5) for v in cfg if "R1" in v)
    assert r_par == pytest.approx(1.347e8 * PA_S_M3_DYN_S_CM5, rel=1e-3)
    q_in = -r.boundary_mean_flow["1"]
    k = r.midpoint("1-Ascendingaorta")
    p_mean = r.probe_p[k].mean()
    lower = q_in * r_par
    assert lower / MMHG_DYN_CM2 == pytest.approx(96.7, abs=0.2)
    assert lower <= p_mean <= 1.05 * lower, p_mean / MMHG_DYN_CM2


def test_circle_of_willis_symmetry_and_communicating_arteries(cow):
    """The network is left-right symmetric above the aortic arch but for the carotid lengths: the
    cerebral outflows agree left and right to 2 %, and the communicating arteries of the complete circle
    carry little net flow (under 5 % of an MCA's)."""
    case, r = cow

    def qm(name):
        return r.probe_q[r.midpoint(name)].mean()

    for left, right in [("23-L-MCA", "24-R-MCA"), ("29-L-ACA-A2", "30-R-ACA-A2"), ("32-L-PCA-P2", "33-R-PCA-P2")]:
        assert qm(left) == pytest.approx(qm(right), rel=0.02)
        assert qm(left) > 0
    q_mca = qm("23-L-MCA")
    for comm in ("31-ACoA", "19-L-PCoA", "20-R-PCoA"):
        assert abs(qm(comm)) < 0.05 * q_mca, comm


def test_adan56_runs_two_cycles():
    case = _load("adan56")
    assert case.solver.cfl == 0.9
    case = case.with_changes(solver=case.solver.replace(max_cycles=2, min_cycles=2))
    r = simulate(case, store_fields=False)
    assert r.cycles == 2
    assert np.all(np.isfinite(r.probe_p)) and np.all(np.isfinite(r.probe_q)) and np.all(r.probe_a > 0)
    k = r.midpoint("aortic_arch_I")
    p = r.probe_p[k] / MMHG_DYN_CM2
    assert 30 < p.min() < p.max() < 200
    assert -r.boundary_mean_flow["1"] == pytest.approx(case.inlets[0].waveform.mean(), rel=1e-3)
    print(f"\nADAN56: {r.n_cells} cells, 2 cycles in {r.wall_time_s:.1f} s "
          f"({r.wall_time_s / 2:.2f} s per cycle, {1e9 * r.wall_time_s / max(r.cell_updates, 1):.1f} ns per "
          f"node update), dt {r.dt_s:.3g} s, aortic pressure {p.min():.1f}-{p.max():.1f} mmHg")
