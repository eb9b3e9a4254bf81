"""Bad input to analyse / report / cohort (issue 6): a message naming the file, exit status 2, nothing
written; a cohort with one patient's results missing still gets its report, naming the patient and why."""

from __future__ import annotations

import shutil

import pandas as pd
import pytest

from cow_pipeline.cli import main
from cow_pipeline.stage_status import write_status

from .conftest import PATIENT, SCENARIOS


def run(capsys, *argv):
    code = main(list(argv))
    return code, capsys.readouterr().err


def test_analyse_a_folder_that_is_not_a_result(tmp_path, capsys):
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "readme.txt").write_text("hello")
    code, err = run(capsys, "analyse", str(tmp_path / "notes"), "--out", str(tmp_path / "out"))
    assert code == 2
    assert "waveforms.csv" in err and "notes" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("damage", ["missing_waveforms", "truncated_waveforms", "truncated_npz", "bad_summary",
                                    "missing_case"])
def test_analyse_a_damaged_result(patient_copy, tmp_path, capsys, damage):
    sim = patient_copy / "sim" / SCENARIOS[1]
    target = {"missing_waveforms": "waveforms.csv", "truncated_waveforms": "waveforms.csv",
              "truncated_npz": "fields.npz", "bad_summary": "summary.json", "missing_case": "case.json"}[damage]
    path = sim / target
    if damage.startswith("missing"):
        path.unlink()
    elif damage == "bad_summary":
        path.write_text('{"converged": tru')
    else:
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    out = tmp_path / "analysis"
    code, err = run(capsys, "analyse", *(str(patient_copy / "sim" / s) for s in SCENARIOS), "--out", str(out))
    assert code == 2, err
    assert str(path) in err and "Traceback" not in err
    assert not out.exists()


def test_report_without_results(tmp_path, capsys):
    (tmp_path / "p").mkdir()
    code, err = run(capsys, "report", str(tmp_path / "p"), "--out", str(tmp_path / "p" / "report.html"))
    assert code == 2 and "no simulation results" in err
    assert not (tmp_path / "p" / "report.html").exists() and not (tmp_path / "p" / "figures").exists()


def test_cohort_lists_a_missing_patient_with_its_reason(results_root, tmp_path, capsys):
    results = tmp_path / "results"
    shutil.copytree(results_root / PATIENT.name, results / "patient_a")
    # patient_b: its simulation failed; the workflow left its log and its status file
    (results / "patient_b" / "logs").mkdir(parents=True)
    reason = "cow-pipeline simulate-batch: bad input: patient.yaml: field 'inlets[0].waveform_csv': file not found"
    (results / "patient_b" / "logs" / "simulate_1.log").write_text(reason + "\n")
    write_status(results / "patient_b" / "status" / "simulate_1.json", stage="simulate", status="failed",
                 reason=reason, inputs={})
    code, err = run(capsys, "cohort", str(results), "--out", str(results / "cohort"),
                    "--patients", "patient_a", "patient_b", "patient_c")
    assert code == 0
    summary = pd.read_csv(results / "cohort" / "summary.csv")
    assert set(summary["patient"]) == {"patient_a"}
    assert len(summary) == len(SCENARIOS) * 3
    assert summary.columns[0] == "patient" and {"scenario", "vessel", "p_mean_mmHg"} <= set(summary.columns)
    html = (results / "cohort" / "report.html").read_text()
    assert "patient_b" in html and f"simulate_1.log: {reason}" in html.replace("&#39;", "'")
    assert "patient_c" in html and "no results folder" in html
    assert 'href="../patient_a/report.html"' in html
    assert "patient_b" in err and "patient_c" in err
