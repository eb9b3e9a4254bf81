"""Flows that follow territory demand, simulated (boundaries/demand.py): the periodic state of the 1-D solver
against the demands the rule sets, on a synthetic complete circle of Willis (tests/data/networks/circle.csv:
both ICAs and the basilar, MCAs, A1/A2 with an AComm, P1/P2 with both PComms) and on the same circle cut
into separate systems, without a P1 (a fetal PCA), without a territory, and with a label in two pieces.

The numbers come from outside the code: Zarrinkoob et al. 2015's territory shares of 717 ml/min (per side
MCA 0.21, ACA 0.12, PCA 0.08) and conservation of mass. The outlets are sized on the solver's own mean model;
the simulation adds the waves and the nonlinear terms, which move the mean flows by much less than 1 %.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from cow_pipeline.boundaries.ends import systems
from cow_pipeline.cases import build_cases
from cow_pipeline.solver.periodic import simulate

CIRCLE = Path(__file__).resolve().parents[1] / "data" / "networks" / "circle.csv"
Q = 717.0 / 60.0
DEMAND = {f"{s}-{a}": share * Q for s in "RL" for a, share in (("MCA", 0.21), ("ACA", 0.12), ("PCA", 0.08))}
OUTLET = {"R-MCA": "o_rmca", "L-MCA": "o_lmca", "R-ACA": "o_raca", "L-ACA": "o_laca", "R-PCA": "o_rpca",
          "L-PCA": "o_lpca"}


def _run(tmp_path, rows_out=(), add=""):
    lines = [ln for ln in CIRCLE.read_text().splitlines() if ln.split(",")[0] not in rows_out]
    (tmp_path / "vessels.csv").write_text("\n".join(lines) + "\n" + add)
    (tmp_path / "patient.yaml").write_text("patient: p\nvessel_table: vessels.csv\nsolver: {dz_cm: 0.1}\ndemand: {}\n")
    case = build_cases(tmp_path / "patient.yaml")[0]
    res = simulate(case, store_fields=False)
    assert res.converged
    return case, res


def _inflow(case, res, nodes=None) -> float:
    return -sum(res.boundary_mean_flow[b.node] for b in case.inlets if nodes is None or b.node in nodes)


def test_demand_met_in_a_complete_circle(tmp_path):
    """Every outlet's simulated mean flow is its territory's demand within 1 %, and the inflow is their sum."""
    case, res = _run(tmp_path)
    got = {t: res.boundary_mean_flow[n] for t, n in OUTLET.items()}
    assert got == pytest.approx(DEMAND, rel=0.01)
    assert _inflow(case, res) == pytest.approx(sum(DEMAND.values()), rel=0.01)


def test_each_separate_system_draws_its_own_demand(tmp_path):
    """Without the AComm and both PComms the circle falls into three systems (each carotid with its MCA and
    ACA, the basilar with both PCAs): each system's inflow is its own outlets' demand within 1 %."""
    case, res = _run(tmp_path, rows_out=("AComm", "R-PComm", "L-PComm"))
    system = systems(case.network)
    for trunk, territories in (("in_r", ("R-MCA", "R-ACA")), ("in_l", ("L-MCA", "L-ACA")),
                               ("in_b", ("R-PCA", "L-PCA"))):
        mine = {b.node for b in case.inlets if system[b.node] == system[trunk]}
        assert _inflow(case, res, mine) == pytest.approx(sum(DEMAND[t] for t in territories), rel=0.01), trunk


def test_a_fetal_pca_draws_its_demand_through_the_pcomm(tmp_path):
    """Without the right P1 the right PCA is fed from the right ICA: its demand arrives through the R-PComm
    (mass balance at the PCA's junction), within 1 %."""
    case, res = _run(tmp_path, rows_out=("R-P1",))
    pcomm = res.summary()["vessels"]["R-PComm"]["q_mean_ml_s"]  # from the ICA junction to the PCA's
    assert pcomm == pytest.approx(DEMAND["R-PCA"], rel=0.01)
    assert res.boundary_mean_flow["o_rpca"] == pytest.approx(DEMAND["R-PCA"], rel=0.01)


def test_a_territory_outside_the_image_lowers_the_inflow_by_exactly_its_demand(tmp_path):
    """A crop without the left P2: the left PCA draws nothing, so the total inflow is the complete circle's
    less the L-PCA's demand (within 1 % of the total), and the case says the territory is missing."""
    case, res = _run(tmp_path, rows_out=("L-P2",))
    assert case.metadata["demand"]["missing"] == ["L-PCA"]
    assert _inflow(case, res) == pytest.approx(sum(DEMAND.values()) - DEMAND["L-PCA"], rel=0.01)


def test_a_label_in_two_pieces_adds_no_flow(tmp_path):
    """The left ICA in two pieces (a gap in a label map): the proximal piece reaches no territory and carries no
    mean flow, and the total inflow is the complete circle's."""
    case, res = _run(tmp_path, rows_out=("L-ICA",), add="L-ICA-1,L-ICA,in_l1,g1,8,2.2,2.2,x\n"
                                                       "L-ICA-2,L-ICA,in_l2,j_l,10,2.2,2.2,x\n")
    assert abs(res.summary()["vessels"]["L-ICA-1"]["q_mean_ml_s"]) < 1e-4
    assert _inflow(case, res) == pytest.approx(sum(DEMAND.values()), rel=0.01)
