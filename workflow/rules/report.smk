# report: a patient's results -> report.html (self-contained) and figures/*.png (also in `snakemake --report`).
# cohort: every patient's analysis -> results/cohort/{summary.csv, report.html}. When a patient fails, the
# cohort rule cannot run (its inputs are missing); the Snakefile's onerror handler then builds the same
# cohort report from what exists, listing that patient with the reason from its status files
# (status/<job>.json; docs/cluster.md).


rule report:
    input:
        analysis=path_str(PATTERN.analysis_dir),
        batches=lambda wc: batch_manifests(wc.patient),
        provenance=lambda wc: checked(wc.patient),
        geometry=lambda wc: qc_image(wc.patient),
        calibration=lambda wc: calibration_of(wc.patient),
        files=lambda wc: patient_files(wc.patient),
    output:
        html=path_str(PATTERN.report_html),
        figures=report(
            directory(path_str(PATTERN.figures_dir)),
            patterns=["{name}.png"],
            caption="../report/patient_figures.rst",
            category="Patients",
            subcategory="{patient}",
        ),
    conda:
        "../envs/cow_pipeline.yaml"
    log:
        text=path_str(PATTERN.log("report")),
        status=path_str(PATTERN.status("report")),
    benchmark:
        path_str(PATTERN.benchmark("report"))
    threads: 1
    resources:
        mem_mb=4000,
        runtime=lambda wc: 10 + len(scenarios_of(wc.patient)) // 10,
    params:
        cow=COW,
        results=lambda wc, output: os.path.dirname(output.html),
        patient_dir=lambda wc: patient_dir(wc.patient),
        inputs=lambda wc, input: status_inputs(input),
    shell:
        "{params.cow} report {params.results} --out {output.html} --patient-dir {params.patient_dir} "
        "--status {log.status} --status-inputs {params.inputs} > {log.text} 2>&1"


rule cohort:
    input:
        patient_targets(),
    output:
        summary=path_str(COHORT.summary_csv),
        html=report(path_str(COHORT.report_html), caption="../report/cohort.rst", category="Cohort"),
    conda:
        "../envs/cow_pipeline.yaml"
    log:
        path_str(COHORT.log),
    benchmark:
        path_str(COHORT.benchmark)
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
