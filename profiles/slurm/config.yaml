# Cluster runs (needs `pip install snakemake-executor-plugin-slurm`):
#   snakemake --workflow-profile profiles/slurm
# Resources per rule come from the rules (mem_mb, runtime in minutes). One SLURM job per patient for its
# short steps before (check, geometry, cases) and after (analyse, report) the simulations; each simulate
# job runs up to cases_per_job cases in one process (docs/cluster.md).
executor: slurm
jobs: 100
latency-wait: 60
rerun-incomplete: true
printshellcmds: true
groups:
  - check=prep
  - geometry=prep
  - cases=prep
  - analyse=post
  - report=post
default-resources:
  slurm_partition: "standard"
  mem_mb: 2000
  runtime: 30
