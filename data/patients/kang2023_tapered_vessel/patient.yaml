patient: kang2023_tapered_vessel
description: >-
  Kang 2023 (UCLA dissertation) section 3.4: a 100 cm vessel tapering from r = 0.4 to 0.25 cm, fed with
  a cardiac output of 3.228 L/min, ending in the three-element Windkessel of 3.4 or in Olufsen's
  structured tree; the compliance and R1 sensitivity of 3.5.
references:
  - "Kang 2023, Patient-Specific Hemodynamic Modeling of Cerebral Blood Flow: 1-D Mathematical Model (UCLA), sections 3.3-3.5, figures 3.4-3.8"
  - "Olufsen et al. 2000, Ann Biomed Eng 28:1281 (structured tree: alpha 0.91, beta 0.58, lrr 50; wall stiffness fit)"
vessel_table: vessels.csv
blood: {density_g_cm3: 1.06, viscosity_g_cm_s: 0.0488}
wall: {law: olufsen, stiffness: olufsen_fit}
friction: {profile: boundary_layer}
inlets:
  - {vessel: aorta, waveform_csv: inflow.csv, period_s: 1.1, mean_ml_s: 53.8}
outlets:
  - {vessel: aorta, kind: windkessel3, R1_dyn_s_cm5: 4860, R2_dyn_s_cm5: 540, C_cm5_dyn: 5.3384e-6, p_out_mmHg: 0}
solver: {dz_cm: 0.1, probe_spacing_cm: 10.0}
scenarios:
  - {name: windkessel, description: "three-element Windkessel of 3.4 (R1 4860, R2 540, C 5.3384e-6)"}
  - name: structured_tree
    description: "Olufsen's structured tree at the outlet (root r = 0.25 cm, alpha 0.91, beta 0.58, lrr 50, r_min 0.01 cm)"
    outlets: [{vessel: aorta, kind: structured_tree, tree: {lrr: 50.0, r_min_cm: 0.01}}]
  - name: structured_tree_matched
    description: "a structured tree with the Windkessel's zero-frequency resistance, 5400 dyn s/cm^5 (lrr and r_min chosen to meet it)"
    outlets: [{vessel: aorta, kind: structured_tree, R_dyn_s_cm5: 5400}]
  - {name: windkessel_C_x10, description: "3.5: compliance ten times larger (5.3384e-5)",
     outlets: [{vessel: aorta, kind: windkessel3, R1_dyn_s_cm5: 4860, R2_dyn_s_cm5: 540, C_cm5_dyn: 5.3384e-5}]}
  - {name: windkessel_C_div10, description: "3.5: compliance ten times smaller (5.3384e-7)",
     outlets: [{vessel: aorta, kind: windkessel3, R1_dyn_s_cm5: 4860, R2_dyn_s_cm5: 540, C_cm5_dyn: 5.3384e-7}]}
  - {name: windkessel_R1_plus20, description: "3.5: R1 raised by 20 % (5832)",
     outlets: [{vessel: aorta, kind: windkessel3, R1_dyn_s_cm5: 5832, R2_dyn_s_cm5: 540, C_cm5_dyn: 5.3384e-6}]}
  - {name: windkessel_R1_minus20, description: "3.5: R1 lowered by 20 % (3888)",
     outlets: [{vessel: aorta, kind: windkessel3, R1_dyn_s_cm5: 3888, R2_dyn_s_cm5: 540, C_cm5_dyn: 5.3384e-6}]}
