"""The Snakemake workflow on the tiny cohort (tests/workflow/conftest.py): every documented output, reruns
that redo only what changed (checked from the jobs a dry run plans), progress and provenance, and a run
killed during a simulation."""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import os
import re
import signal
import subprocess
import time

import pytest
import yaml

from .conftest import ROOT, SCENARIOS, SNAKEMAKE, planned_jobs, snakemake

pytestmark = pytest.mark.skipif(not SNAKEMAKE.exists(), reason="snakemake is not installed in this environment")

RESULT_FILES = ("waveforms.csv", "summary.json", "fields.npz", "case.json", "network.vtp")
FIGURES = {"network.png", "positions.png", "wave_intensity.png", "network_vtp.png"}


def stages(pid):
    return ["check", "cases", "simulate_1", "analyse", "report"] + (["geometry"] if pid == "carotid" else [])


def test_full_run_writes_every_documented_output(local_run):
    wd, _ = local_run
    res = wd / "results"
    for pid, scen in SCENARIOS.items():
        r = res / pid
        for f in ["provenance.json", "report.html", "sim/batch_1.json", "analysis/metrics.csv", "analysis/sweep.csv",
                  *(f"logs/{s}.log" for s in stages(pid)), *(f"benchmarks/{s}.tsv" for s in stages(pid))]:
            assert (r / f).is_file() and (r / f).stat().st_size > 0, f"{pid}/{f}"
        # the cases stage writes every scenario of patient.yaml; only the selected ones are simulated
        patient = yaml.safe_load((wd / "patients" / pid / "patient.yaml").read_text())
        declared = [s["name"] for s in patient["scenarios"]]
        assert sorted(p.stem for p in (r / "cases").glob("*.json")) == sorted(declared)
        assert sorted(d.name for d in (r / "sim").iterdir() if d.is_dir()) == sorted(scen)
        for sc in scen:
            for f in RESULT_FILES:
                assert (r / "sim" / sc / f).stat().st_size > 0, f"{pid}/sim/{sc}/{f}"
            assert json.loads((r / "sim" / sc / "summary.json").read_text())["converged"]
            assert (r / "analysis" / sc / "wia.csv").stat().st_size > 0
        manifest = json.loads((r / "sim" / "batch_1.json").read_text())
        assert [os.path.basename(c["out"]) for c in manifest["cases"]] == scen
        assert {c["status"] for c in manifest["cases"]} == {"converged"}
        assert FIGURES <= {p.name for p in (r / "figures").glob("*.png")}
        html = (r / "report.html").read_text()
        assert "data:image/png;base64," in html and 0 < len(html) < 5e6
    carotid = res / "carotid" / "geometry"
    for f in ("network.json", "vessels.csv", "qc.png"):
        assert (carotid / f).stat().st_size > 0
    assert {"CCA", "ICA", "ECA"} == {v["name"] for v in json.loads((carotid / "network.json").read_text())["vessels"]}
    assert not (res / "kang" / "geometry").exists()  # a vessel-table patient skips the geometry stage
    for pid in SCENARIOS:  # every job's status: ok, with the SHA-256 of each input it was given
        for job in stages(pid):
            status = json.loads((res / pid / "status" / f"{job}.json").read_text())
            assert (status["stage"], status["job"], status["status"]) == (job.split("_")[0], job, "ok"), status
            assert status["reason"] and status["inputs"], status
            for path, sha in status["inputs"].items():
                assert hashlib.sha256((wd / path).read_bytes()).hexdigest() == sha, (job, path)
        assert set(json.loads((res / pid / "status" / "check.json").read_text())["inputs"]) == {
            os.path.join("patients", pid, f) for f in os.listdir(wd / "patients" / pid) if f != "README.md"}
        batch = json.loads((res / pid / "status" / "simulate_1.json").read_text())
        assert [os.path.basename(c["out"]) for c in batch["cases"]] == SCENARIOS[pid]
        assert sorted(batch["inputs"]) == [os.path.join("results", pid, "cases", f"{s}.json") for s in SCENARIOS[pid]]
    import pandas as pd

    cohort = pd.read_csv(res / "cohort" / "summary.csv")
    assert set(cohort["patient"]) == set(SCENARIOS)
    assert set(cohort[cohort["patient"] == "kang"]["scenario"]) == set(SCENARIOS["kang"])
    page = (res / "cohort" / "report.html").read_text()
    for pid in SCENARIOS:
        assert f'href="../{pid}/report.html"' in page
    assert (res / "logs" / "cohort.log").is_file() and (res / "benchmarks" / "cohort.tsv").is_file()
    # nothing half-written anywhere: no temporaries of the atomic writes
    assert not [p for p in res.rglob(".*") if p.name != ".snakemake_timestamp"]
    # and the science came through: a 90 % MCA stenosis lowers the MCA's mean flow
    q = {sc: json.loads((res / "kang" / "sim" / sc / "summary.json").read_text())["vessels"]["MCA"]["q_mean_ml_s"]
         for sc in SCENARIOS["kang"]}
    assert q["mca_stenosis_90"] < 0.9 * q["mca_stenosis_00"]


def test_progress_in_each_log_and_a_line_per_patient_at_the_end(local_run):
    wd, proc = local_run
    log = (wd / "results" / "kang" / "logs" / "simulate_1.log").read_text()
    for k, sc in enumerate(SCENARIOS["kang"], 1):
        # the solver's own progress: each cycle's change against the tolerances, then one line per case
        assert re.search(rf"{sc} cycle 2: max change p [0-9.e+-]+ mmHg \(tol [0-9.]+\), q [0-9.e+-]+ %", log), log
        assert len(re.findall(rf"^case {k}/2 \S+/{sc}: converged after \d+ cycles, .*; wrote ", log, re.M)) == 1
    assert "batch done: 2 of 2 case(s) ran, 0 failed" in log
    out = proc.stdout + proc.stderr
    assert re.search(r"\b(\d+) of \1 steps \(100%\) done", out)
    res = os.path.join("results", "kang", "report.html")
    assert f"kang: 2 case(s) simulated, 0 failed; report {res}" in out
    assert f"carotid: 1 case(s) simulated, 0 failed; report {os.path.join('results', 'carotid', 'report.html')}" in out


def test_provenance_per_patient_and_in_the_report(local_run):
    wd, _ = local_run
    prov = json.loads((wd / "results" / "kang" / "provenance.json").read_text())
    folder = wd / "patients" / "kang"
    sha = {os.path.basename(i["path"]): i["sha256"] for i in prov["inputs"]}
    assert sha == {f: hashlib.sha256((folder / f).read_bytes()).hexdigest()
                   for f in ("inflow_ica.csv", "patient.yaml", "vessels.csv")}  # README.md is not an input
    assert prov["configuration"]["patient.yaml"] == yaml.safe_load((folder / "patient.yaml").read_text())
    assert prov["configuration"]["network_from"] == "vessel_table"
    assert prov["configuration"]["scenarios"][:2] == ["mca_stenosis_00", "mca_stenosis_25"]
    assert prov["packages"]["numpy"] == importlib.metadata.version("numpy")
    assert prov["packages"]["cow_pipeline"] == importlib.metadata.version("cow_pipeline")
    assert prov["git_revision"]
    html = (wd / "results" / "kang" / "report.html").read_text()
    assert prov["checked_at"] in html and sha["patient.yaml"] in html
    assert "junction_pressure" in html  # the configuration as written (patient.yaml's solver block)


def test_second_run_does_nothing(local_run):
    wd, _ = local_run
    assert planned_jobs(wd) == []


def test_editing_one_patient_reruns_that_patients_jobs_only(local_run):
    wd, _ = local_run
    for pid, extra in (("kang", []), ("carotid", [("geometry", "carotid")])):
        p = wd / "patients" / pid / "patient.yaml"
        text, st = p.read_text(), p.stat()
        try:
            p.write_text(text + "# edited\n")
            expected = [(rule, pid) for rule in ("analyse", "cases", "check", "report", "simulate")] + extra
            assert planned_jobs(wd) == sorted([*expected, ("cohort", None)], key=lambda j: (j[0], j[1] or ""))
        finally:
            p.write_text(text)
            os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert planned_jobs(wd) == []


def test_forcerun_geometry_reruns_geometry_and_what_depends_on_it(local_run):
    wd, _ = local_run
    assert planned_jobs(wd, "--forcerun", "geometry") == [
        ("analyse", "carotid"), ("cases", "carotid"), ("cohort", None), ("geometry", "carotid"), ("report", "carotid"),
        ("simulate", "carotid")]


def test_snakemake_report_archive(local_run, tmp_path):
    import zipfile

    wd, _ = local_run
    proc = snakemake(wd, "--report", str(tmp_path / "report.zip"))
    assert proc.returncode == 0, proc.stderr[-3000:]
    archive = zipfile.ZipFile(tmp_path / "report.zip")
    names = archive.namelist()
    assert any(n.endswith("wave_intensity.png") for n in names)
    # the cohort report is registered with report(): it is in the archive as a file of its own
    assert any(b"<h1>Cohort report</h1>" in archive.read(n) for n in names if "/data/" in n and n.endswith(".html"))


def test_bad_config_is_rejected(tmp_path):
    (tmp_path / "config").mkdir()
    (tmp_path / "config" / "config.yaml").write_text("patients_dir: p\nresults_dir: r\npatiens: [x]\n")
    proc = snakemake(tmp_path, "--cores", "1", "-n")
    assert proc.returncode != 0
    assert "patiens" in proc.stdout + proc.stderr


def test_lint_clean(tmp_path):
    """`snakemake --lint` on the real patients (run in a scratch folder: lint writes a log there)."""
    (tmp_path / "config").mkdir()
    (tmp_path / "config" / "config.yaml").write_text(f"patients_dir: {ROOT / 'data' / 'patients'}\nresults_dir: r\n")
    proc = snakemake(tmp_path, "--lint")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Lints for" not in proc.stdout + proc.stderr


def test_killed_run_leaves_nothing_a_rerun_skips(local_run):
    """SIGKILL to snakemake and its jobs (power cut, OOM killer, scheduler kill) during kang's first case.

    No race with the solver: for the killed run the first case is made to run 1000 cycles (minutes; kang
    converges after 2), so the kill, sent as soon as its log shows cycle 2, always lands inside that case.
    The case file is edited in place and restored with its time stamp, so Snakemake does not see a change."""
    wd, _ = local_run
    kang = wd / "results" / "kang"
    log = kang / "logs" / "simulate_1.log"
    log.unlink()
    first = kang / "cases" / f"{SCENARIOS['kang'][0]}.json"
    original, st = first.read_bytes(), first.stat()
    endless = json.loads(original)
    endless["solver"].update(min_cycles=1000, max_cycles=1000)
    first.write_text(json.dumps(endless, indent=1))
    proc = subprocess.Popen([str(SNAKEMAKE), "--snakefile", str(ROOT / "Snakefile"), "--directory", str(wd), "--cores",
                             "1", "--forcerun", "simulate", "--", "results/kang/report.html"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 600  # generous: the event, not the time, ends the wait
        while time.monotonic() < deadline and proc.poll() is None:
            if log.exists() and "cycle 2" in log.read_text():
                break
            time.sleep(0.2)
    finally:
        # snakemake and every job it started share the session (and process group) start_new_session gave it
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()
        first.write_bytes(original)
        os.utime(first, ns=(st.st_atime_ns, st.st_mtime_ns))
    text = log.read_text()
    assert "cycle 2" in text and "converged after" not in text, text  # killed inside the first case
    # nothing that looks finished: no manifest, no result folder, and the later stages' outputs are gone too
    assert not (kang / "sim" / "batch_1.json").exists()
    assert not [d for d in (kang / "sim").iterdir() if not d.name.startswith(".")]
    for name in ("analysis", "report.html", "figures"):
        assert not (kang / name).exists(), name
    # and no status of the killed job or of the later ones (none was written: the job never ended)
    assert sorted(p.name for p in (kang / "status").iterdir()) == ["cases.json", "check.json"]
    assert snakemake(wd, "--unlock").returncode == 0  # the lock of the killed snakemake
    assert planned_jobs(wd) == [("analyse", "kang"), ("cohort", None), ("report", "kang"), ("simulate", "kang")]
    rerun = snakemake(wd, "--cores", "2")
    assert rerun.returncode == 0, rerun.stderr[-3000:]
    assert json.loads((kang / "sim" / "batch_1.json").read_text())["cases"][0]["status"] == "converged"
    assert json.loads((kang / "status" / "simulate_1.json").read_text())["status"] == "ok"
    assert not list((kang / "sim").glob(".*"))  # the killed write's temporaries were removed
    assert planned_jobs(wd) == []
