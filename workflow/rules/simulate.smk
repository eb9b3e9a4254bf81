# simulate: up to cases_per_job cases of a patient in one process (`cow-pipeline simulate-batch`) ->
# sim/<scenario>/{waveforms.csv, summary.json, fields.npz, case.json} for each, then sim/batch_<k>.json.
# The manifest is the job's output and is written last, only when every case of the batch ran: a killed
# or failed batch leaves no output, and the next run redoes it. The log shows each cycle's change and one
# line per case.


rule simulate:
    input:
        os.path.join(RESULTS, "{patient}", "cases"),
    output:
        os.path.join(RESULTS, "{patient}", "sim", "batch_{batch}.json"),
    conda:
        "../envs/cow_pipeline.yaml"
    log:
        os.path.join(RESULTS, "{patient}", "logs", "simulate_{batch}.log"),
    benchmark:
        os.path.join(RESULTS, "{patient}", "benchmarks", "simulate_{batch}.tsv")
    threads: 1
    resources:
        mem_mb=2000,
        runtime=lambda wc: 10 + 5 * len(batch_scenarios(wc.patient, wc.batch)),
    params:
        cow=COW,
        later=lambda wc: later_outputs(wc.patient, "simulate"),
        cases=lambda wc, input: " ".join(
            os.path.join(input[0], f"{sc}.json") for sc in batch_scenarios(wc.patient, wc.batch)
        ),
        out=lambda wc: os.path.join(RESULTS, wc.patient, "sim"),
        fields=FIELDS_ARG,
    shell:
        "rm -rf {params.later} && {params.cow} simulate-batch {params.cases} --out-root {params.out} {params.fields} "
        "--manifest {output} > {log} 2>&1"
