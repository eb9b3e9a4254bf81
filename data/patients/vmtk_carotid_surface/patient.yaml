patient: vmtk_carotid_surface
description: >-
  A real carotid-bifurcation lumen surface (VMTK test data, open ends, mm): the geometry stage extracts
  the centerlines and radii (common carotid -> two branches); inflow is the Boileau 2015 common-carotid
  waveform; Windkessel outlets assigned automatically.
references:
  - "VMTK project test data, vmtk/vmtk-test-data, aorta-surface-open-ends.stl (a carotid bifurcation)"
  - "Boileau et al. 2015, Int J Numer Meth Biomed Eng 31:e02732, benchmark 2 (common carotid inflow, mean 6.5 ml/s)"
  - "Alastruey et al. 2007, J Biomech 40:1794 (R1 = rho c0 / A0 at each outlet)"
geometry: carotid_surface.stl
geometry_options: {names: {V1: CCA, V2: ICA, V3: ECA}}
blood: {density_g_cm3: 1.06, viscosity_g_cm_s: 0.04}
wall: {law: olufsen, stiffness: olufsen_fit}
friction: {profile: boundary_layer}
inlets:
  - {vessel: CCA, waveform_csv: inflow_cca.csv, period_s: 1.1}
outlets_auto: {kind: windkessel3, mean_pressure_mmHg: 90, p_out_mmHg: 10, flow_split_exponent: 3, time_constant_s: 1.0}
solver: {dz_cm: 0.1, probe_sampling: step}
scenarios:
  - {name: baseline, description: "the surface as it is"}
  - {name: ica_stenosis_70, description: "ICA area reduction 70 % at its origin (the bulb), length 25 %",
     stenoses: [{vessel: ICA, at: inlet, area_reduction: 0.70, length_fraction: 0.25}]}
