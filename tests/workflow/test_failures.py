"""Bad input inside a cohort: a folder with no patient.yaml, a patient.yaml naming a file that does not
exist, an unreadable segmentation. Under `--keep-going` each fails alone with one paragraph in its log
and in the cohort report; the good patient finishes."""

from __future__ import annotations

import json

import pytest

from .conftest import SNAKEMAKE, make_cohort, snakemake

pytestmark = pytest.mark.skipif(not SNAKEMAKE.exists(), reason="snakemake is not installed in this environment")

# patient -> (the log that names the problem, the command that failed, words the paragraph must contain)
BROKEN = {
    "no_yaml": ("check", "check", ["patients/no_yaml: no patient.yaml", "README.md", "accepted:"]),
    "missing_file": ("check", "check", ["patients/missing_file/patient.yaml", "field 'vessel_table'", "vessels_v2.csv",
                                        "does not exist", "accepted:"]),
    "bad_seg": ("geometry", "geometry", ["patients/bad_seg/carotid_surface.stl", "STL"]),
}


@pytest.fixture(scope="module")
def broken_run(tmp_path_factory):
    wd = make_cohort(tmp_path_factory.mktemp("broken"),
                     {"kang": "kang2023_two_daughter", "missing_file": "kang2023_two_daughter",
                      "bad_seg": "vmtk_carotid_surface", "no_yaml": None}, scenarios=["mca_stenosis_00", "baseline"])
    (wd / "patients" / "no_yaml").mkdir()
    (wd / "patients" / "no_yaml" / "README.md").write_text("notes only\n")
    yml = wd / "patients" / "missing_file" / "patient.yaml"
    yml.write_text(yml.read_text().replace("vessel_table: vessels.csv", "vessel_table: vessels_v2.csv"))
    (wd / "patients" / "bad_seg" / "carotid_surface.stl").write_bytes(bytes(range(256)) * 8)  # not an STL
    proc = snakemake(wd, "--cores", "2", "--keep-going")
    return wd, proc


def test_the_good_patient_finishes(broken_run):
    wd, proc = broken_run
    import pandas as pd

    assert proc.returncode != 0  # the run reports the failures
    res = wd / "results"
    assert (res / "kang" / "report.html").is_file()
    assert set(pd.read_csv(res / "cohort" / "summary.csv")["patient"]) == {"kang"}
    assert "kang: 1 case(s) simulated, 0 failed; report results/kang/report.html" in proc.stdout + proc.stderr


@pytest.mark.parametrize("pid", sorted(BROKEN))
def test_a_broken_patient_fails_alone_with_one_paragraph(broken_run, pid):
    wd, proc = broken_run
    log, command, words = BROKEN[pid]
    r = wd / "results" / pid
    text = (r / "logs" / f"{log}.log").read_text()
    lines = [x for x in text.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"cow-pipeline {command}: bad input: "), text
    assert "Traceback" not in text
    for w in words:
        assert w in text, text
    # nothing half-written: no stage after the failing one left anything
    for name in ("cases", "sim", "analysis", "report.html", "figures", "geometry"):
        assert not (r / name).exists(), name
    assert (r / "provenance.json").exists() == (log != "check")
    # the failed job's status survives Snakemake's removal of its outputs, with the same paragraph
    status = json.loads((r / "status" / f"{log}.json").read_text())
    assert (status["stage"], status["status"]) == (log, "failed")
    assert status["reason"] == lines[0], status
    assert sorted(p.name for p in (r / "status").iterdir()) == (["check.json"] if log == "check" else
                                                                ["check.json", f"{log}.json"])
    # the cohort report lists the patient with the reason; the summary line names it too
    page = (wd / "results" / "cohort" / "report.html").read_text()
    missing = page[page.index('id="missing"'):page.index('id="patients"')]
    assert f">{pid}<" in missing and f"{log}.log: cow-pipeline {command}: bad input: " in missing
    assert f"{pid}: FAILED: {log}.log: cow-pipeline {command}: bad input: " in proc.stdout + proc.stderr
