"""The Snakemake workflow on a tiny configuration: one patient, two scenarios (run in CI)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SNAKEMAKE = Path(sys.executable).with_name("snakemake")

pytestmark = pytest.mark.skipif(not SNAKEMAKE.exists(), reason="snakemake is not installed in this environment")


def snakemake(workdir: Path, *args):
    return subprocess.run([str(SNAKEMAKE), "--snakefile", str(ROOT / "Snakefile"), "--directory", str(workdir),
                           *args], capture_output=True, text=True)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    wd = tmp_path_factory.mktemp("wf")
    shutil.copytree(ROOT / "data" / "patients" / "kang2023_two_daughter", wd / "patients" / "kang2023_two_daughter")
    (wd / "config").mkdir()
    (wd / "config" / "config.yaml").write_text(
        "patients_dir: patients\nresults_dir: results\npatients: [kang2023_two_daughter]\n"
        "scenarios: [mca_stenosis_00, mca_stenosis_90]\n")
    proc = snakemake(wd, "--cores", "2")
    assert proc.returncode == 0, proc.stderr[-3000:]
    return wd


def test_every_scenario_simulated(workdir):
    res = workdir / "results" / "kang2023_two_daughter"
    q = {}
    for sc in ("mca_stenosis_00", "mca_stenosis_90"):
        summary = json.loads((res / "sim" / sc / "summary.json").read_text())
        assert summary["converged"]
        assert (res / "sim" / sc / "waveforms.csv").stat().st_size > 0
        assert (res / "logs" / f"simulate_{sc}.log").exists()
        q[sc] = summary["vessels"]["MCA"]["q_mean_ml_s"]
    assert q["mca_stenosis_90"] < 0.9 * q["mca_stenosis_00"]


def test_analysis_reports_and_cohort(workdir):
    import pandas as pd

    res = workdir / "results" / "kang2023_two_daughter"
    metrics = pd.read_csv(res / "analysis" / "metrics.csv")
    assert set(metrics["scenario"]) == {"mca_stenosis_00", "mca_stenosis_90"}
    for sc in ("mca_stenosis_00", "mca_stenosis_90"):
        assert (res / "analysis" / sc / "wia.csv").stat().st_size > 0
    html = (res / "report.html").read_text()
    assert "data:image/png;base64," in html and 0 < len(html) < 5e6
    assert {p.name for p in (res / "figures").glob("*.png")} >= {"network.png", "positions.png", "overlays.png",
                                                                 "wave_intensity.png",
                                                                 "metrics_vs_area_reduction.png"}
    for name in ("analyse", "report"):
        assert (res / "logs" / f"{name}.log").exists()
    cohort = pd.read_csv(workdir / "results" / "cohort" / "summary.csv")
    assert set(cohort["patient"]) == {"kang2023_two_daughter"} and len(cohort) == len(metrics)
    assert 'href="../kang2023_two_daughter/report.html"' in (workdir / "results" / "cohort" / "report.html").read_text()


def test_snakemake_report_archive(workdir, tmp_path):
    import zipfile

    proc = snakemake(workdir, "--report", str(tmp_path / "report.zip"))
    assert proc.returncode == 0, proc.stderr[-3000:]
    names = zipfile.ZipFile(tmp_path / "report.zip").namelist()
    assert any(n.endswith("wave_intensity.png") for n in names)
    assert any(n.endswith("cohort/report.html") or n.endswith("report.html") for n in names)


def test_nothing_to_do_when_up_to_date_and_rerun_after_an_edit(workdir):
    proc = snakemake(workdir, "--cores", "1", "-n")
    assert proc.returncode == 0
    assert "Nothing to be done" in proc.stdout + proc.stderr
    # editing the patient file (its content, not just its time stamp) reruns its cases and simulations
    p = workdir / "patients" / "kang2023_two_daughter" / "patient.yaml"
    p.write_text(p.read_text() + "# edited\n")
    proc = snakemake(workdir, "--cores", "1", "-n")
    out = proc.stdout + proc.stderr
    for rule in ("cases", "simulate", "analyse", "report", "cohort"):
        assert f"rule {rule}" in out, out


def test_bad_config_is_rejected(tmp_path):
    (tmp_path / "config").mkdir()
    (tmp_path / "config" / "config.yaml").write_text("patients_dir: p\nresults_dir: r\npatiens: [x]\n")
    proc = snakemake(tmp_path, "--cores", "1", "-n")
    assert proc.returncode != 0
    assert "patiens" in proc.stdout + proc.stderr


def test_lint_clean():
    proc = subprocess.run([str(SNAKEMAKE), "--lint", "--snakefile", str(ROOT / "Snakefile")], capture_output=True,
                          text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
