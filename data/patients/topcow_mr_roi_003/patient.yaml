patient: topcow_mr_roi_003
description: >-
  TopCoW challenge MRA case 003 (region of interest; the same patient as topcow_ct_roi_003): the network
  comes from the label map through the geometry stage, three separate systems (the circle, and two
  proximal ICA pieces the segmentation cuts off); flows that follow each territory's demand (demand:):
  a pressure source at both ICAs and the basilar artery, Windkessel outlets sized to their territory's
  share of the cerebral blood flow; the proximal ICA pieces reach no territory and carry no flow.
references:
  - "Yang et al. 2023, TopCoW benchmark, arXiv:2312.17670 (label map)"
  - "Zarrinkoob et al. 2015, J Cereb Blood Flow Metab 35:648 (717 ml/min; per side MCA 21 %, ACA 12 %, PCA 8 %)"
  - "Boileau et al. 2015, Int J Numer Meth Biomed Eng 31:e02732 (carotid pressure waveform, benchmark 2)"
  - "Kang 2023 (UCLA), Table 5.1 (Windkessel R1 / (R1 + R2) = 0.49, time constant R2 C = 0.97 s)"
geometry: topcow_mr_roi_003.nii.gz
geometry_options: {inlets: [R-ICA, L-ICA, BA], implausible_radius: median}
blood: {density_g_cm3: 1.06, viscosity_g_cm_s: 0.0488}
wall: {law: olufsen, stiffness: olufsen_fit}
friction: {profile: boundary_layer}
# flows that follow demand (boundaries/demand.py; docs/physiology.md): every territory draws its share of
# 717 ml/min, the inlets are pressure sources at 93 mmHg behind the resistance of the arteries upstream; the
# proximal ICA pieces end in no territory, so their ends are closed and they add no flow
demand: {}
solver: {dz_cm: 0.1}
scenarios:
  - {name: baseline, description: "the segmented anatomy as it is"}
  - {name: r_mca_stenosis_75, description: "R-MCA area reduction 75 % at its origin, length 25 %",
     stenoses: [{vessel: R-MCA, at: inlet, area_reduction: 0.75, length_fraction: 0.25}]}
