# SLURM (snakemake-executor-plugin-slurm, in the `workflow` extra):
#   snakemake --workflow-profile profiles/slurm --keep-going
# Nothing in here names a site: the partition and the account come from sbatch's own variables
#   SBATCH_PARTITION=<partition> SBATCH_ACCOUNT=<account> snakemake --workflow-profile profiles/slurm
# and when they are unset the plugin takes the partition `sinfo` marks as default (`*`) and submits with
# the account it finds in the user's recent jobs, or with none (docs/cluster.md, "SLURM").
# Resources per rule come from the rules (mem_mb, runtime in minutes). One SLURM job per patient for its
# short steps before (check, geometry, cases) and after (analyse, report) the simulations; each simulate
# job runs up to cases_per_job cases in one process.
executor: slurm
jobs: 100
latency-wait: 60
rerun-incomplete: true
printshellcmds: true
# job states from squeue, which asks slurmctld and so works on every cluster, with or without accounting
# (slurmdbd); sacct answers "Slurm accounting storage is disabled" without it and the run never ends.
# squeue lists a finished job for MinJobAge seconds (SLURM's default 300); with a MinJobAge below three
# times the first status check's delay (40 s) the plugin itself switches to sacct when sacct is installed.
slurm-status-command: squeue
groups:
  - check=prep
  - geometry=prep
  - cases=prep
  - analyse=post
  - report=post
default-resources:
  # Snakemake expands $VARIABLES in resource expressions when it evaluates them; an unset variable stays
  # as written ('$SBATCH_PARTITION'), which these expressions turn into '' (= not given). The plugin's
  # fallbacks pass `-p`/`-A` on sbatch's command line, which would override the variables, so the
  # profile forwards them instead of leaving them to sbatch.
  slurm_partition: >-
    '' if '$SBATCH_PARTITION'.startswith('$') else '$SBATCH_PARTITION'
  slurm_account: >-
    '' if '$SBATCH_ACCOUNT'.startswith('$') else '$SBATCH_ACCOUNT'
  mem_mb: 2000
  runtime: 30
