# cow_pipeline workflow: `snakemake --cores 2` runs every patient in config/config.yaml's patients_dir.
# Stages are rules in workflow/rules/*.smk; each rule is a thin call to the `cow-pipeline` CLI.
from snakemake.utils import min_version, validate

min_version("9.0")


configfile: "config/config.yaml"


validate(config, "workflow/schemas/config.schema.yaml")


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/geometry.smk"
include: "workflow/rules/cases.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/analyse.smk"
include: "workflow/rules/report.smk"


rule all:
    input:
        geometry_targets(),
        all_targets(),
    default_target: True
