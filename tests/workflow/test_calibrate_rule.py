"""The calibrate stage in the workflow (workflow/rules/calibrate.smk): it runs for a patient with a
`calibrate:` block only, before that patient's cases, whose outlets then carry the calibrated factors;
an edit of the block reruns the calibration and everything after it."""

from __future__ import annotations

import json

import pytest

from cow_pipeline.cases import build_cases

from .conftest import SNAKEMAKE, make_cohort, planned_jobs, snakemake

pytestmark = pytest.mark.skipif(not SNAKEMAKE.exists(), reason="snakemake is not installed in this environment")


def test_only_a_patient_with_a_calibrate_block_is_calibrated_before_its_cases(tmp_path):
    wd = make_cohort(tmp_path, {"kang": "kang2023_two_daughter", "kc": "kang2023_three_daughter_calibrated"},
                     scenarios=["mca_stenosis_00", "mca_ar0.9"])
    jobs = planned_jobs(wd)
    assert ("calibrate", "kc") in jobs and ("calibrate", "kang") not in jobs
    assert ("cases", "kc") in jobs and ("cases", "kang") in jobs


@pytest.mark.slow
def test_the_calibrated_patient_runs_through_and_its_cases_carry_the_factors(tmp_path):
    wd = make_cohort(tmp_path, {"kc": "kang2023_three_daughter_calibrated"}, scenarios=["mca_stenosis_00"])
    proc = snakemake(wd, "--cores", "2")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    res = wd / "results" / "kc"
    rec = json.loads((res / "calibration" / "calibration.json").read_text())
    assert rec["converged"] and rec["simulations"] >= 1
    assert json.loads((res / "status" / "calibrate.json").read_text())["status"] == "ok"
    plain = {c.scenario: c for c in build_cases(wd / "patients" / "kc" / "patient.yaml")}
    for sc in ("mca_stenosis_00", "mca_ar0.9"):
        case = json.loads((res / "cases" / f"{sc}.json").read_text())
        mca = next(b for b in case["boundaries"] if b["node"] == "mca_outlet")
        assert mca == rec["outlets"]["mca_outlet"]["after"]
        assert mca["R2_dyn_s_cm5"] > plain[sc].boundary_at("mca_outlet").R2_dyn_s_cm5
    # the control's simulation meets the targets the calibration met
    mca = json.loads((res / "sim" / "mca_stenosis_00" / "summary.json").read_text())["vessels"]["MCA"]
    assert abs(mca["p_mean_mmHg"] - 85.0) <= 1.0
    assert "Calibration" in (res / "report.html").read_text()
    # an edit of the calibrate block reruns the calibration and what comes after it
    yml = wd / "patients" / "kc" / "patient.yaml"
    yml.write_text(yml.read_text().replace("value: 85.0", "value: 84.0"))
    assert ("calibrate", "kc") in planned_jobs(wd)
