# analyse: a patient's simulation results -> analysis/ (metrics.csv, sweep.csv, <scenario>/{wia.csv, wia_series.csv}).
# The folder is one output, written whole (atomically) by `cow-pipeline analyse`.


rule analyse:
    input:
        lambda wc: batch_manifests(wc.patient),
    output:
        directory(os.path.join(RESULTS, "{patient}", "analysis")),
    conda:
        "../envs/cow_pipeline.yaml"
    log:
        os.path.join(RESULTS, "{patient}", "logs", "analyse.log"),
    benchmark:
        os.path.join(RESULTS, "{patient}", "benchmarks", "analyse.tsv")
    threads: 1
    resources:
        mem_mb=4000,
        runtime=lambda wc: 10 + len(scenarios_of(wc.patient)) // 10,
    params:
        cow=COW,
        later=lambda wc: later_outputs(wc.patient, "analyse"),
        sims=lambda wc: " ".join(sim_dirs(wc.patient)),
    shell:
        "rm -rf {params.later} && {params.cow} analyse {params.sims} --out {output} > {log} 2>&1"
