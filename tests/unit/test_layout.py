"""layout.py names the files docs/contracts.md documents ("Files per patient"), and what a stage's job
removes when it starts is exactly the later stages' outputs and status files."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from cow_pipeline.layout import STAGES, CohortLayout, ResultsLayout, job_name, parse_job
from cow_pipeline.stage_status import latest_failure, read_statuses, write_status

ROOT = Path(__file__).resolve().parents[2]
P = ResultsLayout.of("results", "p1")


def documented_paths() -> dict[str, str]:
    """path -> the stage that writes it, from the table in docs/contracts.md."""
    text = (ROOT / "docs" / "contracts.md").read_text()
    table = text[text.index("## Files per patient"):text.index("Cohort, under")]
    return dict(re.findall(r"^\| `([^`]+)` \| ([\w ]+) \|", table, re.MULTILINE))


def test_every_documented_path_is_the_layouts():
    made = {
        "provenance.json": P.provenance, "geometry/network.json": P.geometry_network,
        "geometry/vessels.csv": P.geometry_vessels, "geometry/variant.json": P.geometry_variant,
        "geometry/qc.png": P.geometry_qc,
        "calibration/calibration.json": P.calibration,
        "cases/<scenario>.json": P.case_file("<scenario>"),
        "sim/<scenario>/waveforms.csv": P.scenario_dir("<scenario>") / "waveforms.csv",
        "sim/<scenario>/summary.json": P.scenario_dir("<scenario>") / "summary.json",
        "sim/<scenario>/fields.npz": P.scenario_dir("<scenario>") / "fields.npz",
        "sim/<scenario>/case.json": P.scenario_dir("<scenario>") / "case.json",
        "sim/<scenario>/network.vtp": P.scenario_dir("<scenario>") / "network.vtp",
        "sim/batch_<k>.json": P.batch_manifest("<k>"),
        "analysis/metrics.csv": P.analysis.metrics_csv, "analysis/sweep.csv": P.analysis.sweep_csv,
        "analysis/territories.csv": P.analysis.territories_csv, "analysis/bands.csv": P.analysis.bands_csv,
        "analysis/<scenario>/wia.csv": P.analysis.wia_csv("<scenario>"),
        "analysis/<scenario>/wia_series.csv": P.analysis.wia_series_csv("<scenario>"),
        "report.html": P.report_html, "figures/*.png": P.figures_dir / "*.png",
        "logs/<rule>[_<k>].log": P.logs_dir / "<rule>[_<k>].log",
        "benchmarks/<rule>[_<k>].tsv": P.root / "benchmarks" / "<rule>[_<k>].tsv",
        "status/<rule>[_<k>].json": P.status_dir / "<rule>[_<k>].json",
    }
    documented = documented_paths()
    assert sorted(documented) == sorted(made)
    for rel, path in made.items():
        assert path == Path("results", "p1", rel), rel


def test_job_names_of_logs_benchmarks_and_status():
    assert P.log("check") == Path("results/p1/logs/check.log")
    assert P.benchmark("simulate", 3) == Path("results/p1/benchmarks/simulate_3.tsv")
    assert P.status("simulate", "{batch}") == Path("results/p1/status/simulate_{batch}.json")
    assert [parse_job(job_name(s, 2)) for s in STAGES] == [(s, 2 if s == "simulate" else None) for s in STAGES]
    with pytest.raises(ValueError):
        job_name("simulate")  # a simulation job is one batch
    with pytest.raises(ValueError):
        P.log("simulat")
    c = CohortLayout("results")
    assert (c.summary_csv, c.report_html, c.log, c.benchmark) == (
        Path("results/cohort/summary.csv"), Path("results/cohort/report.html"), Path("results/logs/cohort.log"),
        Path("results/benchmarks/cohort.tsv"))


def test_a_result_folder_finds_its_patients_layout_only_inside_one():
    layout = ResultsLayout.of("results", "p1")
    assert ResultsLayout.of_scenario_dir(layout.scenario_dir("ctrl")) == layout
    assert ResultsLayout.of_scenario_dir(Path("elsewhere/ctrl")) is None  # `simulate --out elsewhere/ctrl`
    assert ResultsLayout.of_scenario_dir(layout.cases_dir / "ctrl") is None


def test_a_stage_invalidates_the_later_stages_only():
    outputs = {"check": {"provenance.json"}, "geometry": {"geometry"}, "calibrate": {"calibration"}, "cases": {"cases"},
               "simulate": {"sim"},
               "analyse": {"analysis"}, "report": {"report.html", "figures"}}
    status = {s: f"status/{'simulate_*' if s == 'simulate' else s}.json" for s in STAGES}
    for i, stage in enumerate(STAGES):
        later = STAGES[i + 1:]
        expected = {o for s in later for o in outputs[s]} | {status[s] for s in later}
        assert {str(p.relative_to(P.root)) for p in P.invalidated(stage)} == expected, stage
    assert P.invalidated("report") == []


def test_statuses_newest_first_and_the_latest_failure(tmp_path):
    import os

    lay = ResultsLayout(tmp_path / "p1")
    write_status(lay.status("check"), stage="check", status="ok", reason="checked", inputs={})
    write_status(lay.status("simulate", 1), stage="simulate", status="failed", reason="blew up", inputs={})
    write_status(lay.status("simulate", 2), stage="simulate", status="ok", reason="ran", inputs={})
    for job, t in (("check", 100), ("simulate_1", 200), ("simulate_2", 300)):
        os.utime(lay.status_dir / f"{job}.json", (t, t))
    assert [s.job for s in read_statuses(lay)] == ["simulate_2", "simulate_1", "check"]
    assert latest_failure(lay).describe() == "simulate_1.log: blew up"
    assert latest_failure(lay, since=250) is None
    lay.status("analyse").write_text("{not json")
    assert latest_failure(lay).job == "analyse"  # an unreadable status file counts as a failure, saying so
    assert "not a readable status file" in latest_failure(lay).reason


def test_a_stage_command_writes_its_status_ok_failed_or_after_a_crash(tmp_path, monkeypatch, capsys):
    """`--status` is written when the command ends, whatever the end: the summary line, the failure
    paragraph the command prints, or a crash (whose traceback still propagates); an old status is removed
    first."""
    import json

    from cow_pipeline import cli

    folder = ROOT / "data" / "patients" / "kang2023_two_daughter"
    status = tmp_path / "status" / "check.json"
    inputs = [str(folder / "patient.yaml"), str(folder)]
    assert cli.main(["check", str(folder), "--status", str(status), "--status-inputs", *inputs]) == 0
    ok = json.loads(status.read_text())
    out = capsys.readouterr().out.strip()
    assert (ok["stage"], ok["job"], ok["status"], ok["reason"]) == ("check", "check", "ok", out)
    assert set(ok["inputs"]) == {str(folder / f) for f in ("README.md", "inflow_ica.csv", "patient.yaml", "vessels.csv")}

    assert cli.main(["check", str(tmp_path / "nowhere"), "--status", str(status)]) == 2
    failed = json.loads(status.read_text())
    assert failed["status"] == "failed" and failed["reason"] == capsys.readouterr().err.strip()
    assert failed["reason"].startswith("cow-pipeline check: bad input: ") and failed["inputs"] == {}

    def crash(_):
        raise RuntimeError("a bug")

    monkeypatch.setattr(cli, "check_patient", crash)
    with pytest.raises(RuntimeError):
        cli.main(["check", str(folder), "--status", str(status)])
    crashed = json.loads(status.read_text())
    assert crashed["status"] == "failed" and "internal error: RuntimeError: a bug" in crashed["reason"]
