"""The periodic start (issue 7): the mean state (resistances at the mean areas, total pressures), the
transmission-line network linearised about it for the inflow's harmonics, and the slow-mode correction
after the first cycle put the run at the periodic state (0.1 mmHg, 0.1 % mean flow) in at most 3 cycles
on these cases. (From the earlier lumped start, without the vessels' compliance, the Boileau aortic
bifurcation needed 13 and the circle of Willis 8; without the slow-mode correction the circle of Willis
needs 5; with the slow RC mode alone and not its 1.8 Hz ringing, ADAN56 needs 4; with the mean pressure
shared linearly along a vessel instead of as its resistance, the tapered vessel with the unmatched tree
needs 4.)"""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path

import pytest

from cow_pipeline.cases import build_cases
from cow_pipeline.io.openbf import load_openbf
from cow_pipeline.network import Network
from cow_pipeline.solver import simulate

ROOT = Path(__file__).resolve().parents[2]
OPENBF = ROOT / "tests" / "data" / "openbf"
PATIENTS = ROOT / "data" / "patients"


def patient_case(patient, scenario):
    return next(c for c in build_cases(PATIENTS / patient / "patient.yaml") if c.scenario == scenario)


def at_1mm(case):
    """An openBF case at the solver's default 1 mm spacing (openBF files give their own node counts)."""
    vessels = tuple(replace(v, n_nodes=None) for v in case.network.vessels)
    return case.with_changes(network=Network(vessels=vessels), solver=case.solver.replace(dz_cm=0.1, dt_s=None))


CASES = {
    "Boileau common carotid": lambda: load_openbf(OPENBF / "cca.yaml"),
    "Boileau aortic bifurcation": lambda: load_openbf(OPENBF / "ibif.yaml"),
    "thesis three-daughter, control": lambda: patient_case("kang2023_three_daughter", "mca_stenosis_00"),
    "thesis three-daughter, 90 % MCA stenosis": lambda: patient_case("kang2023_three_daughter", "mca_stenosis_90"),
    "thesis three-daughter, structured trees": lambda: patient_case("kang2023_three_daughter", "trees_mca_stenosis_00"),
    "thesis two-daughter, 75 % MCA stenosis": lambda: patient_case("kang2023_two_daughter", "mca_stenosis_75"),
    "Alastruey circle of Willis, dz 1 mm": lambda: at_1mm(load_openbf(OPENBF / "circle_of_willis.yaml")),
    "ADAN56, dz 1 mm": lambda: at_1mm(load_openbf(OPENBF / "adan56.yaml")),
    "thesis 3.4 tapered vessel, Windkessel": lambda: patient_case("kang2023_tapered_vessel", "windkessel"),
    "thesis 3.4 tapered vessel, R1 -20 %": lambda: patient_case("kang2023_tapered_vessel", "windkessel_R1_minus20"),
    "thesis 3.4 tapered vessel, matched tree": lambda: patient_case("kang2023_tapered_vessel",
                                                                    "structured_tree_matched"),
    "thesis 3.4 tapered vessel, unmatched tree (lrr 50)": lambda: patient_case("kang2023_tapered_vessel",
                                                                               "structured_tree"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_at_most_three_cycles(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        case = CASES[name]()
    case = case.with_changes(solver=case.solver.replace(probe_sampling="store", max_cycles=20))
    r = simulate(case, store_fields=False)
    print(f"{name}: {r.cycles} cycles, changes {[round(dp, 4) for dp, _ in r.history]} mmHg")
    assert r.converged and r.cycles <= 3


def test_steady_inflow_starts_at_the_steady_state():
    """With a steady inflow the mean solution is the solver's own steady state: along the thesis's tapered
    vessel (r 0.4 to 0.25 cm, 53.8 ml/s) the pressure falls with the resistance int rho K_R / A^2 dx and
    the Bernoulli term, 28.5 mmHg, five times faster at the narrow end than at the wide one. The first
    cycle from that start changes nothing."""
    case = patient_case("kang2023_tapered_vessel", "windkessel")
    inflow = [b for b in case.boundaries if b.role == "flow"]
    steady = replace(inflow[0].waveform, values=tuple(inflow[0].waveform.mean() for _ in inflow[0].waveform.values))
    boundaries = tuple(replace(b, waveform=steady) if b.role == "flow" else b for b in case.boundaries)
    case = case.with_changes(boundaries=boundaries, solver=case.solver.replace(
        probe_sampling="store", min_cycles=2, max_cycles=2, slow_mode_correction=False))
    r = simulate(case, store_fields=False)
    p = r.probe_p / 1333.22
    x = list(r.probe_x_cm)
    first, last = x.index(0.0), x.index(100.0)
    near_0, near_100 = x.index(10.0), x.index(90.0)
    print(f"change over a cycle {r.history[0][0]:.2e} mmHg; drop {p[first, 0] - p[last, 0]:.2f} mmHg; "
          f"first 10 cm {p[first, 0] - p[near_0, 0]:.2f}, last 10 cm {p[near_100, 0] - p[last, 0]:.2f} mmHg")
    assert r.history[0][0] < 1e-3
    assert p[near_100, 0] - p[last, 0] > 4 * (p[first, 0] - p[near_0, 0])
