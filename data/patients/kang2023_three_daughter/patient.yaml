patient: kang2023_three_daughter
description: >-
  Kang 2023 (UCLA dissertation) three-daughter bifurcation model: the ICA feeding
  MCA, ACA and PComm (thesis 5.3, 6.3), three-element Windkessel outlets (Table 5.1).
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
  - {vessel: PComm, kind: windkessel3, R1_dyn_s_cm5: 34000, R2_dyn_s_cm5: 31500, C_cm5_dyn: 5.84e-4, p_out_mmHg: 0}
solver: {dz_cm: 0.1, dt_s: 1.6e-5, junction_pressure: static, probe_sampling: step}
scenarios:
  - {name: mca_stenosis_00, description: "control: no stenosis"}
  - {name: mca_stenosis_25, description: "MCA area reduction 25 % at its origin, length 25 % of the MCA", stenoses: [{vessel: MCA, at: inlet, area_reduction: 0.25, length_fraction: 0.25}]}
  - {name: mca_stenosis_50, description: "MCA area reduction 50 % at its origin, length 25 % of the MCA", stenoses: [{vessel: MCA, at: inlet, area_reduction: 0.50, length_fraction: 0.25}]}
  - {name: mca_stenosis_75, description: "MCA area reduction 75 % at its origin, length 25 % of the MCA", stenoses: [{vessel: MCA, at: inlet, area_reduction: 0.75, length_fraction: 0.25}]}
  - {name: mca_stenosis_90, description: "MCA area reduction 90 % at its origin, length 25 % of the MCA", stenoses: [{vessel: MCA, at: inlet, area_reduction: 0.90, length_fraction: 0.25}]}
  # structured-tree variant (thesis 3.3): Olufsen trees at all three outlets, each with its Windkessel's
  # zero-frequency resistance R1 + R2 (Table 5.1), so means match and only the waves differ
  - name: trees_mca_stenosis_00
    description: "control with structured-tree outlets (Z(0) = Table 5.1's R1 + R2)"
    outlets: &trees
      - {vessel: MCA, kind: structured_tree, R_dyn_s_cm5: 23900}
      - {vessel: ACA, kind: structured_tree, R_dyn_s_cm5: 32750}
      - {vessel: PComm, kind: structured_tree, R_dyn_s_cm5: 65500}
  - name: trees_mca_stenosis_90
    description: "MCA area reduction 90 % with structured-tree outlets"
    stenoses: [{vessel: MCA, at: inlet, area_reduction: 0.90, length_fraction: 0.25}]
    outlets: *trees
# Thesis 6.6: the Windkessel compliances +-20 % with the stenosis sweep (10 scenarios: csens_MCA-ar<a>_Cx<f>)
sweeps:
  - name: csens
    base: mca_stenosis_00
    description: "thesis 6.6: every outlet compliance scaled, with the MCA stenosis sweep"
    axes:
      - {stenosis: {vessel: MCA, at: inlet, length_fraction: 0.25}, parameter: area_reduction,
         values: [0.0, 0.25, 0.5, 0.75, 0.9], label: MCA-ar}
      - {outlet: all, parameter: C_cm5_dyn, factors: [0.8, 1.2], label: C}
