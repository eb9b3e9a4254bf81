patient: brava_bg0003
description: >-
  BraVa whole-brain arterial tree, subject BG0003 (healthy adult, 3 T TOF-MRA): the SWC centerline tree
  through the geometry stage (territory labels, the inflow trunks found among its ends), inflow shared
  between both ICAs and the basilar artery by Zarrinkoob et al. 2015, Windkessel outlets at every end
  with the network's own resistance taken out, so that the inlets' mean pressure is 85 mmHg.
references:
  - "Wright et al. 2013, NeuroImage 82:170 (BraVa: the arterial tree)"
  - "Zarrinkoob et al. 2015, J Cereb Blood Flow Metab 35:648 (717 ml/min; ICAs 72 %, vertebro-basilar 28 %)"
  - "Alastruey et al. 2007, J Biomech 40:1794 (R1 = rho c0 / A0 at each outlet)"
  - "Kang 2023 (UCLA), Table 5.1 (MCA Windkessel time constant R2 C = 0.97 s)"
geometry: BG0003_ColorCoded.CNG.swc
blood: {density_g_cm3: 1.06, viscosity_g_cm_s: 0.0488}
wall: {law: olufsen, stiffness: olufsen_fit}
friction: {profile: boundary_layer}
inlets_auto: {waveform_csv: inflow_ica.csv, period_s: 1.1}
outlets_auto: {kind: windkessel3, mean_pressure_mmHg: 85, p_out_mmHg: 10, pressure_at: inlets,
               flow_split_exponent: 3, time_constant_s: 1.0}
solver: {dz_cm: 0.1}
scenarios:
  - {name: baseline, description: "the reconstructed tree as it is"}
