# simulate: up to cases_per_job cases of a patient in one process (`cow-pipeline simulate-batch`) ->
# sim/<scenario>/{waveforms.csv, summary.json, fields.npz, case.json, network.vtp, network_series.pvd +
# network_series/} for each, then sim/batch_<k>.json.
# The manifest is the job's output and is written last, only when every case of the batch ran: a killed
# or failed batch leaves no output, and the next run redoes it. The log shows each cycle's change and one
# line per case; status/simulate_<k>.json lists each case's outcome.


rule simulate:
    input:
        path_str(PATTERN.cases_dir),
    output:
        path_str(PATTERN.batch_manifest("{batch}")),
    conda:
        "../envs/cow_pipeline.yaml"
    log:
        text=path_str(PATTERN.log("simulate", "{batch}")),
        status=path_str(PATTERN.status("simulate", "{batch}")),
    benchmark:
        path_str(PATTERN.benchmark("simulate", "{batch}"))
    threads: 1
    resources:
        mem_mb=2000,
        runtime=lambda wc: 10 + 5 * len(batch_scenarios(wc.patient, wc.batch)),
    params:
        cow=COW,
        later=lambda wc: later_outputs(wc.patient, "simulate"),
        cases=lambda wc: status_inputs(
            layout(wc.patient).case_file(sc) for sc in batch_scenarios(wc.patient, wc.batch)
        ),
        out=lambda wc: path_str(layout(wc.patient).sim_dir),
        fields=FIELDS_ARG,
        series=SERIES_ARG,
    shell:
        "rm -rf {params.later} && {params.cow} simulate-batch {params.cases} --out-root {params.out} {params.fields} {params.series} "
        "--manifest {output} --status {log.status} --status-inputs {params.cases} > {log.text} 2>&1"
