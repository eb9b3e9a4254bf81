"""One simulated patient (the thesis's two-daughter model, control and 90 % MCA stenosis, probes at
every step) shared by the report, cohort and bad-input tests; built through the CLI as a user would."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from cow_pipeline.cli import main

ROOT = Path(__file__).resolve().parents[2]
PATIENT = ROOT / "data" / "patients" / "kang2023_two_daughter"
SCENARIOS = ("mca_stenosis_00", "mca_stenosis_90")


@pytest.fixture(scope="session")
def results_root(tmp_path_factory) -> Path:
    """results/ with one patient: sim/, analysis/ and report.html, as the workflow leaves them."""
    root = tmp_path_factory.mktemp("results")
    pres = root / PATIENT.name
    for sc in SCENARIOS:
        assert main(["simulate", str(PATIENT / "patient.yaml"), "--scenario", sc, "--out",
                     str(pres / "sim" / sc)]) == 0
    assert main(["analyse", *(str(pres / "sim" / sc) for sc in SCENARIOS), "--out", str(pres / "analysis")]) == 0
    assert main(["report", str(pres), "--out", str(pres / "report.html"), "--patient-dir", str(PATIENT)]) == 0
    return root


@pytest.fixture
def patient_copy(results_root, tmp_path) -> Path:
    """A private copy of the patient's results, for tests that damage files."""
    dst = tmp_path / PATIENT.name
    shutil.copytree(results_root / PATIENT.name, dst)
    return dst
