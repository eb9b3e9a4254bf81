"""Territory demand (boundaries/demand.py): who draws what, who supplies it, and what a patient.yaml may ask.
The demands are Zarrinkoob et al. 2015's shares (per side MCA 0.21, ACA 0.12, PCA 0.08) of 717 ml/min and
Murray's law; the checks here are on the rule and on the solver's mean model it is sized on (no
simulation: tests/accuracy/test_demand.py runs the simulations)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from cow_pipeline.boundaries.demand import CAROTID_PRESSURE_CSV
from cow_pipeline.cases import build_cases
from cow_pipeline.errors import InputError
from cow_pipeline.physics.boundary import ClosedEnd, PressureBoundary, PressureSource
from cow_pipeline.solver.start import mean_flow

CIRCLE = Path(__file__).resolve().parents[1] / "data" / "networks" / "circle.csv"
TOTAL_ML_S = 717.0 / 60.0
SHARE = {"MCA": 0.21, "ACA": 0.12, "PCA": 0.08}
MMHG = 1333.22


def _patient(tmp_path, table: str, demand: str = "{}", extra: str = "") -> Path:
    (tmp_path / "vessels.csv").write_text(table)
    (tmp_path / "patient.yaml").write_text(
        f"patient: p\nvessel_table: vessels.csv\nsolver: {{dz_cm: 0.1}}\ndemand: {demand}\n{extra}")
    return tmp_path / "patient.yaml"


def _edit(rows_out=(), add=""):
    lines = [ln for ln in CIRCLE.read_text().splitlines() if ln.split(",")[0] not in rows_out]
    return "\n".join(lines) + "\n" + add


def _demand(case) -> dict:
    return case.metadata["demand"]


def test_every_territory_draws_its_share_and_the_sources_supply_it(tmp_path):
    """The complete circle: each territory's one outlet demands its share of 717 ml/min, the three trunk
    inlets are pressure sources, and the mean model the solver starts from meets every demand exactly."""
    case = build_cases(_patient(tmp_path, CIRCLE.read_text()))[0]
    d = _demand(case)
    want = {f"{s}-{a}": SHARE[a] * TOTAL_ML_S for s in "RL" for a in SHARE}
    got = {t["territory"]: t["demand_ml_s"] for t in d["territories"]}
    assert got == pytest.approx(want, rel=1e-12)
    assert {t["status"] for t in d["territories"]} == {"met"} and d["missing"] == [] and d["limited"] == []
    assert sorted(b.node for b in case.boundaries if isinstance(b, PressureSource)) == ["in_b", "in_l", "in_r"]
    flow = mean_flow(case)
    out = {b.node: flow.q_ml_s[v.name] for b in case.outlets for v in case.network.vessels if v.to_node == b.node}
    node_of = {"R-MCA": "o_rmca", "L-MCA": "o_lmca", "R-ACA": "o_raca", "L-ACA": "o_laca", "R-PCA": "o_rpca",
               "L-PCA": "o_lpca"}
    assert {t: out[n] for t, n in node_of.items()} == pytest.approx(want, rel=1e-9)
    # a trunk carrying its nominal (Murray) share has its inlet at the population mean pressure, 93 mmHg
    inflow = {r["node"]: r for r in d["inlets"]}
    assert sum(r["expected_ml_s"] for r in inflow.values()) == pytest.approx(sum(want.values()), rel=1e-9)
    for r in inflow.values():
        p_inlet = flow.p_end[r["node"]] / MMHG
        assert p_inlet == pytest.approx(93.0 + 5.0 * (1 - r["expected_ml_s"] / r["nominal_ml_s"]), abs=1e-6)


def test_outlets_of_one_territory_share_by_murrays_law(tmp_path):
    """Two R-MCA branches of radii 1.2 and 0.6 mm share the R-MCA's demand 8 : 1 (r^3)."""
    table = _edit(add="R-M2a,R-MCA,o_rmca,o_m2a,10,1.2,1.2,x\nR-M2b,R-MCA,o_rmca,o_m2b,10,0.6,0.6,x\n")
    case = build_cases(_patient(tmp_path, table))[0]
    rows = {r["vessel"]: r["demand_ml_s"] for r in _demand(case)["outlets"]}
    q = SHARE["MCA"] * TOTAL_ML_S
    assert rows["R-M2a"] == pytest.approx(q * 8 / 9, rel=1e-12) and rows["R-M2b"] == pytest.approx(q / 9, rel=1e-12)


def test_a_third_a2_shares_the_two_acas_demand(tmp_path):
    """A third A2 from the AComm (label A2-3rd): the ACAs' 2 x 12 % is shared by r^3 among the three A2s."""
    table = _edit(add="A2-3rd,A2-3rd,a_r,o_a23,12,0.8,0.8,x\n")
    rows = {r["vessel"]: r["demand_ml_s"] for r in _demand(build_cases(_patient(tmp_path, table))[0])["outlets"]}
    w = {"R-A2": 1.1**3, "L-A2": 1.1**3, "A2-3rd": 0.8**3}
    for name, wi in w.items():
        assert rows[name] == pytest.approx(2 * SHARE["ACA"] * TOTAL_ML_S * wi / sum(w.values()), rel=1e-12)


def test_a_branch_without_a_territory_draws_what_a_territory_branch_of_its_size_draws(tmp_path):
    """An ophthalmic-like branch of the R-ICA (no territory label): its demand per r^3 is the system's territory
    outlets' demand per r^3."""
    table = _edit(add="OphA,,j_r,o_oph,10,0.6,0.6,x\n")
    rows = {r["vessel"]: r for r in _demand(build_cases(_patient(tmp_path, table))[0])["outlets"]}
    terr = [r for r in rows.values() if r["category"] != "other"]
    per_r3 = sum(r["demand_ml_s"] for r in terr) / sum({"R-MCA": 1.5, "L-MCA": 1.5, "R-A2": 1.1, "L-A2": 1.1,
                                                       "R-P2": 1.0, "L-P2": 1.0}[r["vessel"]] ** 3 for r in terr)
    assert rows["OphA"]["category"] == "other"
    assert rows["OphA"]["demand_ml_s"] == pytest.approx(per_r3 * 0.6**3, rel=1e-12)


def test_a_missing_territory_draws_nothing_and_is_named(tmp_path):
    """A crop without the left P2: the L-PCA draws nothing, the total demand drops by exactly its share."""
    case = build_cases(_patient(tmp_path, _edit(rows_out=("L-P2",))))[0]
    d = _demand(case)
    assert d["missing"] == ["L-PCA"]
    assert sum(t["demand_ml_s"] for t in d["territories"]) == pytest.approx((1 - 0.18 - 0.08) * TOTAL_ML_S, rel=1e-12)


def test_an_outlet_block_keeps_its_own_condition_beside_demand(tmp_path):
    """The R-MCA's outlet given as a block: it keeps its Windkessel, its territory is neither sized nor
    missing, and the other territories draw their demand."""
    extra = ("outlets: [{vessel: R-MCA, kind: windkessel3, R1_dyn_s_cm5: 11600, R2_dyn_s_cm5: 12300, "
             "C_cm5_dyn: 7.87e-5, p_out_mmHg: 10}]\n")
    case = build_cases(_patient(tmp_path, CIRCLE.read_text(), extra=extra))[0]
    d = _demand(case)
    assert case.boundary_at("o_rmca").R1_dyn_s_cm5 == 11600 and d["missing"] == []
    status = {t["territory"]: t["status"] for t in d["territories"]}
    assert status["R-MCA"] == "given (an outlet block)" and status["L-MCA"] == "met"


def test_the_pieces_of_one_label_add_no_flow(tmp_path):
    """The L-ICA in two pieces (a gap in the label map): the proximal piece reaches no territory, so both its
    ends are closed and it adds no flow; its distal piece is the left trunk."""
    table = _edit(rows_out=("L-ICA",), add="L-ICA-1,L-ICA,in_l1,g1,8,2.2,2.2,x\nL-ICA-2,L-ICA,in_l2,j_l,10,2.2,2.2,x\n")
    case = build_cases(_patient(tmp_path, table))[0]
    # the piece's inlet is a trunk's (a source that carries nothing); its other end, a trunk's cut end, is closed
    assert isinstance(case.boundary_at("g1"), ClosedEnd) and isinstance(case.boundary_at("in_l1"), PressureSource)
    flow = mean_flow(case)
    assert abs(flow.q_ml_s["L-ICA-1"]) < 1e-9
    assert sum(r["expected_ml_s"] for r in _demand(case)["inlets"]) == pytest.approx(0.82 * TOTAL_ML_S, rel=1e-9)
    assert any("L-ICA-1" in u["vessels"] for u in _demand(case)["unperfused"])


def test_a_piece_no_trunk_feeds_is_held_and_its_territory_not_reached(tmp_path):
    """Without the AComm and the left A1, the left A2 is a piece of its own with no trunk: it is held at the
    mean pressure with no flow, and the L-ACA is reported not reached."""
    table = _edit(rows_out=("AComm", "L-A1"), add="")
    case = build_cases(_patient(tmp_path, table))[0]
    d = _demand(case)
    assert "L-ACA" in d["not_reached"] and any("L-A2" in u["vessels"] for u in d["unperfused"])
    held = [b for b in case.boundaries if isinstance(b, PressureBoundary)]
    assert [b.node for b in held] in (["a_l"], ["o_laca"])
    assert abs(mean_flow(case).q_ml_s["L-A2"]) < 1e-9


def test_an_outlet_the_network_cannot_feed_at_a_physiological_pressure_is_limited(tmp_path):
    """The R-MCA through a 0.3 mm segment, with Poiseuille friction (power law, gamma 2: the steady flow's own
    profile): at its 2.5 ml/s demand its pressure would fall far below the lower limit (60 mmHg), so it is
    held at its fully dilated resistance. The record names the segment, and at the radius it says the
    segment would need (its drop scaled as r^-4), the same demand is met at 60 mmHg or a little above: the
    estimate keeps the segment's mean area as it was, and a segment carrying its flow at a higher pressure
    distends, so the radius is on the safe side."""
    poiseuille = "friction: {profile: power_law, gamma: 2}\n"
    table = _edit(rows_out=("R-MCA",), add="R-MCA,R-MCA,j_r,k,5,0.3,0.3,x\nR-M1,R-MCA,k,o_rmca,10,1.5,1.5,x\n")
    case = build_cases(_patient(tmp_path, table, extra=poiseuille))[0]
    d = _demand(case)
    (lim,) = d["limited"]
    assert lim["limiting_vessel"] == "R-MCA" and lim["r_mm"] == pytest.approx(0.3)
    assert lim["expected_ml_s"] < lim["demand_ml_s"] and lim["p_at_demand_mmHg"] < 60.0
    assert next(t for t in d["territories"] if t["territory"] == "R-MCA")["status"] == "limited"
    r = lim["r_needed_mm"]
    wider = _edit(rows_out=("R-MCA",), add=f"R-MCA,R-MCA,j_r,k,5,{r},{r},x\nR-M1,R-MCA,k,o_rmca,10,1.5,1.5,x\n")
    (tmp_path / "wider").mkdir()
    case2 = build_cases(_patient(tmp_path / "wider", wider, extra=poiseuille))[0]
    at = next(o for o in _demand(case2)["outlets"] if o["vessel"] == "R-M1")
    assert not _demand(case2)["limited"] and at["expected_ml_s"] == pytest.approx(lim["demand_ml_s"], rel=1e-9)
    assert 60.0 <= mean_flow(case2).p_end[at["node"]] / MMHG < 66.0


def test_age_lowers_the_total_by_2_6_ml_min_per_year(tmp_path):
    """age_years 77 (30 years above the cohort's 47): 717 - 78 = 639 ml/min shared the same way."""
    d = _demand(build_cases(_patient(tmp_path, CIRCLE.read_text(), "{age_years: 77}"))[0])
    assert d["total_ml_s"] == pytest.approx((717 - 2.6 * 30) / 60, rel=1e-12)


def test_a_user_pressure_waveform_sets_the_sources_shape(tmp_path):
    shutil.copy(CAROTID_PRESSURE_CSV, tmp_path / "p.csv")
    case = build_cases(_patient(tmp_path, CIRCLE.read_text(), "{inlets: {waveform_csv: p.csv, mean_pressure_mmHg: 100}}"))[0]
    src = next(b for b in case.boundaries if isinstance(b, PressureSource))
    assert src.waveform.mean() / MMHG == pytest.approx(105.0, rel=1e-6)  # the inlet's 100 plus the 5 mmHg drop


@pytest.mark.parametrize("demand, extra, field", [
    ("{shares: {R-MCA: 0.6, L-MCA: 0.6}}", "", "demand.shares"),
    ("{shares: {R-MCA: 1.5}}", "", "demand.shares.R-MCA"),
    ("{shares: {R-ICA: 0.2}}", "", "demand.shares.R-ICA"),
    ("{total_ml_s: -3}", "", "demand.total_ml_s"),
    ("{total_ml_s: 12, age_years: 40}", "", "demand.age_years"),
    ("{age_years: 5}", "", "demand.age_years"),
    ("{outlets: {min_pressure_mmHg: 8}}", "", "demand.outlets.min_pressure_mmHg"),
    ("{outlets: {tree: {lrr: 40}}}", "", "demand.outlets.tree"),
    ("{inlets: {waveform_csv: nope.csv}}", "", "demand.inlets.waveform_csv"),
    ("{totl_ml_s: 12}", "", "demand"),
    ("{}", "inlets_auto: {waveform_csv: x.csv}\n", "inlets_auto"),
    ("{}", "outlets_auto: {mean_pressure_mmHg: 90}\n", "outlets_auto"),
])
def test_a_demand_block_that_contradicts_itself_is_refused_naming_the_field(tmp_path, demand, extra, field):
    with pytest.raises(InputError) as e:
        build_cases(_patient(tmp_path, CIRCLE.read_text(), demand, extra))
    assert f"field '{field}" in str(e.value), str(e.value)


def test_a_network_with_no_territory_is_refused(tmp_path):
    table = "name,label,from,to,length_mm,r_proximal_mm,r_distal_mm\nV1,,a,b,30,2,2\nV2,,b,c,20,1.5,1.5\nV3,,b,d,20,1,1\n"
    with pytest.raises(InputError) as e:
        build_cases(_patient(tmp_path, table))
    assert "no outlet of the network belongs to a territory" in str(e.value)


def test_outlet_windkessels_split_as_declared(tmp_path):
    """R1 = 0.49 of the outlet's resistance (Kang 2023 Table 5.1) and R2 C = tau (1 s)."""
    case = build_cases(_patient(tmp_path, CIRCLE.read_text()))[0]
    for b in case.outlets:
        R = b.R1_dyn_s_cm5 + b.R2_dyn_s_cm5
        assert b.R1_dyn_s_cm5 / R == pytest.approx(0.49, rel=1e-12)
        assert R * b.C_cm5_dyn == pytest.approx(1.0, rel=1e-12)
