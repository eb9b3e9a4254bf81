patient: topcow_ct_roi_003_calibrated
description: >-
  TopCoW challenge CTA case 003 (region of interest), as topcow_ct_roi_003, with its automatic Windkessel
  outlets calibrated: each territory's outlet resistance is moved until the territories' shares of the
  inflow are Zarrinkoob et al. 2015's per-side shares (MCA 21 %, ACA 12 %, PCA 8 % of the total cerebral
  flow), taken over the six territories the ROI has (their 82 % is the ROI's whole inflow: MCA 25.6 %,
  ACA 14.6 %, PCA 9.8 %), and the R-MCA's mean pressure is 85 mmHg. The R-MCA stenosis runs on the
  calibrated control.
references:
  - "Yang et al. 2023, TopCoW benchmark, arXiv:2312.17670 (label map)"
  - "Tanaka et al. 2006, AJNR 27:1770 (ICA 39.8 %, 38.9 %, basilar 21.3 % of 781 ml/min)"
  - "Zarrinkoob et al. 2015, J Cereb Blood Flow Metab 35:648 (per side MCA 21 %, ACA 12 %, PCA 8 %)"
  - "Alastruey et al. 2007, J Biomech 40:1794 (R1 = rho c0 / A0 at each outlet)"
  - "Kang 2023 (UCLA), Table 5.1 (MCA Windkessel time constant R2 C = 0.97 s)"
geometry: topcow_ct_roi_003.nii.gz
geometry_options: {inlets: [R-ICA, L-ICA, BA]}
blood: {density_g_cm3: 1.06, viscosity_g_cm_s: 0.0488}
wall: {law: olufsen, stiffness: olufsen_fit}
friction: {profile: boundary_layer}
inlets:
  - {vessel: R-ICA, waveform_csv: inflow_ica.csv, period_s: 1.1, mean_ml_s: 5.18}
  - {vessel: L-ICA, waveform_csv: inflow_ica.csv, period_s: 1.1, mean_ml_s: 5.06}
  - {vessel: BA, waveform_csv: inflow_ica.csv, period_s: 1.1, mean_ml_s: 2.77}
outlets_auto: {kind: windkessel3, mean_pressure_mmHg: 85, p_out_mmHg: 10, flow_split_exponent: 3, time_constant_s: 1.0}
solver: {dz_cm: 0.1}
# Zarrinkoob's shares over the six territories (0.21 / 0.82, 0.12 / 0.82, 0.08 / 0.82): five independent
# (they add up to 1), with the R-MCA's mean pressure six targets for six resistance factors
calibrate:
  scenario: baseline
  targets:
    - {quantity: flow_share, territory: R-MCA, value: 0.2561, tolerance: 0.005}
    - {quantity: flow_share, territory: L-MCA, value: 0.2561, tolerance: 0.005}
    - {quantity: flow_share, territory: R-ACA, value: 0.1463, tolerance: 0.005}
    - {quantity: flow_share, territory: L-ACA, value: 0.1463, tolerance: 0.005}
    - {quantity: flow_share, territory: R-PCA, value: 0.0976, tolerance: 0.005}
    - {quantity: flow_share, territory: L-PCA, value: 0.0976, tolerance: 0.005}
    - {quantity: p_mean_mmHg, vessel: R-MCA, value: 85.0, tolerance: 1.0}
  parameters:
    - {kind: resistance, territory: R-MCA}
    - {kind: resistance, territory: L-MCA}
    - {kind: resistance, territory: R-ACA}
    - {kind: resistance, territory: L-ACA}
    - {kind: resistance, territory: R-PCA}
    - {kind: resistance, territory: L-PCA}
  max_simulations: 4
scenarios:
  - {name: baseline, description: "calibrated control: the segmented anatomy as it is"}
sweeps:
  - name: r_mca
    base: baseline
    description: "R-MCA stenosis at its origin, length 25 %, on the calibrated control"
    axes:
      - {stenosis: {vessel: R-MCA, at: inlet, length_fraction: 0.25}, parameter: area_reduction,
         values: [0.5, 0.75], label: ar}
