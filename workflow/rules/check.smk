# check: a patient folder -> results/<patient>/provenance.json (configuration, input SHA-256, package
# versions, git revision). Runs first for every patient: a broken folder fails here, with one paragraph
# naming the file and field in logs/check.log, and only this patient's jobs stop.


rule check:
    input:
        files=lambda wc: patient_files(wc.patient),
    output:
        os.path.join(RESULTS, "{patient}", "provenance.json"),
    conda:
        "../envs/cow_pipeline.yaml"
    log:
        os.path.join(RESULTS, "{patient}", "logs", "check.log"),
    benchmark:
        os.path.join(RESULTS, "{patient}", "benchmarks", "check.tsv")
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        cow=COW,
        later=lambda wc: later_outputs(wc.patient, "check"),
        folder=lambda wc: patient_dir(wc.patient),
    shell:
        "rm -rf {params.later} && {params.cow} check {params.folder} --out {output} > {log} 2>&1"
