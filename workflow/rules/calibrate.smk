# calibrate: a patient with a `calibrate:` block in patient.yaml -> calibration/calibration.json (the outlet
# factors that meet its targets: a linear fit on the network's mean and linearised solution, then a few full
# simulations of the control; calibration.py). The cases rule builds every scenario with those factors.
# Patients without the block skip this stage.


rule calibrate:
    input:
        checked=lambda wc: checked(wc.patient),
        network=lambda wc: geometry_source(wc.patient),
        files=lambda wc: patient_files(wc.patient),
    output:
        directory(path_str(PATTERN.calibration_dir)),
    conda:
        "../envs/cow_pipeline.yaml"
    log:
        text=path_str(PATTERN.log("calibrate")),
        status=path_str(PATTERN.status("calibrate")),
    benchmark:
        path_str(PATTERN.benchmark("calibrate"))
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    params:
        cow=COW,
        later=lambda wc: later_outputs(wc.patient, "calibrate"),
        patient=lambda wc: os.path.join(patient_dir(wc.patient), "patient.yaml"),
        network_arg=lambda wc, input: (
            f"--network {input.network}" if input.network.endswith(".json") else ""
        ),
        inputs=lambda wc, input: status_inputs(dict.fromkeys([input.network, *input.files])),
    shell:
        "rm -rf {params.later} && {params.cow} calibrate {params.patient} {params.network_arg} --out {output} "
        "--status {log.status} --status-inputs {params.inputs} > {log.text} 2>&1"
