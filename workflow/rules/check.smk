# check: a patient folder -> results/<patient>/provenance.json (configuration, input SHA-256, package
# versions, git revision). Runs first for every patient: a broken folder fails here, with one paragraph
# naming the file and field in logs/check.log and status/check.json, and only this patient's jobs stop.
# Every rule's status/<job>.json is a log of the job, not an output: Snakemake keeps a failed job's logs
# (docs/contracts.md, "Status files").


rule check:
    input:
        files=lambda wc: patient_files(wc.patient),
    output:
        path_str(PATTERN.provenance),
    conda:
        "../envs/cow_pipeline.yaml"
    log:
        text=path_str(PATTERN.log("check")),
        status=path_str(PATTERN.status("check")),
    benchmark:
        path_str(PATTERN.benchmark("check"))
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        cow=COW,
        later=lambda wc: later_outputs(wc.patient, "check"),
        folder=lambda wc: patient_dir(wc.patient),
        inputs=lambda wc, input: status_inputs(input),
    shell:
        "rm -rf {params.later} && {params.cow} check {params.folder} --out {output} "
        "--status {log.status} --status-inputs {params.inputs} > {log.text} 2>&1"
