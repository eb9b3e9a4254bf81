patient: topcow_ct_roi_003_calibrated
description: >-
  TopCoW challenge CTA case 003 (region of interest), as topcow_ct_roi_003 (flows that follow each
  territory's demand), with its outlets calibrated to measured flows: the mean flows of Enzmann et al.
  1994's healthy volunteers (cine phase-contrast MRI, n = 10: per cardiac cycle MCA 1.8 ml, PCA 0.8 ml,
  distal ACA 0.6 ml; at this model's 1.1 s period 1.64, 0.73 and 0.55 ml/s) stand for a patient's own PC-MRI
  measurements, which take precedence over the population's territory shares. The R-MCA stenosis sweep
  runs on the calibrated control.
references:
  - "Yang et al. 2023, TopCoW benchmark, arXiv:2312.17670 (label map)"
  - "Zarrinkoob et al. 2015, J Cereb Blood Flow Metab 35:648 (717 ml/min; per side MCA 21 %, ACA 12 %, PCA 8 %)"
  - "Enzmann et al. 1994, AJNR 15:123 (flow per cycle: MCA 1.8, PCA 0.8, distal ACA 0.6 ml)"
  - "Boileau et al. 2015, Int J Numer Meth Biomed Eng 31:e02732 (carotid pressure waveform, benchmark 2)"
  - "Kang 2023 (UCLA), Table 5.1 (Windkessel R1 / (R1 + R2) = 0.49, time constant R2 C = 0.97 s)"
geometry: topcow_ct_roi_003.nii.gz
geometry_options: {inlets: [R-ICA, L-ICA, BA]}
blood: {density_g_cm3: 1.06, viscosity_g_cm_s: 0.0488}
wall: {law: olufsen, stiffness: olufsen_fit}
friction: {profile: boundary_layer}
# flows that follow demand (boundaries/demand.py; docs/physiology.md); the calibration below moves the outlets
demand: {}
solver: {dz_cm: 0.1}
# the measured flows (Enzmann et al. 1994's means per 1.1 s cycle) at the distal vessel of each territory,
# +- 0.02 ml/s; one resistance factor per territory: six targets, six factors
calibrate:
  scenario: baseline
  targets:
    - {quantity: q_mean_ml_s, vessel: R-MCA, value: 1.64, tolerance: 0.02}
    - {quantity: q_mean_ml_s, vessel: L-MCA, value: 1.64, tolerance: 0.02}
    - {quantity: q_mean_ml_s, vessel: R-A2, value: 0.55, tolerance: 0.02}
    - {quantity: q_mean_ml_s, vessel: L-A2, value: 0.55, tolerance: 0.02}
    - {quantity: q_mean_ml_s, vessel: R-P2, value: 0.73, tolerance: 0.02}
    - {quantity: q_mean_ml_s, vessel: L-P2, value: 0.73, tolerance: 0.02}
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
