patient: brava_bg0003
description: >-
  BraVa whole-brain arterial tree, subject BG0003 (healthy adult, 3 T TOF-MRA): the SWC centerline tree
  through the geometry stage (territory labels, the inflow trunks found among its ends), flows that follow
  each territory's demand (demand:): pressure sources at both ICAs and the basilar artery, Windkessel
  outlets sized so that each territory's ends draw its share of the cerebral blood flow (Murray's law
  within a territory; the circle's own side branches as much as a territory branch of their size).
references:
  - "Wright et al. 2013, NeuroImage 82:170 (BraVa: the arterial tree)"
  - "Zarrinkoob et al. 2015, J Cereb Blood Flow Metab 35:648 (717 ml/min; per side MCA 21 %, ACA 12 %, PCA 8 %)"
  - "Boileau et al. 2015, Int J Numer Meth Biomed Eng 31:e02732 (carotid pressure waveform, benchmark 2)"
  - "Kang 2023 (UCLA), Table 5.1 (Windkessel R1 / (R1 + R2) = 0.49, time constant R2 C = 0.97 s)"
geometry: BG0003_ColorCoded.CNG.swc
blood: {density_g_cm3: 1.06, viscosity_g_cm_s: 0.0488}
wall: {law: olufsen, stiffness: olufsen_fit}
friction: {profile: boundary_layer}
# flows that follow demand (boundaries/demand.py; docs/physiology.md)
demand: {}
solver: {dz_cm: 0.1}
scenarios:
  - {name: baseline, description: "the reconstructed tree as it is"}
