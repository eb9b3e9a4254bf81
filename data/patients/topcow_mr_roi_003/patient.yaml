patient: topcow_mr_roi_003
description: >-
  TopCoW challenge MRA case 003 (region of interest; the same patient as topcow_ct_roi_003): the network
  comes from the label map through the geometry stage, three separate systems (the circle, and two
  proximal ICA pieces the segmentation cuts off); inflow at both ICAs and the basilar artery;
  Windkessel outlets assigned automatically.
references:
  - "Yang et al. 2023, TopCoW benchmark, arXiv:2312.17670 (label map)"
  - "Tanaka et al. 2006, AJNR 27:1770 (ICA 39.8 %, 38.9 %, basilar 21.3 % of 781 ml/min)"
  - "Alastruey et al. 2007, J Biomech 40:1794 (R1 = rho c0 / A0 at each outlet)"
  - "Kang 2023 (UCLA), Table 5.1 (MCA Windkessel time constant R2 C = 0.97 s)"
geometry: topcow_mr_roi_003.nii.gz
geometry_options: {inlets: [R-ICA, L-ICA, BA], implausible_radius: median}
blood: {density_g_cm3: 1.06, viscosity_g_cm_s: 0.0488}
wall: {law: olufsen, stiffness: olufsen_fit}
friction: {profile: boundary_layer}
# inlets by anatomical label: each resolves to every piece of that label where blood enters (the MRA's
# proximal ICA pieces are separate systems and carry their ICA's flow too; docs/formats.md)
inlets:
  - {vessel: R-ICA, waveform_csv: inflow_ica.csv, period_s: 1.1, mean_ml_s: 5.18}
  - {vessel: L-ICA, waveform_csv: inflow_ica.csv, period_s: 1.1, mean_ml_s: 5.06}
  - {vessel: BA, waveform_csv: inflow_ica.csv, period_s: 1.1, mean_ml_s: 2.77}
outlets_auto: {kind: windkessel3, mean_pressure_mmHg: 85, p_out_mmHg: 10, flow_split_exponent: 3, time_constant_s: 1.0}
solver: {dz_cm: 0.1}
scenarios:
  - {name: baseline, description: "the segmented anatomy as it is"}
  - {name: r_mca_stenosis_75, description: "R-MCA area reduction 75 % at its origin, length 25 %",
     stenoses: [{vessel: R-MCA, at: inlet, area_reduction: 0.75, length_fraction: 0.25}]}
