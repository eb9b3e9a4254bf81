# cow_pipeline workflow: `snakemake --cores 2` runs every patient in config/config.yaml's patients_dir.
# A patient folder's own Snakefile (`cow-pipeline new-patient`) loads this one as a module with config
# patient_dir: "." (the configfile below is then skipped; validate and include paths are relative to here).
# Stages are rules in workflow/rules/*.smk; each rule is a thin call to the `cow-pipeline` CLI.
from snakemake.utils import min_version, validate

min_version("9.0")


configfile: "config/config.yaml"


validate(config, "workflow/schemas/config.schema.yaml")


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/check.smk"
include: "workflow/rules/geometry.smk"
include: "workflow/rules/calibrate.smk"
include: "workflow/rules/cases.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/analyse.smk"
include: "workflow/rules/report.smk"


# the cohort summary is quick and reads every patient's results: on a cluster it runs where snakemake runs
localrules:
    all,
    cohort,
    geometry_all,


rule all:
    input:
        geometry_targets(),
        all_targets(),
    default_target: True


# At the end, one line per patient (cases simulated, failures, where the report is). When a job failed
# (with --keep-going the others have finished by now) the cohort rule could not run: the cohort report is
# built here from what exists, listing the failed patients with the reason from their status files. The
# handlers run in snakemake's own process (COW_HERE), not in a rule's environment.
STATUS = f"{COW_HERE} status {RESULTS} --patients {' '.join(cohort_patients())}"


onsuccess:
    if cohort_patients():
        shell(STATUS)


onerror:
    if cohort_patients():
        cohort_dir = str(COHORT.cohort_dir)
        cohort_log = str(COHORT.log)
        shell(
            f"mkdir -p {os.path.dirname(cohort_log)} && {COW_HERE} cohort {RESULTS} --out {cohort_dir} "
            f"--patients {' '.join(cohort_patients())} > {cohort_log} 2>&1 "
            f"&& echo 'cohort report (with the failed patients listed): {cohort_dir}/report.html' "
            f"|| echo 'the cohort report could not be built: see {cohort_log}'"
        )
        shell(STATUS)
