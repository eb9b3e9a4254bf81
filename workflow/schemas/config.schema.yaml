$schema: "https://json-schema.org/draft/2020-12/schema"
description: cow_pipeline workflow configuration (config/config.yaml, or the module config of a patient folder's own Snakefile)
type: object
additionalProperties: false
properties:
  patients_dir:
    type: string
    description: folder with one sub-folder per patient
  patient_dir:
    type: string
    description: >-
      one patient folder, run on its own (the folder's name is the patient id; patients_dir and patients are
      then not used). The Snakefile `cow-pipeline new-patient` writes into a patient folder sets it to "."
  results_dir:
    type: string
    description: where results/<patient>/... are written
  patients:
    type: array
    items: {type: string}
    description: patient ids to run (empty = all)
  scenarios:
    type: array
    items: {type: string}
    description: scenario names to run (empty = all of each patient)
  cases_per_job:
    type: integer
    minimum: 1
    default: 10
    description: cases simulated in one process (one `simulate` job); 1 = one job per case
  store_fields:
    type: boolean
    default: true
    description: keep the full fields in sim/<scenario>/fields.npz (false - the probe series only, which is all analysis and reports read)
  vtk_series_every:
    type: integer
    minimum: 0
    description: >-
      sim/<scenario>/network_series.pvd (the last cycle for ParaView) has a .vtp every this many stored times
      (solver store_dt_s); 0 - no time series. Unset - every stored time (`cow-pipeline simulate-batch
      --series-every`'s default)
required: [results_dir]
anyOf:
  - required: [patients_dir]
  - required: [patient_dir]
