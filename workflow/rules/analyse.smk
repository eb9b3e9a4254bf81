# analyse: a patient's simulation results -> analysis/ (metrics.csv, sweep.csv, <scenario>/{wia.csv, wia_series.csv}).
# The folder is one output, written whole (atomically) by `cow-pipeline analyse`.


rule analyse:
    input:
        lambda wc: batch_manifests(wc.patient),
    output:
        directory(path_str(PATTERN.analysis_dir)),
    conda:
        "../envs/cow_pipeline.yaml"
    log:
        text=path_str(PATTERN.log("analyse")),
        status=path_str(PATTERN.status("analyse")),
    benchmark:
        path_str(PATTERN.benchmark("analyse"))
    threads: 1
    resources:
        mem_mb=4000,
        runtime=lambda wc: 10 + len(scenarios_of(wc.patient)) // 10,
    params:
        cow=COW,
        later=lambda wc: later_outputs(wc.patient, "analyse"),
        sims=lambda wc: " ".join(sim_dirs(wc.patient)),
        inputs=lambda wc, input: status_inputs([*input, *sim_dirs(wc.patient)]),
    shell:
        "rm -rf {params.later} && {params.cow} analyse {params.sims} --out {output} "
        "--status {log.status} --status-inputs {params.inputs} > {log.text} 2>&1"
