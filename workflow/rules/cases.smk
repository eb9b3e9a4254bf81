# cases: patient.yaml + network -> cases/<scenario>.json, one self-contained case per scenario (all of
# the patient's scenarios and sweeps, in one job; the folder is written whole). A patient with a
# `calibrate:` block gets its outlets from the calibrate rule's calibration.json (calibrate.smk).


rule cases:
    input:
        checked=lambda wc: checked(wc.patient),
        network=lambda wc: geometry_source(wc.patient),
        files=lambda wc: patient_files(wc.patient),
        calibration=lambda wc: calibration_of(wc.patient),
    output:
        directory(path_str(PATTERN.cases_dir)),
    conda:
        "../envs/cow_pipeline.yaml"
    log:
        text=path_str(PATTERN.log("cases")),
        status=path_str(PATTERN.status("cases")),
    benchmark:
        path_str(PATTERN.benchmark("cases"))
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
        calibration_arg=lambda wc, input: (
            f"--calibration {input.calibration}/calibration.json" if input.calibration else ""
        ),
        inputs=lambda wc, input: status_inputs(dict.fromkeys([input.network, *input.files, *input.calibration])),
    shell:
        "rm -rf {params.later} && {params.cow} cases {params.patient} {params.network_arg} "
        "{params.calibration_arg} --out {output} "
        "--status {log.status} --status-inputs {params.inputs} > {log.text} 2>&1"
