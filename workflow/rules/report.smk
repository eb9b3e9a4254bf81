# report: a patient's results -> report.html (self-contained) and figures/*.png (also in `snakemake --report`).
# cohort: every patient's analysis -> results/cohort/{summary.csv, report.html}. When a patient fails, the
# cohort rule cannot run (its inputs are missing); the Snakefile's onerror handler then builds the same
# cohort report from what exists, listing that patient with the reason from its logs (docs/cluster.md).


rule report:
    input:
        analysis=os.path.join(RESULTS, "{patient}", "analysis"),
        batches=lambda wc: batch_manifests(wc.patient),
        provenance=lambda wc: checked(wc.patient),
        geometry=lambda wc: qc_image(wc.patient),
        files=lambda wc: patient_files(wc.patient),
    output:
        html=os.path.join(RESULTS, "{patient}", "report.html"),
        figures=report(
            directory(os.path.join(RESULTS, "{patient}", "figures")),
            patterns=["{name}.png"],
            caption="../report/patient_figures.rst",
            category="Patients",
            subcategory="{patient}",
        ),
    conda:
        "../envs/cow_pipeline.yaml"
    log:
        os.path.join(RESULTS, "{patient}", "logs", "report.log"),
    benchmark:
        os.path.join(RESULTS, "{patient}", "benchmarks", "report.tsv")
    threads: 1
    resources:
        mem_mb=4000,
        runtime=lambda wc: 10 + len(scenarios_of(wc.patient)) // 10,
    params:
        cow=COW,
        results=lambda wc, output: os.path.dirname(output.html),
        patient_dir=lambda wc: patient_dir(wc.patient),
    shell:
        "{params.cow} report {params.results} --out {output.html} --patient-dir {params.patient_dir} > {log} 2>&1"


rule cohort:
    input:
        patient_targets(),
    output:
        summary=os.path.join(RESULTS, "cohort", "summary.csv"),
        html=report(os.path.join(RESULTS, "cohort", "report.html"), caption="../report/cohort.rst",
                    category="Cohort"),
    conda:
        "../envs/cow_pipeline.yaml"
    log:
        os.path.join(RESULTS, "logs", "cohort.log"),
    benchmark:
        os.path.join(RESULTS, "benchmarks", "cohort.tsv")
    threads: 1
    resources:
        mem_mb=4000,
        runtime=10,
    params:
        cow=COW,
        results=lambda wc, output: os.path.dirname(os.path.dirname(output.summary)),
        patients=" ".join(cohort_patients()),
        out=lambda wc, output: os.path.dirname(output.summary),
    shell:
        "{params.cow} cohort {params.results} --out {params.out} --patients {params.patients} > {log} 2>&1"
