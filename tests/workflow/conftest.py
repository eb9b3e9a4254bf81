"""Helpers for the workflow tests: a tiny cohort in a temporary folder, Snakemake run on it, the jobs it plans.

The tiny cohort: `kang` (the thesis's two-daughter model, a vessel table; scenarios 0 % and 90 % MCA
stenosis) and `carotid` (the VMTK carotid surface through the geometry stage; its baseline).
"""

from __future__ import annotations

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


def snakemake(workdir: Path, *args, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([str(SNAKEMAKE), "--snakefile", str(ROOT / "Snakefile"), "--directory", str(workdir),
                           *args], capture_output=True, text=True, timeout=timeout)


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
