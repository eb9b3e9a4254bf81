patient: kang2023_three_daughter_calibrated
description: >-
  Kang 2023 three-daughter bifurcation (ICA feeding MCA, ACA and PComm) with its Windkessel outlets
  calibrated: the thesis's Table 5.1 outlets run the MCA at a mean of 44.6 mmHg; here each outlet's total
  resistance is moved until the MCA's mean pressure is a physiological 85 mmHg while the thesis's flow split
  (MCA 47.7 %, ACA 34.8 %, PComm 17.5 % of the ICA's flow) is kept. The stenosis sweep runs on the
  calibrated control.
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
# the MCA's mean pressure at 85 mmHg (80-90 is physiological), the thesis's flow split kept (its Table 5.1
# outlets give MCA 2.471, ACA 1.803, PComm 0.907 of the ICA's 5.181 ml/s): one resistance factor per outlet
calibrate:
  scenario: mca_stenosis_00
  targets:
    - {quantity: p_mean_mmHg, vessel: MCA, value: 85.0, tolerance: 1.0}
    - {quantity: flow_share, vessel: MCA, value: 0.477, tolerance: 0.005}
    - {quantity: flow_share, vessel: ACA, value: 0.348, tolerance: 0.005}
  parameters:
    - {kind: resistance, outlets: each}
  max_simulations: 4
scenarios:
  - {name: mca_stenosis_00, description: "calibrated control: no stenosis"}
sweeps:
  - name: mca
    base: mca_stenosis_00
    description: "the thesis's MCA stenosis sweep on the calibrated control"
    axes:
      - {stenosis: {vessel: MCA, at: inlet, length_fraction: 0.25}, parameter: area_reduction,
         values: [0.25, 0.5, 0.75, 0.9], label: ar}
