"""Helpers for the workflow tests: a tiny cohort in a temporary folder, Snakemake run on it, the jobs it plans.

The tiny cohort: `kang` (the thesis's two-daughter model, a vessel table; scenarios 0 % and 90 % MCA
stenosis) and `carotid` (the VMTK carotid surface through the geometry stage; its baseline).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PATIENTS = ROOT / "data" / "patients"
SNAKEMAKE = Path(sys.executable).with_name("snakemake")
SCENARIOS = {"kang": ["mca_stenosis_00", "mca_stenosis_90"], "carotid": ["baseline"]}
SOURCES = {"kang": "kang2023_two_daughter", "carotid": "vmtk_carotid_surface"}


def snakemake(workdir: Path, *args, timeout: float = 600, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([str(SNAKEMAKE), "--snakefile", str(ROOT / "Snakefile"), "--directory", str(workdir),
                           *args], capture_output=True, text=True, timeout=timeout, env=env)


def planned_jobs(workdir: Path, *args) -> list[tuple[str, str | None]]:
    """The jobs a dry run plans, as (rule, patient) (patient None for cohort), without the `all` target."""
    proc = snakemake(workdir, "--dry-run", *args)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    out = proc.stdout + proc.stderr
    if "Nothing to be done" in out:
        return []
    jobs = []
    for block in re.split(r"\n(?=\[[^\n]*\]\n(?:local)?rule )", out):
        m = re.search(r"^(?:local)?rule (\w+):$", block, re.MULTILINE)
        if not m or m.group(1) == "all":
            continue
        w = re.search(r"^\s+wildcards: .*?patient=([^,\s]+)", block, re.MULTILINE)
        jobs.append((m.group(1), w.group(1) if w else None))
    return sorted(jobs, key=lambda j: (j[0], j[1] or ""))


# files whose content must not depend on where the jobs ran (no times, dates or host paths in them)
SAME = ["cohort/summary.csv", "carotid/geometry/network.json", "carotid/geometry/vessels.csv",
        *(f"{p}/analysis/{f}" for p in SCENARIOS for f in ("metrics.csv", "sweep.csv")),
        *(f"{p}/cases/{s}.json" for p, sc in SCENARIOS.items() for s in sc),
        *(f"{p}/sim/{s}/{f}" for p, sc in SCENARIOS.items() for s in sc for f in ("waveforms.csv", "case.json")),
        *(f"{p}/analysis/{s}/wia.csv" for p, sc in SCENARIOS.items() for s in sc)]


def result_files(results: Path) -> list[str]:
    return sorted(str(p.relative_to(results)) for p in results.rglob("*") if p.is_file())


def assert_same_results(workdir: Path, local: Path):
    """workdir's results/ has the files of the local run's, SAME byte for byte and each summary.json equal
    but for its wall time."""
    assert result_files(workdir / "results") == result_files(local / "results")
    for f in SAME:
        assert (workdir / "results" / f).read_bytes() == (local / "results" / f).read_bytes(), f
    for p, sc in SCENARIOS.items():
        for s in sc:
            a, b = (json.loads((d / "results" / p / "sim" / s / "summary.json").read_text()) for d in (workdir, local))
            a.pop("wall_time_s"), b.pop("wall_time_s")
            assert a == b, f"{p}/{s}"


def make_cohort(workdir: Path, patients: dict[str, str | None] | None = None, scenarios=None, extra: str = "") -> Path:
    """A workdir with patients/<name>/ copied from data/patients/<source>/ and config/config.yaml."""
    patients = patients if patients is not None else SOURCES
    for name, source in patients.items():
        if source is not None:
            shutil.copytree(PATIENTS / source, workdir / "patients" / name)
    (workdir / "config").mkdir(parents=True, exist_ok=True)
    scen = scenarios if scenarios is not None else sorted({s for v in SCENARIOS.values() for s in v})
    (workdir / "config" / "config.yaml").write_text(
        f"patients_dir: patients\nresults_dir: results\nscenarios: [{', '.join(scen)}]\n{extra}")
    return workdir


@pytest.fixture(scope="session")
def local_run(tmp_path_factory):
    """The tiny cohort run once with `snakemake --cores 2`: (workdir, the finished process)."""
    if not SNAKEMAKE.exists():
        pytest.skip("snakemake is not installed in this environment")
    wd = make_cohort(tmp_path_factory.mktemp("local"))
    proc = snakemake(wd, "--cores", "2")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return wd, proc
