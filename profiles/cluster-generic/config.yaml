# Any batch system with a submit command (snakemake-executor-plugin-cluster-generic, in the `workflow` extra):
#   snakemake --workflow-profile profiles/cluster-generic
# The submit command below is SLURM's sbatch; put your site's (qsub, bsub, ...) with the same resources.
# Snakemake appends the job script to it and reads the job id from its output. docs/cluster.md explains
# how a cohort maps onto jobs.
executor: cluster-generic
cluster-generic-submit-cmd: >-
  mkdir -p results/logs/cluster &&
  sbatch --parsable --job-name=cow-{name} --cpus-per-task={threads} --mem={resources.mem_mb}
  --time={resources.runtime} --output=results/logs/cluster/{name}-{jobid}-%j.out
jobs: 100
latency-wait: 60
rerun-incomplete: true
printshellcmds: true
# One cluster job per patient for its short steps before (check, geometry, cases) and after (analyse,
# report) the simulations; each simulate job runs up to cases_per_job cases in one process.
groups:
  - check=prep
  - geometry=prep
  - cases=prep
  - analyse=post
  - report=post
default-resources:
  mem_mb: 2000
  runtime: 30
