"""`cow-pipeline simulate-batch` (many cases, one process) and `cow-pipeline check` (a patient folder before
the workflow runs it): what they write, and on bad input one paragraph, exit status 2, nothing written."""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import PATIENTS, tube_case

CLI = [sys.executable, "-m", "cow_pipeline"]


def run(*args):
    return subprocess.run(CLI + [str(a) for a in args], capture_output=True, text=True)


def write_case(path, **over):
    path.write_text(json.dumps(tube_case(**over)))
    return path


def one_paragraph(proc, command):
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [x for x in proc.stderr.splitlines() if x.strip() and not x.startswith("warning:")]
    assert len(lines) == 1 and lines[0].startswith(f"cow-pipeline {command}: "), proc.stderr
    return lines[0]


def test_batch_runs_every_case_in_one_process_and_writes_the_manifest_last(tmp_path):
    a = write_case(tmp_path / "a.json", name="a")
    b = write_case(tmp_path / "b.json", name="b")  # the same physics as a: the prepared grid is reused
    c = write_case(tmp_path / "c.json", name="c", solver={"dz_cm": 0.2})
    out = tmp_path / "sim"
    (out / "a").mkdir(parents=True)
    (out / "a" / "stale.txt").write_text("from an earlier run")
    (out / ".b.killed-write").mkdir()  # a temporary a killed run left
    proc = run("simulate-batch", a, b, c, "--out-root", out, "--manifest", out / "batch_1.json")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["a", "b", "batch_1.json", "c"]
    for name in "abc":
        assert sorted(p.name for p in (out / name).iterdir()) == ["case.json", "fields.npz", "network.vtp",
                                                                  "network_series", "network_series.pvd",
                                                                  "summary.json", "waveforms.csv"]
    manifest = json.loads((out / "batch_1.json").read_text())
    assert [c["name"] for c in manifest["cases"]] == ["a", "b", "c"]
    assert {c["status"] for c in manifest["cases"]} == {"converged"}
    log = proc.stdout
    assert "case 1/3 a: preparing the grid" in log and "case 2/3 b: reusing the prepared grid" in log
    assert "case 3/3 c: preparing the grid" in log
    assert log.count(": converged after ") == 3 and "a cycle 2: max change p " in log
    # reuse changes nothing: a and b are the same case under two names
    fa, fb = np.load(out / "a" / "fields.npz"), np.load(out / "b" / "fields.npz")
    assert np.array_equal(fa["probe_p_dyn_cm2"], fb["probe_p_dyn_cm2"])
    assert json.loads((out / "b" / "summary.json").read_text())["case"] == "b"


def test_batch_with_a_bad_case_writes_nothing(tmp_path):
    a = write_case(tmp_path / "a.json", name="a")
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "cow_pipeline.case/1", "name": "bad"')
    out = tmp_path / "sim"
    line = one_paragraph(run("simulate-batch", a, bad, "--out-root", out, "--manifest", out / "m.json"),
                         "simulate-batch")
    assert "bad.json" in line and "not valid JSON" in line
    assert not out.exists()


def test_a_failing_case_leaves_the_others_and_no_manifest(tmp_path):
    a = write_case(tmp_path / "a.json", name="a")
    fast = write_case(tmp_path / "fast.json", name="fast", solver={"dz_cm": 0.1, "dt_s": 0.01})  # above the CFL bound
    out = tmp_path / "sim"
    proc = run("simulate-batch", fast, a, "--out-root", out, "--manifest", out / "m.json")
    line = one_paragraph(proc, "simulate-batch")
    assert "1 of 2 cases failed" in line and "fast" in line and "solver.dt_s" in line
    assert "case 1/2 fast: FAILED: bad input: " in proc.stdout
    assert sorted(p.name for p in out.iterdir()) == ["a"]  # the good case ran; no manifest, no folder for 'fast'


def test_single_case_simulate_prints_progress(tmp_path):
    a = write_case(tmp_path / "a.json", name="a")
    proc = run("simulate", a, "--out", tmp_path / "one")
    assert proc.returncode == 0, proc.stderr
    assert "a cycle 2: max change p " in proc.stdout and "a: converged after " in proc.stdout


def test_check_writes_the_provenance_record(tmp_path):
    folder = PATIENTS / "kang2023_two_daughter"
    out = tmp_path / "provenance.json"
    proc = run("check", folder, "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "5 scenario(s)" in proc.stdout
    d = json.loads(out.read_text())
    sha = {i["path"].rsplit("/", 1)[-1]: i["sha256"] for i in d["inputs"]}
    assert sha["patient.yaml"] == hashlib.sha256((folder / "patient.yaml").read_bytes()).hexdigest()
    assert "README.md" not in sha
    assert d["configuration"]["network_from"] == "vessel_table"
    assert d["configuration"]["scenarios"][0] == "mca_stenosis_00"
    assert {"numpy", "numba", "cow_pipeline", "python"} <= set(d["packages"]) and d["git_revision"]


def _patient_copy(tmp_path, name="p"):
    dst = tmp_path / name
    shutil.copytree(PATIENTS / "kang2023_two_daughter", dst)
    return dst


@pytest.mark.parametrize("breakage, words", [
    ("no_yaml", ["no patient.yaml", "accepted:"]),
    ("missing_table", ["patient.yaml", "field 'vessel_table'", "nope.csv", "does not exist"]),
    ("missing_waveform", ["patient.yaml", "field 'inlets[0].waveform_csv'", "gone.csv", "does not exist"]),
    ("bad_yaml", ["patient.yaml", "not valid YAML"]),
    ("unknown_key", ["patient.yaml", "unknown key 'vesel_table'"]),
    ("no_network", ["patient.yaml", "field 'geometry'", "no network", "segmentation"]),
    ("bad_scenario_name", ["patient.yaml", "scenarios[0].name", "file name"]),
])
def test_check_rejects_a_broken_folder_with_one_paragraph(tmp_path, breakage, words):
    p = _patient_copy(tmp_path)
    yml = p / "patient.yaml"
    text = yml.read_text()
    if breakage == "no_yaml":
        yml.unlink()
    elif breakage == "missing_table":
        yml.write_text(text.replace("vessel_table: vessels.csv", "vessel_table: nope.csv"))
    elif breakage == "missing_waveform":
        yml.write_text(text.replace("waveform_csv: inflow_ica.csv", "waveform_csv: gone.csv"))
    elif breakage == "bad_yaml":
        yml.write_text(text + "\ninlets: [unclosed\n")
    elif breakage == "unknown_key":
        yml.write_text(text.replace("vessel_table: vessels.csv", "vesel_table: vessels.csv"))
    elif breakage == "no_network":
        yml.write_text(text.replace("vessel_table: vessels.csv\n", ""))
    elif breakage == "bad_scenario_name":
        yml.write_text(text.replace("{name: mca_stenosis_00,", "{name: 'mca stenosis/00',"))
    out = tmp_path / "provenance.json"
    line = one_paragraph(run("check", p, "--out", out), "check")
    assert "bad input" in line
    for w in words:
        assert w in line, line
    assert not out.exists() and not list(tmp_path.glob(".provenance*"))


def test_a_failure_logged_after_the_analysis_outdates_it(tmp_path):
    """The cohort and the end-of-run lines do not show a patient's old analysis and report as current when
    a later run of one of its stages failed (its status file, status/<job>.json, says so)."""
    import os

    from cow_pipeline.layout import ResultsLayout
    from cow_pipeline.report.cohort import build_cohort, patient_status
    from cow_pipeline.stage_status import write_status

    p = tmp_path / "results" / "p1"
    (p / "analysis").mkdir(parents=True)
    (p / "analysis" / "metrics.csv").write_text("scenario,vessel\nx,V\n")
    (p / "report.html").write_text("<html></html>")
    reason = ("cow-pipeline simulate-batch: numerical failure: 1 of 1 cases failed, the others were written to "
              "sim/: p1/x (cases/x.json): numerical failure: blew up in 'V'")
    status = p / "status" / "simulate_1.json"
    write_status(status, stage="simulate", status="failed", reason=reason, inputs={},
                 cases=[{"name": "p1/x", "status": "failed", "reason": "numerical failure: blew up in 'V'"}])
    for f, t in ((p / "analysis" / "metrics.csv", 1000), (p / "report.html", 1000), (status, 2000)):
        os.utime(f, (t, t))
    _, missing = build_cohort(tmp_path / "results", tmp_path / "results" / "cohort", patients=["p1"])
    assert missing == [{"patient": "p1", "reason": f"simulate_1.log: {reason}"}]
    line = patient_status("p1", ResultsLayout(p))
    assert line.startswith(f"p1: FAILED: simulate_1.log: {reason}")
    assert "0 case(s) simulated, 1 failed (p1/x)" in line
    (p / "cases").mkdir()
    os.utime(status, (500, 500))  # a failure from before the cases (and the analysis) were written again
    os.utime(p / "cases", (600, 600))
    assert patient_status("p1", ResultsLayout(p)) == f"p1: 0 case(s) simulated, 0 failed; report {p / 'report.html'}"
