# analyse: a patient's simulation results -> analysis/ (metrics.csv, sweep.csv, <scenario>/wia.csv).
# The folder is one output, written whole (atomically) by `cow-pipeline analyse`.


rule analyse:
    input:
        summaries=lambda wc: sim_files(wc.patient, "summary.json"),
        fields=lambda wc: sim_files(wc.patient, "fields.npz"),
        waveforms=lambda wc: sim_files(wc.patient, "waveforms.csv"),
    output:
        directory(os.path.join(RESULTS, "{patient}", "analysis")),
    conda:
        "../envs/cow_pipeline.yaml"
    log:
        os.path.join(RESULTS, "{patient}", "logs", "analyse.log"),
    threads: 1
    resources:
        mem_mb=4000,
        runtime=10,
    params:
        cow=COW,
        sims=lambda wc, input: " ".join(os.path.dirname(s) for s in input.summaries),
    shell:
        "{params.cow} analyse {params.sims} --out {output} > {log} 2>&1"
