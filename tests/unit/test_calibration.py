"""calibrate: blocks (calibration.py): the outlet-factor rule, the known answer of the linear fit, the
factors applied to every scenario, and each class of bad input. The full loop with simulations is in
tests/regression/test_calibration_loop.py (slow)."""

from __future__ import annotations

import json
import math
import shutil
import warnings
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from cow_pipeline import calibration as cal
from cow_pipeline.cases import build_cases
from cow_pipeline.cli import main
from cow_pipeline.errors import InputError
from cow_pipeline.boundaries.factors import scaled_outlet
from cow_pipeline.physics.boundary import ResistanceOutlet, Windkessel3

from ..conftest import PATIENTS

THESIS = PATIENTS / "kang2023_three_daughter"
OUTLETS = [
    {"vessel": "MCA", "kind": "windkessel3", "R1_dyn_s_cm5": 11600, "R2_dyn_s_cm5": 12300, "C_cm5_dyn": 7.87e-5},
    {"vessel": "ACA", "kind": "windkessel3", "R1_dyn_s_cm5": 17000, "R2_dyn_s_cm5": 15750, "C_cm5_dyn": 2.92e-4},
    {"vessel": "PComm", "kind": "windkessel3", "R1_dyn_s_cm5": 34000, "R2_dyn_s_cm5": 31500, "C_cm5_dyn": 5.84e-4},
]


def patient(tmp_path, calibrate, **over):
    """The thesis's three-daughter model (Table 5.1 outlets) in tmp_path with this calibrate: block."""
    for f in ("vessels.csv", "inflow_ica.csv"):
        shutil.copy(THESIS / f, tmp_path / f)
    d = {"patient": "p", "vessel_table": "vessels.csv",
         "inlets": [{"vessel": "ICA", "waveform_csv": "inflow_ica.csv", "period_s": 1.1}],
         "outlets": OUTLETS, "solver": {"dz_cm": 0.1, "junction_pressure": "static"},
         "scenarios": [{"name": "control"},
                       {"name": "mca_50", "stenoses": [{"vessel": "MCA", "at": "inlet", "area_reduction": 0.5,
                                                        "length_fraction": 0.25}]}],
         "calibrate": calibrate, **over}
    path = tmp_path / "patient.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    return path


def problem(tmp_path, calibrate, **over):
    return cal.check_calibrate_block(patient(tmp_path, calibrate, **over))


EACH = [{"kind": "resistance", "outlets": "each"}]


# ---- what a factor does ---------------------------------------------------------------------
def test_a_resistance_factor_scales_the_total_and_keeps_r1_when_growing():
    wk = Windkessel3(node="n", R1_dyn_s_cm5=1000.0, R2_dyn_s_cm5=3000.0, C_cm5_dyn=1e-4)
    up = scaled_outlet(wk, 2.5, 1.5)
    assert (up.R1_dyn_s_cm5, up.R2_dyn_s_cm5, up.C_cm5_dyn) == (1000.0, 9000.0, pytest.approx(1.5e-4))
    down = scaled_outlet(wk, 0.2)
    assert (down.R1_dyn_s_cm5, down.R2_dyn_s_cm5) == (pytest.approx(200.0), pytest.approx(600.0))
    assert scaled_outlet(ResistanceOutlet(node="n", R_dyn_s_cm5=50.0), 3.0).R_dyn_s_cm5 == 150.0
    with pytest.raises(ValueError, match="compliance"):
        scaled_outlet(ResistanceOutlet(node="n", R_dyn_s_cm5=50.0), 1.0, 2.0)


# ---- the known answer ------------------------------------------------------------------------
def test_the_linear_fit_recovers_the_factors_that_made_its_targets(tmp_path):
    """Targets made by the linear model itself at chosen factors (resistances 1.7, 0.8, 1.3 and compliance
    0.6) are recovered from factors 1 to 0.5 %, with no simulation."""
    block = {"targets": [{"quantity": q, "vessel": v, "value": 1.0, "tolerance": tol}
                         for q, v, tol in (("p_mean_mmHg", "MCA", 1e-3), ("flow_share", "MCA", 1e-5),
                                           ("flow_share", "ACA", 1e-5), ("p_sys_mmHg", "MCA", 1e-3))],
             "parameters": EACH + [{"kind": "compliance", "outlets": "all"}], "max_simulations": 0}
    prob = problem(tmp_path, block)
    chosen = np.log([1.7, 0.8, 1.3, 0.6])
    made = cal.linear_values(prob, chosen)
    prob.targets = [cal.Target(**{**t.__dict__, "value": float(v)}) for t, v in zip(prob.targets, made)]
    out = cal.run(prob, say=lambda line: None)
    assert out.simulations == 0 and out.converged
    assert np.exp(out.theta) == pytest.approx(np.exp(chosen), rel=5e-3)


def test_the_calibrated_factors_apply_to_every_scenario_and_sweep(tmp_path):
    path = patient(tmp_path, {"targets": [{"quantity": "p_mean_mmHg", "vessel": "MCA", "value": 85, "tolerance": 1}],
                              "parameters": [{"kind": "resistance", "outlets": "all"}]},
                   sweeps=[{"name": "c", "base": "control",
                            "axes": [{"outlet": "all", "parameter": "C_cm5_dyn", "factors": [2.0]}]}])
    record = {"outlets": {"mca_outlet": {"kind": "windkessel3", "resistance_factor": 2.0, "compliance_factor": 0.5}},
              "inflow_scale": 1.1}
    plain = {c.scenario: c for c in build_cases(path)}
    calibrated = {c.scenario: c for c in build_cases(path, calibration=record)}
    assert set(calibrated) == {"control", "mca_50", "c_C_cm5_dynx2"}
    for name, c in calibrated.items():
        b0, b = plain[name].boundary_at("mca_outlet"), c.boundary_at("mca_outlet")
        assert b.R1_dyn_s_cm5 + b.R2_dyn_s_cm5 == pytest.approx(2.0 * (b0.R1_dyn_s_cm5 + b0.R2_dyn_s_cm5))
        assert b.C_cm5_dyn == pytest.approx(0.5 * b0.C_cm5_dyn)
        assert c.boundary_at("aca_outlet") == plain[name].boundary_at("aca_outlet")
        assert c.inlets[0].mean_flow() == pytest.approx(1.1 * plain[name].inlets[0].mean_flow())
        assert c.network == plain[name].network  # the scenario's own change (its stenosis) only
    with pytest.raises(InputError, match="outlets.nowhere"):
        build_cases(path, calibration={"outlets": {"nowhere": {"kind": "windkessel3", "resistance_factor": 2.0,
                                                               "compliance_factor": 1.0}}})


# ---- bad input -------------------------------------------------------------------------------
def _message(tmp_path, block, **over):
    with pytest.raises(InputError) as e:
        problem(tmp_path, block, **over)
    msg = str(e.value)
    assert "patient.yaml" in msg and "accepted" in msg, msg
    return msg


def test_a_target_on_an_unknown_vessel_names_the_field_and_the_vessels(tmp_path):
    msg = _message(tmp_path, {"targets": [{"quantity": "p_mean_mmHg", "vessel": "M1", "value": 85, "tolerance": 1}],
                              "parameters": EACH})
    assert "calibrate.targets[0].vessel" in msg and "'M1'" in msg and "MCA" in msg


def test_an_unknown_key_is_named_with_the_accepted_keys(tmp_path):
    msg = _message(tmp_path, {"targets": [{"quantity": "p_mean_mmHg", "vessel": "MCA", "value": 85, "tol": 1}],
                              "parameters": EACH})
    assert "calibrate.targets[0].tol" in msg and "tolerance" in msg
    msg = _message(tmp_path, {"targets": [], "parameters": EACH, "max_sims": 3})
    assert "calibrate.max_sims" in msg and "max_simulations" in msg
    msg = _message(tmp_path, {"targets": [{"quantity": "p_mean_mmHg", "vessel": "MCA", "value": 85, "tolerance": 1}],
                              "parameters": [{"kind": "resistance", "outlets": "M1"}]})
    assert "calibrate.parameters[0].outlets" in msg and "MCA" in msg


def test_more_independent_targets_than_parameters_needs_weights(tmp_path):
    targets = [{"quantity": "p_mean_mmHg", "vessel": "MCA", "value": 85, "tolerance": 1},
               {"quantity": "flow_share", "vessel": "MCA", "value": 0.5, "tolerance": 0.01}]
    prob = problem(tmp_path, {"targets": targets, "parameters": [{"kind": "resistance", "outlets": "all"}],
                              "max_simulations": 0})
    with pytest.raises(InputError) as e:
        cal.run(prob, say=lambda line: None)
    msg = str(e.value)
    assert "calibrate.targets" in msg and "2 independent" in msg and "1 parameters" in msg and "weight" in msg
    # the three shares of three outlets add up to 1: two independent directions, and three factors suffice
    shares = [{"quantity": "flow_share", "vessel": v, "value": s, "tolerance": 0.005}
              for v, s in (("MCA", 0.5), ("ACA", 0.3), ("PComm", 0.2))]
    prob = problem(tmp_path, {"targets": shares + targets[:1], "parameters": EACH, "max_simulations": 0})
    assert cal.independent_targets(prob) == 3
    # weighted: a least-squares compromise, with a warning naming what it misses
    weighted = [{**targets[0], "weight": 1.0}, {**targets[1], "weight": 1.0}]
    prob = problem(tmp_path, {"targets": weighted, "parameters": [{"kind": "resistance", "outlets": "all"}],
                              "max_simulations": 0})
    with pytest.warns(UserWarning, match="misses"):
        cal.run(prob, say=lambda line: None)


def test_flow_shares_no_resistance_gives_are_refused(tmp_path):
    msg = _message(tmp_path, {"targets": [{"quantity": "flow_share", "vessel": "MCA", "value": 1.2, "tolerance": 0.01}],
                              "parameters": EACH})
    assert "calibrate.targets[0].value" in msg and "[0, 1]" in msg
    # two labels' outlets taking 70 % each of the inflow
    msg = _message(tmp_path, {"targets": [{"quantity": "flow_share", "label": "R-MCA", "value": 0.7, "tolerance": 0.01},
                                          {"quantity": "flow_share", "label": "R-ACA", "value": 0.7, "tolerance": 0.01}],
                              "parameters": EACH})
    assert "calibrate.targets" in msg and "add up to" in msg and "non-negative" in msg


def test_a_target_that_can_only_be_approached_gives_the_best_fit_and_names_it(tmp_path):
    """The MCA's resistance may only halve: its share cannot reach 90 %; the fit ends at the limit."""
    prob = problem(tmp_path, {"targets": [{"quantity": "flow_share", "vessel": "MCA", "value": 0.9, "tolerance": 0.01}],
                              "parameters": [{"kind": "resistance", "outlets": "MCA", "lower": 0.5, "upper": 2.0}],
                              "max_simulations": 0})
    with pytest.warns(UserWarning, match=r"flow_share at vessel MCA .*calibrate.targets\[0\].*at its limit"):
        out = cal.run(prob, say=lambda line: None)
    assert math.exp(out.theta[0]) == pytest.approx(0.5, rel=1e-6) and not out.converged


def test_other_bad_blocks(tmp_path):
    msg = _message(tmp_path, {"targets": [{"quantity": "p_mean_mmHg", "label": "R-MCA", "value": 85, "tolerance": 1}],
                              "parameters": EACH})
    assert "calibrate.targets[0].quantity" in msg and "flow_share" in msg
    msg = _message(tmp_path, {"targets": [{"quantity": "p_mean_mmHg", "node": "nowhere", "value": 85, "tolerance": 1}],
                              "parameters": EACH})
    assert "calibrate.targets[0].node" in msg and "mca_outlet" in msg
    msg = _message(tmp_path, {"targets": [{"quantity": "flow_share", "territory": "R-PCA", "value": 0.1,
                                           "tolerance": 0.01}], "parameters": EACH})
    assert "territory" in msg and "R-MCA" in msg
    trees = [{**o, "kind": "structured_tree", "R_dyn_s_cm5": o["R1_dyn_s_cm5"] + o["R2_dyn_s_cm5"]} for o in OUTLETS]
    for o in trees:
        for k in ("R1_dyn_s_cm5", "R2_dyn_s_cm5", "C_cm5_dyn"):
            o.pop(k)
    msg = _message(tmp_path, {"targets": [{"quantity": "p_mean_mmHg", "vessel": "MCA", "value": 85, "tolerance": 1}],
                              "parameters": EACH}, outlets=trees)
    assert "structured_tree" in msg and "windkessel3 or resistance" in msg
    msg = _message(tmp_path, {"scenario": "nope", "targets": [], "parameters": EACH})
    assert "calibrate.scenario" in msg and "control" in msg


def test_the_command_line_exits_2_with_one_paragraph_and_writes_nothing(tmp_path, capsys):
    path = patient(tmp_path, {"targets": [{"quantity": "p_mean_mmHg", "vessel": "M1", "value": 85, "tolerance": 1}],
                              "parameters": EACH})
    out = tmp_path / "calibration"
    assert main(["calibrate", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "bad input" in err and "calibrate.targets[0].vessel" in err and "Traceback" not in err
    assert not out.exists()
    assert main(["check", str(tmp_path)]) == 2  # the check stage parses the block too


def test_the_command_line_writes_calibration_json(tmp_path, capsys):
    """The linear fit alone (max_simulations: 0) to the MCA at 85 mmHg: the record's table."""
    path = patient(tmp_path, {"targets": [{"quantity": "p_mean_mmHg", "vessel": "MCA", "value": 85, "tolerance": 1}],
                              "parameters": [{"kind": "resistance", "outlets": "all"}], "max_simulations": 0})
    out = tmp_path / "calibration"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["calibrate", str(path), "--out", str(out)]) == 0
    rec = json.loads((out / "calibration.json").read_text())
    assert rec["format"] == cal.CALIBRATION_FORMAT and rec["scenario"] == "control" and rec["simulations"] == 0
    assert rec["targets"][0]["linear_fit"] == pytest.approx(85.0, abs=1e-3) and rec["targets"][0]["reached"] is None
    assert set(rec["outlets"]) == {"mca_outlet", "aca_outlet", "pcomm_outlet"}
    assert {"name", "factor", "outlets", "vessels"} <= set(rec["parameters"][0])
    cases = tmp_path / "cases"
    assert main(["cases", str(path), "--calibration", str(out / "calibration.json"), "--out", str(cases)]) == 0
    mca = next(b for b in json.loads((cases / "control.json").read_text())["boundaries"] if b["node"] == "mca_outlet")
    assert mca == rec["outlets"]["mca_outlet"]["after"]


def test_simulate_and_export_openbf_build_the_case_cases_builds_with_the_calibration(tmp_path, capsys):
    """`simulate patient.yaml --scenario S --calibration C` runs the case `cases --calibration C` writes (the
    same outlets, factors applied); without --calibration it warns that the outlets are uncalibrated; a
    --calibration with a case .json (whose outlets are fixed) is bad input, exit status 2."""
    path = patient(tmp_path, {"targets": [{"quantity": "p_mean_mmHg", "vessel": "MCA", "value": 85, "tolerance": 1}],
                              "parameters": [{"kind": "resistance", "outlets": "all"}], "max_simulations": 0})
    out = tmp_path / "calibration"
    assert main(["calibrate", str(path), "--out", str(out)]) == 0
    record = out / "calibration.json"
    assert main(["cases", str(path), "--calibration", str(record), "--out", str(tmp_path / "cases")]) == 0
    sim = tmp_path / "sim"
    assert main(["simulate", str(path), "--scenario", "mca_50", "--calibration", str(record), "--cycles", "1",
                 "--series-every", "0", "--out", str(sim)]) == 0
    ran = json.loads((sim / "case.json").read_text())["boundaries"]
    assert ran == json.loads((tmp_path / "cases" / "mca_50.json").read_text())["boundaries"]
    factor = json.loads(record.read_text())["parameters"][0]["factor"]
    plain = {b.node: b for b in next(c for c in build_cases(path) if c.scenario == "mca_50").boundaries}
    mca = next(b for b in ran if b["node"] == "mca_outlet")
    total = plain["mca_outlet"].R1_dyn_s_cm5 + plain["mca_outlet"].R2_dyn_s_cm5
    assert mca["R1_dyn_s_cm5"] + mca["R2_dyn_s_cm5"] == pytest.approx(factor * total) and abs(factor - 1) > 0.05
    with pytest.warns(UserWarning, match="no --calibration was given"):
        main(["export-openbf", str(path), "--scenario", "control", "--approximate", "--out", str(tmp_path / "m.yaml")])
    capsys.readouterr()
    assert main(["simulate", str(tmp_path / "cases" / "control.json"), "--calibration", str(record),
                 "--out", str(tmp_path / "bad")]) == 2
    assert "applies to a patient.yaml or a vessel table" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()


def test_the_correction_removes_a_defect_the_linear_model_does_not_have(tmp_path, monkeypatch):
    """A stand-in for the simulation: the linear model plus a defect that grows with the outlets'
    resistance (3 mmHg per unit of the log factor, 2 % of the share), which the linear fit cannot see.
    The correction (fit again with the simulated defect) meets the tolerances in a few simulations."""
    block = {"targets": [{"quantity": "p_mean_mmHg", "vessel": "MCA", "value": 85.0, "tolerance": 0.05},
                         {"quantity": "flow_share", "vessel": "MCA", "value": 0.5, "tolerance": 1e-4}],
             "parameters": [{"kind": "resistance", "outlets": "all"}, {"kind": "resistance", "outlets": "MCA"}],
             "max_simulations": 8}
    prob = problem(tmp_path, block)

    def fake_simulation(case):
        return SimpleNamespace(case=case, converged=True)

    def fake_values(p, result):
        case = result.case
        b = case.boundary_at("mca_outlet")
        th = np.log((b.R1_dyn_s_cm5 + b.R2_dyn_s_cm5) / 23900.0)  # the MCA's total resistance factor
        clean = cal.linear_values(p, theta_of[id(case)])
        return clean + np.array([3.0 * th, 0.02 * th])

    theta_of = {}
    real_case_at = cal.case_at

    def case_at(p, theta):
        c = real_case_at(p, theta)
        theta_of[id(c)] = np.array(theta)
        return c

    monkeypatch.setattr(cal, "case_at", case_at)
    monkeypatch.setattr(cal, "simulated_values", fake_values)
    out = cal.run(prob, run_simulation=fake_simulation, say=lambda line: None)
    assert out.converged and 2 <= out.simulations <= 5
    assert abs(out.reached[0] - 85.0) <= 0.05 and abs(out.reached[1] - 0.5) <= 1e-4
    # a budget too small for the tolerances: the best fit, and a warning naming the targets it misses
    prob = problem(tmp_path, {**block, "max_simulations": 1})
    with pytest.warns(UserWarning, match=r"misses .*p_mean_mmHg at vessel MCA.*max_simulations"):
        out = cal.run(prob, run_simulation=fake_simulation, say=lambda line: None)
    assert out.simulations == 1 and not out.converged
