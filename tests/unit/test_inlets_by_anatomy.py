"""Inlets by anatomy (issue 13): `inlets_auto` shares a total cerebral flow between the inlet nodes as
Zarrinkoob et al. 2015 measured it (ICAs 72 %, vertebro-basilar 28 % of 717 ml/min), and an inlet named by
its label resolves to the piece of that label where blood enters."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from cow_pipeline.cases import build_cases
from cow_pipeline.errors import InputError
from cow_pipeline.physics.boundary import FlowInlet

# a small circle-like network in two systems: the circle (R-ICA-1, L-ICA, BA -> a junction -> MCA, PCA) and a
# separate proximal R-ICA piece (R-ICA-2), as a label map with a gap in the right ICA gives it
TABLE = """name,label,from,to,length_mm,r_proximal_mm,r_distal_mm
R-ICA-1,R-ICA,a,j,20,2.0,2.0
L-ICA,L-ICA,b,j,20,1.5,1.5
BA,BA,c,j,20,1.5,1.5
R-MCA,R-MCA,j,o1,20,1.2,1.2
R-PCA,R-PCA,j,o2,20,1.0,1.0
R-ICA-2,R-ICA,p,q,10,2.0,2.0
"""


def _folder(tmp_path: Path, patient_extra: str) -> Path:
    (tmp_path / "vessels.csv").write_text(TABLE)
    (tmp_path / "inflow.csv").write_text("t_s,q_ml_s\n0.0,1.0\n0.5,3.0\n1.0,1.0\n")
    (tmp_path / "patient.yaml").write_text(
        "patient: t\nvessel_table: vessels.csv\n"
        "outlets_auto: {kind: windkessel3, mean_pressure_mmHg: 85, p_out_mmHg: 10}\n" + patient_extra)
    return tmp_path / "patient.yaml"


def _inflows(case) -> dict[str, float]:
    return {b.node: b.mean_flow() for b in case.boundaries if isinstance(b, FlowInlet)}


def test_zarrinkoob_shares_by_inflow_class_and_area(tmp_path):
    case = build_cases(_folder(tmp_path, "inlets_auto: {waveform_csv: inflow.csv}\n"))[0]
    q = _inflows(case)
    total = 717.0 / 60.0  # ml/s
    # ICAs: 72 % split by area, r 2.0 and 1.5 mm; the basilar 28 %; the R-ICA's separate piece carries the
    # R-ICA's flow again (the same blood, across the gap)
    r_ica = 0.72 * total * 2.0**2 / (2.0**2 + 1.5**2)
    l_ica = 0.72 * total * 1.5**2 / (2.0**2 + 1.5**2)
    assert q["a"] == pytest.approx(r_ica, rel=1e-12)
    assert q["b"] == pytest.approx(l_ica, rel=1e-12)
    assert q["c"] == pytest.approx(0.28 * total, rel=1e-12)
    assert q["p"] == pytest.approx(r_ica, rel=1e-12)
    assert set(q) == {"a", "b", "c", "p"}  # inlets are the boundary nodes where a vessel starts


def test_given_flows_and_the_rest_by_share(tmp_path):
    case = build_cases(_folder(tmp_path, "inlets_auto: {waveform_csv: inflow.csv, total_ml_s: 12.0, "
                                         "flows_ml_s: {BA: 3.0}}\n"))[0]
    q = _inflows(case)
    assert q["c"] == pytest.approx(3.0, rel=1e-12)
    # what is left (9 ml/s) goes to the ICAs, all of it: the vertebro-basilar class is given
    assert q["a"] + q["b"] == pytest.approx(9.0, rel=1e-12)
    assert q["a"] / q["b"] == pytest.approx(2.0**2 / 1.5**2, rel=1e-12)


def test_waveform_shape_is_kept(tmp_path):
    case = build_cases(_folder(tmp_path, "inlets_auto: {waveform_csv: inflow.csv}\n"))[0]
    inl = {b.node: b for b in case.boundaries if isinstance(b, FlowInlet)}
    # the table's max/mean ratio is the same at every inlet: one shape scaled to each mean
    t = [0.1 * k for k in range(10)]
    ratios = {n: max(float(b.waveform(tk)) for tk in t) / b.mean_flow() for n, b in inl.items()}
    assert max(ratios.values()) - min(ratios.values()) < 1e-12
    assert not math.isclose(next(iter(ratios.values())), 1.0)


def test_inlet_named_by_label_resolves_to_each_entry_piece(tmp_path):
    extra = ("inlets:\n  - {vessel: R-ICA, waveform_csv: inflow.csv, mean_ml_s: 5.0}\n"
             "  - {vessel: L-ICA, waveform_csv: inflow.csv, mean_ml_s: 4.0}\n"
             "  - {vessel: BA, waveform_csv: inflow.csv, mean_ml_s: 2.0}\n")
    q = _inflows(build_cases(_folder(tmp_path, extra))[0])
    assert q == pytest.approx({"a": 5.0, "p": 5.0, "b": 4.0, "c": 2.0}, rel=1e-12)


def test_label_mixed_with_auto(tmp_path):
    extra = ("inlets:\n  - {vessel: BA, waveform_csv: inflow.csv, mean_ml_s: 2.0}\n"
             "inlets_auto: {waveform_csv: inflow.csv, total_ml_s: 10.0}\n")
    q = _inflows(build_cases(_folder(tmp_path, extra))[0])
    assert q["c"] == pytest.approx(2.0)
    # the remaining inlets are all ICAs: the whole total between them by area
    assert q["a"] + q["b"] == pytest.approx(10.0, rel=1e-12)


@pytest.mark.parametrize("extra,words", [
    ("inlets:\n  - {vessel: R-MCA-9, waveform_csv: inflow.csv}\n", ["inlets[0].vessel", "R-MCA-9", "labels:"]),
    ("inlets_auto: {waveform_csv: inflow.csv, flows_ml_s: {X-ICA: 3}}\n", ["inlets_auto.flows_ml_s.X-ICA"]),
    ("inlets_auto: {waveform_csv: inflow.csv, total_ml_s: 5, flows_ml_s: {BA: 6}}\n", ["leave nothing"]),
    ("inlets_auto: {waveform_csv: inflow.csv, totl_ml_s: 5}\n", ["did you mean 'total_ml_s'"]),
    ("description: no inflow at all\n", ["no inflow", "inlets_auto"]),
    ("inlets:\n  - {vessel: R-ICA-1, waveform_csv: inflow.csv}\ninlets_auto: {waveform_csv: inflow.csv}\n"
     "outlets: [{node: a, kind: resistance, R_dyn_s_cm5: 1000}]\n", ["node 'a'"]),
])
def test_bad_inlets_are_named(tmp_path, extra, words):
    with pytest.raises(InputError) as e:
        build_cases(_folder(tmp_path, extra))
    for w in words:
        assert w in str(e.value), str(e.value)


# ---------------------------------------------------------------------------- outlets_auto: pressure_at
Y_TABLE = """name,label,from,to,length_mm,r_proximal_mm,r_distal_mm
P,,in,j,50,2.0,2.0
D1,,j,o1,40,1.5,1.5
D2,,j,o2,30,1.0,1.0
"""


def test_pressure_at_inlets_subtracts_the_poiseuille_drop(tmp_path):
    """With Poiseuille friction (power law, gamma = 2) each vessel's mean resistance is 8 pi mu L / A^2 at its
    mean area: the outlets' total resistances must leave the inlet, not the outlets, at the target mean
    pressure. Stiff walls (E h / r0 = 1e9 dyn/cm^2) and static-pressure junctions keep the mean state a
    Poiseuille network; the area at a vessel's mean pressure p is Olufsen's tube law (thesis (2.10)),
    A = A0 / (1 - 3 p / (4 E h / r0))^2 (2e-4 above A0 at 90 mmHg), which the solver's mean model uses."""
    (tmp_path / "vessels.csv").write_text(Y_TABLE)
    (tmp_path / "patient.yaml").write_text(
        "patient: y\nvessel_table: vessels.csv\nblood: {density_g_cm3: 1.06, viscosity_g_cm_s: 0.04}\n"
        "friction: {profile: power_law, gamma: 2}\nwall: {law: olufsen, k1_dyn_cm2: 0, k3_dyn_cm2: 1.0e+9}\n"
        "solver: {junction_pressure: static}\n"
        "inlets: [{node: in, fourier: {period_s: 1.0, a: [6.0]}}]\n"
        "outlets_auto: {kind: windkessel3, mean_pressure_mmHg: 90, p_out_mmHg: 10, pressure_at: inlets}\n")
    case = build_cases(tmp_path / "patient.yaml")[0]
    mu, mmhg, f = 0.04, 1333.22, 1.0e9
    q1 = 6.0 * 1.5**3 / (1.5**3 + 1.0**3)  # Murray's r^3 split
    q2 = 6.0 - q1

    def R(L_mm, r_mm, p):  # Poiseuille at the area of the mean pressure p
        A = math.pi * (r_mm / 10) ** 2 / (1 - 3 * p / (4 * f)) ** 2
        return 8 * math.pi * mu * (L_mm / 10) / A**2

    p_in = 90 * mmhg
    p_j = p_o1 = p_o2 = p_in
    for _ in range(20):  # the pressures and the areas they give, to their fixed point
        p_j = p_in - R(50, 2.0, 0.5 * (p_in + p_j)) * 6.0
        p_o1 = p_j - R(40, 1.5, 0.5 * (p_j + p_o1)) * q1
        p_o2 = p_j - R(30, 1.0, 0.5 * (p_j + p_o2)) * q2
    want = {"o1": (p_o1 - 10 * mmhg) / q1, "o2": (p_o2 - 10 * mmhg) / q2}
    got = {b.node: b.R1_dyn_s_cm5 + b.R2_dyn_s_cm5 for b in case.boundaries if b.node in want}
    assert got == pytest.approx(want, rel=1e-6)


def test_pressure_at_inlets_refuses_a_tree_that_takes_the_whole_drop(tmp_path):
    (tmp_path / "vessels.csv").write_text(Y_TABLE.replace("2.0,2.0", "0.2,0.2"))
    (tmp_path / "patient.yaml").write_text(
        "patient: y\nvessel_table: vessels.csv\n"
        "inlets: [{node: in, fourier: {period_s: 1.0, a: [6.0]}}]\n"
        "outlets_auto: {kind: windkessel3, mean_pressure_mmHg: 90, p_out_mmHg: 10, pressure_at: inlets}\n")
    with pytest.raises(InputError) as e:
        build_cases(tmp_path / "patient.yaml")
    assert "outlets_auto.pressure_at" in str(e.value) and "vessel 'D" in str(e.value)


def test_a_trunk_wide_outlet_is_named(tmp_path):
    """A whole-brain tree cut at the circle: the other ICA ends as a leaf as wide as the inlet and takes most
    of the flow by Murray's law; the warning names it."""
    table = ("name,label,from,to,length_mm,r_proximal_mm,r_distal_mm\n"
             "ICA,,in,j,20,2.0,2.0\nother_ICA,,j,o1,20,2.0,2.0\nMCA,,j,o2,20,1.0,1.0\nACA,,j,o3,20,0.8,0.8\n")
    (tmp_path / "vessels.csv").write_text(table)
    (tmp_path / "patient.yaml").write_text(
        "patient: y\nvessel_table: vessels.csv\ninlets: [{node: in, fourier: {period_s: 1.0, a: [6.0]}}]\n"
        "outlets_auto: {kind: windkessel3, mean_pressure_mmHg: 90, p_out_mmHg: 10}\n")
    with pytest.warns(UserWarning, match="vessel 'other_ICA'.*inflow trunk") as caught:
        build_cases(tmp_path / "patient.yaml")
    named = [str(w.message) for w in caught if "inflow trunk" in str(w.message)]
    assert len(named) == 1 and "MCA" not in named[0]  # the wide end alone, not the MCA or ACA
