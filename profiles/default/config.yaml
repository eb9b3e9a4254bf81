# Local runs: Snakemake reads this workflow profile by itself (it looks for profiles/default/ beside the
# Snakefile), so `snakemake --cores 2` runs with these settings; a --workflow-profile given on the command
# line replaces it.
cores: 2
printshellcmds: true
rerun-incomplete: true
# The default ILP scheduler solves an integer program (PuLP) at every scheduling step; on a cohort of
# 100 patients (600 jobs) that cost Snakemake's own process about 750 CPU-s, a quarter of what the jobs
# themselves need (benchmarks/cohort.py). Greedy scheduling is the right choice here: every job is
# single-threaded and no rule writes temp() files whose early deletion the ILP would plan for.
scheduler: greedy
