"""The periodic start (issue 7): the mean state (resistances at the mean areas, total pressures), the
transmission-line network linearised about it for the inflow's harmonics, and the slow-mode correction
after the first cycle put the run at the periodic state (0.1 mmHg, 0.1 % mean flow) in at most 3 cycles
on these cases. (From the earlier lumped start, without the vessels' compliance, the Boileau aortic
bifurcation needed 13 and the circle of Willis 8; without the slow-mode correction the circle of Willis
needs 5; with the slow RC mode alone and not its 1.8 Hz ringing, ADAN56 needs 4.) Not here: the tapered
vessel with the unmatched tree (lrr 50) takes 4; its change between cycles 2 and 3 is 0.108 mmHg, a
ringing of the tube between the inflow and the reflecting tree at 2.7 Hz and above, faster than the
correction can extrapolate (solver/slow_modes.py, MAX_TURNS)."""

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
    return next(c for c in build_cases(PATIENTS / patient / "patient.yaml") if c.metadata["scenario"] == scenario)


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
