# geometry: a patient's segmentation -> results/<patient>/geometry/{network.json, vessels.csv, variant.json, qc.png}.
# The input is patient.yaml's `geometry:` file, else the one label map / surface / centerline file in
# the patient's folder (a folder may hold only a segmentation and a README, like the TopCoW demo).
# Patients with a vessel_table (or network_json) skip this stage. Helpers come from common.smk.


rule geometry:
    input:
        seg=lambda wc: geometry_input(wc.patient),
        checked=lambda wc: checked(wc.patient),
    output:
        network=path_str(PATTERN.geometry_network),
        vessels=path_str(PATTERN.geometry_vessels),
        variant=path_str(PATTERN.geometry_variant),
        qc=path_str(PATTERN.geometry_qc),
    conda:
        "../envs/cow_pipeline.yaml"
    log:
        text=path_str(PATTERN.log("geometry")),
        status=path_str(PATTERN.status("geometry")),
    benchmark:
        path_str(PATTERN.benchmark("geometry"))
    threads: 1
    resources:
        mem_mb=4000,
        runtime=10,
    params:
        cow=COW,
        later=lambda wc: later_outputs(wc.patient, "geometry"),
        out=lambda wc, output: os.path.dirname(output.network),
        patient=lambda wc: os.path.join(patient_dir(wc.patient), "patient.yaml"),
        inputs=lambda wc, input: status_inputs([input.seg, os.path.join(patient_dir(wc.patient), "patient.yaml")]),
    shell:
        "rm -rf {params.later} && {params.cow} geometry {input.seg} --out {params.out} --patient {params.patient} "
        "--status {log.status} --status-inputs {params.inputs} > {log.text} 2>&1"


rule geometry_all:
    input:
        geometry_targets(),
