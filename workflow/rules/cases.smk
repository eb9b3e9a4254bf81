# cases: patient.yaml + network -> cases/<scenario>.json, one self-contained case per scenario (all of
# the patient's scenarios and sweeps, in one job; the folder is written whole).


rule cases:
    input:
        checked=lambda wc: checked(wc.patient),
        network=lambda wc: geometry_source(wc.patient),
        files=lambda wc: patient_files(wc.patient),
    output:
        directory(os.path.join(RESULTS, "{patient}", "cases")),
    conda:
        "../envs/cow_pipeline.yaml"
    log:
        os.path.join(RESULTS, "{patient}", "logs", "cases.log"),
    benchmark:
        os.path.join(RESULTS, "{patient}", "benchmarks", "cases.tsv")
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        cow=COW,
        later=lambda wc: later_outputs(wc.patient, "cases"),
        patient=lambda wc: os.path.join(patient_dir(wc.patient), "patient.yaml"),
        network_arg=lambda wc, input: (
            f"--network {input.network}" if input.network.endswith(".json") else ""
        ),
    shell:
        "rm -rf {params.later} && {params.cow} cases {params.patient} {params.network_arg} --out {output} > {log} 2>&1"
