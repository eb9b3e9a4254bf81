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
# Snakemake's rate limiter (default 100 jobs per 1 s) re-runs the job selection one timespan after every
# selection, and every finished job starts one more such chain: after N jobs, N selections a second, each
# over all ready jobs (170 timer threads and ~40 % of a core half-way through a 100-patient cohort). A
# 10 s timespan makes them ten times rarer (a longer one delays the exit: Snakemake waits for its
# timers); 200 jobs per 10 s is no limit for jobs that take seconds each.
max-jobs-per-timespan: "200/10s"
