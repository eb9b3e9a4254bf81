"""The cluster path: the whole workflow through snakemake-executor-plugin-cluster-generic with the
project's profile (profiles/cluster-generic), its submit command replaced by a script that runs
each job script in the background. Jobs really are submitted (per-patient groups, one per simulation
batch) and the results equal the local run's."""

from __future__ import annotations

import json
from collections import Counter

import pytest

from .conftest import ROOT, SCENARIOS, SNAKEMAKE, make_cohort, snakemake

pytestmark = pytest.mark.skipif(not SNAKEMAKE.exists(), reason="snakemake is not installed in this environment")

# files whose content must not depend on where the jobs ran (no times, dates or host paths in them)
SAME = ["cohort/summary.csv", "carotid/geometry/network.json", "carotid/geometry/vessels.csv",
        *(f"{p}/analysis/{f}" for p in SCENARIOS for f in ("metrics.csv", "sweep.csv")),
        *(f"{p}/cases/{s}.json" for p, sc in SCENARIOS.items() for s in sc),
        *(f"{p}/sim/{s}/{f}" for p, sc in SCENARIOS.items() for s in sc for f in ("waveforms.csv", "case.json")),
        *(f"{p}/analysis/{s}/wia.csv" for p, sc in SCENARIOS.items() for s in sc)]


def _files(results):
    return sorted(str(p.relative_to(results)) for p in results.rglob("*") if p.is_file())


def test_cluster_generic_run_submits_jobs_and_matches_the_local_run(local_run, tmp_path):
    pytest.importorskip("snakemake_executor_plugin_cluster_generic")
    local, _ = local_run
    wd = make_cohort(tmp_path)
    proc = snakemake(wd, "--workflow-profile", str(ROOT / "profiles" / "cluster-generic"),
                     "--cluster-generic-submit-cmd", f"sh {ROOT / 'tests' / 'workflow' / 'local_submit.sh'} {{name}}",
                     "--jobs", "2", "--latency-wait", "10")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    submitted = Counter(line.split()[0].split("_")[0] for line in (wd / "submitted.txt").read_text().splitlines())
    # per patient one job before the simulations (check, geometry, cases) and one after (analyse, report), one
    # per simulation batch; the cohort summary runs where snakemake runs
    assert submitted == {"prep": 2, "simulate": 2, "post": 2}
    assert _files(wd / "results") == _files(local / "results")
    for f in SAME:
        assert (wd / "results" / f).read_bytes() == (local / "results" / f).read_bytes(), f
    for p, sc in SCENARIOS.items():
        for s in sc:
            a, b = (json.loads((d / "results" / p / "sim" / s / "summary.json").read_text()) for d in (wd, local))
            a.pop("wall_time_s"), b.pop("wall_time_s")
            assert a == b, f"{p}/{s}"
