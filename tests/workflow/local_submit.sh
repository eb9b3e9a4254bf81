#!/bin/sh
# The workflow tests' batch system: cluster-generic calls `sh local_submit.sh NAME JOBSCRIPT`. The job
# script runs in the background, as a scheduler would run it, and its process id is the job id. Each
# submission is listed in submitted.txt (NAME JOBSCRIPT) in the working directory.
name="$1"
jobscript="$2"
mkdir -p cluster_jobs
echo "$name $jobscript" >> submitted.txt
nohup sh "$jobscript" > "cluster_jobs/$name-$(basename "$jobscript").out" 2>&1 < /dev/null &
echo $!
