patient: kang2023_two_daughter
description: >-
  Kang 2023 (UCLA dissertation) two-daughter bifurcation model: the ICA feeding
  MCA and ACA (thesis 5.2, 6.2), three-element Windkessel outlets (Table 5.1).
references:
  - "Kang 2023, Patient-Specific Hemodynamic Modeling of Cerebral Blood Flow: 1-D Mathematical Model (UCLA), Tables 4.1, 5.1; sections 5.2-5.5, 6.2-6.4"
  - "Tanaka et al. 2006, AJNR 27:1770 (mean ICA flow 39.8 % of 781 ml/min)"
  - "Olufsen et al. 2000, Ann Biomed Eng 28:1281 (wall stiffness fit, nu = 0.046 cm^2/s)"
vessel_table: vessels.csv
blood: {density_g_cm3: 1.06, viscosity_g_cm_s: 0.0488}
wall: {law: olufsen, stiffness: olufsen_fit}
friction: {profile: boundary_layer}
inlets:
  - {vessel: ICA, waveform_csv: inflow_ica.csv, period_s: 1.1}
outlets:
  - {vessel: MCA, kind: windkessel3, R1_dyn_s_cm5: 11600, R2_dyn_s_cm5: 12300, C_cm5_dyn: 7.87e-5, p_out_mmHg: 0}
  - {vessel: ACA, kind: windkessel3, R1_dyn_s_cm5: 17000, R2_dyn_s_cm5: 15750, C_cm5_dyn: 2.92e-4, p_out_mmHg: 0}
solver: {dz_cm: 0.1, dt_s: 1.6e-5, junction_pressure: static, probe_sampling: step}
scenarios:
  - {name: mca_stenosis_00, description: "control: no stenosis"}
  - {name: mca_stenosis_25, description: "MCA area reduction 25 % at its origin, length 25 % of the MCA", stenoses: [{vessel: MCA, at: inlet, area_reduction: 0.25, length_fraction: 0.25}]}
  - {name: mca_stenosis_50, description: "MCA area reduction 50 % at its origin, length 25 % of the MCA", stenoses: [{vessel: MCA, at: inlet, area_reduction: 0.50, length_fraction: 0.25}]}
  - {name: mca_stenosis_75, description: "MCA area reduction 75 % at its origin, length 25 % of the MCA", stenoses: [{vessel: MCA, at: inlet, area_reduction: 0.75, length_fraction: 0.25}]}
  - {name: mca_stenosis_90, description: "MCA area reduction 90 % at its origin, length 25 % of the MCA", stenoses: [{vessel: MCA, at: inlet, area_reduction: 0.90, length_fraction: 0.25}]}
