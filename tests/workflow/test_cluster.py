"""The cluster path: the whole workflow through snakemake-executor-plugin-cluster-generic with the
project's profile (profiles/cluster-generic), its submit command replaced by a script that runs
each job script in the background. Jobs really are submitted (per-patient groups, one per simulation
batch) and the results equal the local run's."""

from __future__ import annotations

from collections import Counter

import pytest

from .conftest import ROOT, SNAKEMAKE, assert_same_results, make_cohort, snakemake

pytestmark = pytest.mark.skipif(not SNAKEMAKE.exists(), reason="snakemake is not installed in this environment")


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
    assert_same_results(wd, local)
