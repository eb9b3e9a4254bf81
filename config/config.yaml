# Where patients are and what to run. Every key is checked by workflow/schemas/config.schema.yaml.
patients_dir: data/patients   # one folder per patient, each with a patient.yaml
results_dir: results
patients: []                  # empty: every folder in patients_dir (one without patient.yaml fails its check)
scenarios: []                 # empty: every scenario of each patient
cases_per_job: 10             # cases simulated in one process (one simulate job each); 1 = one job per case
store_fields: true            # false: fields.npz keeps the probe series only (what analysis and reports read)
# vtk_series_every: 10        # network_series.pvd: a .vtp every 10 stored times (default every one; 0: none)
