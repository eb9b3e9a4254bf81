"""The command line: exit status 0 with outputs on success; on bad input or numerical failure a
one-paragraph message naming the file/vessel, exit status 2, no traceback, nothing left behind."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

from tests.conftest import PATIENTS, tube_case

CLI = [sys.executable, "-m", "cow_pipeline"]


def run(args, cwd=None):
    return subprocess.run(CLI + [str(a) for a in args], capture_output=True, text=True, cwd=cwd)


def write_case(tmp_path, d, name="case.json"):
    p = tmp_path / name
    p.write_text(json.dumps(d))
    return p


def assert_clean_failure(proc, out_dir, *words):
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    for w in words:
        assert w in proc.stderr, proc.stderr
    assert not out_dir.exists()
    leftovers = [p for p in out_dir.parent.iterdir() if p.name.startswith("." + out_dir.name)]
    assert not leftovers


def test_simulate_case_json_writes_design_outputs(tmp_path):
    case = write_case(tmp_path, tube_case())
    out = tmp_path / "sim"
    proc = run(["simulate", case, "--out", out])
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    for key in ("converged", "cycles", "dt_s", "dx_cm", "n_cells", "wall_time_s", "mass_balance_error"):
        assert key in summary
    v = summary["vessels"]["V"]
    assert v["p_dia_mmHg"] < v["p_mean_mmHg"] < v["p_sys_mmHg"]
    # mean flow along a vessel equals the prescribed mean inflow (a0 = 5 ml/s)
    assert v["q_mean_ml_s"] == pytest.approx(5.0, rel=1e-3)
    rows = list(csv.DictReader((out / "waveforms.csv").open()))
    assert list(rows[0]) == ["vessel", "x_cm", "t_s", "p_mmHg", "q_ml_s", "a_cm2", "u_cm_s"]
    xs = sorted({float(r["x_cm"]) for r in rows})
    # probes: inlet, quarter points, midpoint, outlet and every 1 cm of the 10 cm vessel
    assert xs == pytest.approx([0, 1, 2, 2.5, 3, 4, 5, 6, 7, 7.5, 8, 9, 10])
    r0 = rows[0]
    assert float(r0["u_cm_s"]) == pytest.approx(float(r0["q_ml_s"]) / float(r0["a_cm2"]), rel=1e-4)


def test_simulate_patient_scenario(tmp_path):
    out = tmp_path / "s"
    proc = run(["simulate", PATIENTS / "kang2023_two_daughter" / "patient.yaml", "--scenario", "mca_stenosis_50",
                "--out", out])
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "summary.json").read_text())["converged"] is True


def test_unknown_key_exit_2(tmp_path):
    d = tube_case()
    d["boundaries"][1]["R3_dyn_s_cm5"] = 1.0
    out = tmp_path / "sim"
    proc = run(["simulate", write_case(tmp_path, d), "--out", out])
    assert_clean_failure(proc, out, "case.json", "R3_dyn_s_cm5")


def test_time_step_above_cfl_bound(tmp_path):
    d = tube_case(solver={"dz_cm": 0.1, "dt_s": 1e-3})
    out = tmp_path / "sim"
    proc = run(["simulate", write_case(tmp_path, d), "--out", out])
    assert_clean_failure(proc, out, "solver.dt_s", "CFL")


def test_blow_up_names_the_vessel(tmp_path):
    d = tube_case()
    d["vessels"][0]["name"] = "tiny"
    d["vessels"][0]["r_proximal_cm"] = d["vessels"][0]["r_distal_cm"] = 0.05
    d["boundaries"][0]["waveform"] = {"kind": "fourier", "period_s": 1.0, "a": [0.0, 400.0], "b": [0.0]}
    # 400 ml/s through a 1 mm tube would need 3e6 steps per cycle, which the step limit refuses before the
    # run (test_fuzz_inputs.py); the limit is raised here so that the blow-up itself is what stops it
    d["solver"] = {"dz_cm": 0.1, "start": "rest", "max_steps_per_cycle": 10**7}
    out = tmp_path / "sim"
    proc = run(["simulate", write_case(tmp_path, d), "--out", out])
    assert_clean_failure(proc, out, "numerical failure", "'tiny'", "t = ")


def test_cfl_violation_during_the_run():
    # a user-fixed step above the bound that the run itself meets: stopped with vessel, time, Courant number
    from cow_pipeline.case import Case
    from cow_pipeline.errors import NumericalError
    from cow_pipeline.solver import prepare
    from cow_pipeline.solver.substeps import single_step

    d = tube_case(solver={"dz_cm": 0.1, "cfl_check_every": 1})
    sim = prepare(Case.from_dict(d))
    d["solver"]["dt_s"] = sim.dt_bound  # fixed by the user: no automatic reduction
    sim.case = Case.from_dict(d)
    # as if the waves were 20 % faster than the bound allowed
    sim._set_time_step(single_step(sim.period_s, 1.2 * sim.dt_bound, sim.grid.nn - 1))
    with pytest.raises(NumericalError) as e:
        sim.run()
    assert "CFL bound violated in vessel 'V'" in str(e.value)
    import re

    courant = float(re.search(r"Courant number ([0-9.]+) > 1", str(e.value)).group(1))
    assert 1.0 < courant <= 1.2 + 1e-9


def test_missing_file_and_bad_json(tmp_path):
    out = tmp_path / "sim"
    proc = run(["simulate", tmp_path / "nope.json", "--out", out])
    assert_clean_failure(proc, out, "nope.json", "not found")
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    proc = run(["simulate", bad, "--out", out])
    assert_clean_failure(proc, out, "bad.json", "not valid JSON")


def test_failed_rerun_keeps_previous_results(tmp_path):
    out = tmp_path / "sim"
    assert run(["simulate", write_case(tmp_path, tube_case()), "--out", out]).returncode == 0
    before = (out / "summary.json").read_text()
    d = tube_case(solver={"dz_cm": 0.1, "dt_s": 1.0})
    proc = run(["simulate", write_case(tmp_path, d, "bad.json"), "--out", out])
    assert proc.returncode == 2
    assert (out / "summary.json").read_text() == before


def _bad_cases():
    def edit(fn):
        d = tube_case()
        fn(d)
        return d

    def unreachable(d):
        d["vessels"].append({"name": "island", "from": "x", "to": "y", "length_cm": 2.0, "r_proximal_cm": 0.1})
        d["boundaries"] += [{"kind": "resistance", "node": "x", "R_dyn_s_cm5": 1e4},
                            {"kind": "resistance", "node": "y", "R_dyn_s_cm5": 1e4}]

    return [
        ("non-positive length", edit(lambda d: d["vessels"][0].update(length_cm=-2.0)), ["length_cm", "vessels[V]"]),
        ("zero radius", edit(lambda d: d["vessels"][0].update(r_proximal_cm=0.0)), ["r_proximal_cm", "vessels[V]"]),
        ("node nobody reaches", edit(unreachable), ["island", "not connected"]),
        ("outlet without condition", edit(lambda d: d["boundaries"].pop()), ["node 'b'", "vessel 'V'"]),
        ("stenosis of 100 %", edit(lambda d: d["vessels"][0].update(stenoses=[{"at": "interior",
                                                                                "area_reduction": 1.0}])),
         ["area_reduction"]),
    ]


@pytest.mark.parametrize("what,d,words", _bad_cases(), ids=[c[0] for c in _bad_cases()])
def test_bad_case_exit_2_nothing_written(tmp_path, what, d, words):
    out = tmp_path / "sim"
    proc = run(["simulate", write_case(tmp_path, d), "--out", out])
    assert_clean_failure(proc, out, "case.json", *words)
