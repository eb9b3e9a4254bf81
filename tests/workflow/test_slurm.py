"""The SLURM path: the whole workflow through snakemake-executor-plugin-slurm with the project's profile
(profiles/slurm) on a real one-node SLURM cluster that this test starts on this machine.

The cluster lives in a scratch folder: its own slurm.conf (SLURM_CONF points at it), its own munge key and
socket (a system munged, if any, is not touched), free TCP ports, no accounting (slurmdbd), the process
tracking and task plugins that need no cgroups. The test starts munged, slurmctld and slurmd in the
foreground as children of its own process and stops exactly those process ids at the end, also after a
failure. It needs root (slurmd runs the jobs as their user) and Debian's slurm-wlm and munge (`make test`
installs them as root). docs/cluster.md describes the same steps by hand.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import time
from collections import Counter
from pathlib import Path

import pytest

from .conftest import ROOT, SCENARIOS, SNAKEMAKE, SOURCES, assert_same_results, make_cohort, snakemake

DAEMONS = ("munged", "slurmctld", "slurmd")
CLIENTS = ("sbatch", "srun", "squeue", "sinfo", "scancel", "mungekey")
PARTITION = "cowtest"
START_TIMEOUT_S = 60  # munged, slurmctld and slurmd up and the node idle: about 2 s here

pytestmark = pytest.mark.skipif(not SNAKEMAKE.exists(), reason="snakemake is not installed in this environment")


def _which(name: str) -> str | None:
    """The program's path; the daemons live in /usr/sbin, which a non-login PATH may lack."""
    return shutil.which(name, path=f"{os.environ.get('PATH', '')}:/usr/sbin:/sbin")


def _free_ports(n: int) -> list[int]:
    """n TCP ports free on this machine now (bound together, so they differ)."""
    socks = [socket.socket() for _ in range(n)]
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def _node_hardware() -> tuple[int, int]:
    """(CPUs, RealMemory in MB) as slurmd itself detects them: a node that registers with less than its
    slurm.conf says is drained."""
    out = subprocess.run([_which("slurmd"), "-C"], capture_output=True, text=True, check=True).stdout
    fields = dict(f.split("=", 1) for f in out.split() if "=" in f)
    return int(fields["CPUs"]), int(fields["RealMemory"])


def write_conf(scratch: Path) -> dict[str, Path]:
    """slurm.conf of a one-node cluster (no cgroup.conf: its plugins need none), all its state, spool, pid
    and log files under scratch; the paths of the files written and of the daemons' logs."""
    for d in ("state", "spool", "munge", "log", "bin"):
        (scratch / d).mkdir(mode=0o700, exist_ok=True)
    host = socket.gethostname().split(".")[0]
    cpus, mem = _node_hardware()
    ctld_port, slurmd_port = _free_ports(2)
    paths = {"conf": scratch / "slurm.conf", "munge_socket": scratch / "munge" / "munge.socket",
             "munge_key": scratch / "munge" / "munge.key", "munged_log": scratch / "log" / "munged.log",
             "slurmctld_log": scratch / "log" / "slurmctld.log", "slurmd_log": scratch / "log" / "slurmd.log"}
    paths["conf"].write_text(f"""\
ClusterName=cowtest
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={ctld_port}
SlurmdPort={slurmd_port}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={paths['munge_socket']}
StateSaveLocation={scratch / 'state'}
SlurmdSpoolDir={scratch / 'spool'}
SlurmctldPidFile={scratch / 'slurmctld.pid'}
SlurmdPidFile={scratch / 'slurmd.pid'}
SlurmctldLogFile={paths['slurmctld_log']}
SlurmdLogFile={paths['slurmd_log']}
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MinJobAge=300
KillWait=5
InactiveLimit=0
NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory={mem} State=UNKNOWN
PartitionName={PARTITION} Nodes={host} Default=NO MaxTime=INFINITE State=UP
""")
    return paths


def _srun_wrapper(scratch: Path, conf: Path) -> Path:
    """bin/srun that points srun at the scratch slurm.conf. The plugin's job step runs `srun` with every
    SLURM_* variable but the job's ids removed (SLURM_CONF too): on a real cluster srun then reads
    /etc/slurm/slurm.conf, which this scratch cluster does not write."""
    srun = scratch / "bin" / "srun"
    srun.write_text(f'#!/bin/sh\nSLURM_CONF={conf} exec {_which("srun")} "$@"\n')
    srun.chmod(0o755)
    return srun.parent


class ScratchCluster:
    """munged, slurmctld and slurmd of one scratch folder, started as this process's children."""

    def __init__(self, scratch: Path):
        self.scratch = scratch
        self.paths = write_conf(scratch)
        self.env = {**os.environ, "SLURM_CONF": str(self.paths["conf"]),
                    "PATH": f"{_srun_wrapper(scratch, self.paths['conf'])}:{os.environ['PATH']}"}
        self.procs: dict[str, subprocess.Popen] = {}

    def _start(self, name: str, *args: str):
        log = open(self.scratch / "log" / f"{name}.out", "w")
        self.procs[name] = subprocess.Popen([_which(name), *args], stdout=log, stderr=subprocess.STDOUT,
                                            stdin=subprocess.DEVNULL, env=self.env, start_new_session=True)
        log.close()

    def logs(self) -> str:
        """The daemons' log files and their console output, for a failure message."""
        parts = []
        for f in sorted((self.scratch / "log").iterdir()):
            parts.append(f"--- {f.name}\n" + "\n".join(f.read_text(errors="replace").splitlines()[-40:]))
        for name, p in self.procs.items():
            state = "running" if p.poll() is None else f"exited {p.returncode}"
            parts.append(f"--- {name} (pid {p.pid}): {state}")
        return "\n".join(parts)

    def run(self, *cmd: str, check: bool = True) -> subprocess.CompletedProcess:
        proc = subprocess.run(cmd, capture_output=True, text=True, env=self.env, timeout=60)
        if check and proc.returncode != 0:
            raise AssertionError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr}\n{self.logs()}")
        return proc

    def start(self):
        p = self.paths
        subprocess.run([_which("mungekey"), "--create", f"--keyfile={p['munge_key']}"], check=True,
                       capture_output=True)
        # --force: the scratch folder's parents (/tmp) are writable by others, which munged refuses by default
        self._start("munged", "--foreground", "--force", f"--socket={p['munge_socket']}",
                    f"--key-file={p['munge_key']}", f"--log-file={p['munged_log']}",
                    f"--pid-file={self.scratch / 'munged.pid'}",
                    f"--seed-file={self.scratch / 'munge' / 'munged.seed'}")
        self._wait(lambda: p["munge_socket"].exists(), "munged's socket")
        self._start("slurmctld", "-D", "-i", "-f", str(p["conf"]))
        self._wait(lambda: self.run("sinfo", check=False).returncode == 0, "slurmctld answering sinfo")
        self._start("slurmd", "-D", "-f", str(p["conf"]), "-N", socket.gethostname().split(".")[0])
        node_state = lambda: self.run("sinfo", "-h", "-p", PARTITION, "-o", "%t", check=False).stdout.strip()
        self._wait(lambda: node_state() == "idle", "the node idle in sinfo")

    def _wait(self, ready, what: str):
        deadline = time.monotonic() + START_TIMEOUT_S
        while not ready():
            dead = [n for n, p in self.procs.items() if p.poll() is not None]
            if dead or time.monotonic() > deadline:
                why = f"{', '.join(dead)} exited" if dead else f"not within {START_TIMEOUT_S} s"
                raise AssertionError(f"scratch SLURM cluster: waiting for {what}: {why}\n{self.logs()}")
            time.sleep(0.5)

    def stop(self):
        """Cancel what is left of the cluster's jobs, then stop the daemons this object started (by pid,
        slurmd first), SIGKILL after 15 s."""
        if "slurmctld" in self.procs and self.procs["slurmctld"].poll() is None:
            try:
                self.run("scancel", "--partition", PARTITION, check=False)
            except subprocess.TimeoutExpired:
                pass  # the daemons are stopped below all the same
        for name in ("slurmd", "slurmctld", "munged"):
            proc = self.procs.get(name)
            if proc is None or proc.poll() is not None:
                continue
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=5)


@pytest.fixture(scope="module")
def slurm_cluster(tmp_path_factory):
    if os.geteuid() != 0:
        pytest.skip("the scratch SLURM cluster needs root (slurmd runs the jobs as their user)")
    missing = [b for b in (*DAEMONS, *CLIENTS) if _which(b) is None]
    if missing:
        pytest.skip(f"SLURM or munge is not installed (missing {', '.join(missing)}); "
                    "`make test` as root installs slurm-wlm and munge with apt-get")
    pytest.importorskip("snakemake_executor_plugin_slurm")
    cluster = ScratchCluster(tmp_path_factory.mktemp("slurm"))
    try:
        cluster.start()
        yield cluster
    finally:
        cluster.stop()


@pytest.mark.slow
def test_slurm_run_submits_jobs_and_matches_the_local_run(local_run, slurm_cluster, tmp_path):
    local, _ = local_run
    wd = make_cohort(tmp_path)
    env = {**slurm_cluster.env, "SBATCH_PARTITION": PARTITION}
    env.pop("SBATCH_ACCOUNT", None)
    start = time.monotonic()
    # short first status check: the jobs here take seconds (the profile keeps the plugin's 40 s)
    proc = snakemake(wd, "--workflow-profile", str(ROOT / "profiles" / "slurm"), "--jobs", "2",
                     "--latency-wait", "10", "--slurm-init-seconds-before-status-checks", "2", "--verbose", env=env)
    wall = time.monotonic() - start
    jobs = slurm_cluster.run("squeue", "--states=all", "--noheader",
                             "--format=%i|%j|%P|%T|%M|%N|%k").stdout.strip().splitlines()
    print(f"snakemake through SLURM: exit {proc.returncode}, {wall:.0f} s; SLURM jobs (squeue --states=all):")
    print("JOBID|NAME|PARTITION|STATE|TIME|NODE|COMMENT")
    print("\n".join(jobs))
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-5000:]
    # the profile passed the partition of SBATCH_PARTITION on sbatch's command line
    sbatch_calls = [line for line in proc.stderr.splitlines() if "sbatch call:" in line]
    print("first sbatch call (up to the job's command):", sbatch_calls[0].split("--wrap")[0] if sbatch_calls else None)
    assert sbatch_calls and all(f"-p {PARTITION}" in c for c in sbatch_calls), sbatch_calls
    states = Counter(j.split("|")[3] for j in jobs)
    assert states == {"COMPLETED": 6}, jobs
    # per patient one job before the simulations (check, geometry, cases), one per simulation batch, one
    # after (analyse, report); the cohort summary runs where snakemake runs
    # the plugin's comment: rule_<rule>_wildcards_<values> for a job, rule_<group>_<member rules> for a group
    kinds = Counter(j.split("|")[6].split("_")[1] for j in jobs)
    assert kinds == {"prep": 2, "simulate": 2, "post": 2}, jobs
    assert_same_results(wd, local)


def _planned_resources(workdir: Path, env: dict) -> set[tuple[str, str]]:
    """(slurm_partition, slurm_account) of every job a dry run with the SLURM profile plans."""
    proc = snakemake(workdir, "--workflow-profile", str(ROOT / "profiles" / "slurm"), "--dry-run", env=env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    found = set()
    for line in proc.stdout.splitlines():
        if line.strip().startswith("resources:"):
            res = dict(r.strip().split("=", 1) for r in line.split(":", 1)[1].split(",") if "=" in r)
            found.add((res["slurm_partition"], res["slurm_account"]))
    return found


def test_slurm_profile_takes_partition_and_account_from_sbatch_variables(tmp_path):
    pytest.importorskip("snakemake_executor_plugin_slurm")
    wd = make_cohort(tmp_path, {"kang": SOURCES["kang"]}, scenarios=SCENARIOS["kang"])
    unset = {k: v for k, v in os.environ.items() if k not in ("SBATCH_PARTITION", "SBATCH_ACCOUNT")}
    # unset: not given, and the plugin falls back to the cluster's default partition and a guessed account
    assert _planned_resources(wd, unset) == {("", "")}
    given = {**unset, "SBATCH_PARTITION": "long", "SBATCH_ACCOUNT": "proj42"}
    assert _planned_resources(wd, given) == {("long", "proj42")}
