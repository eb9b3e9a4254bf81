"""The one home of unit conversions and physical scales.

Everything inside the package is CGS: cm, g, s, dyn/cm^2, ml/s (= cm^3/s). Conversions to and from
mm, mmHg and SI happen only at the edges (io/, reports) through the constants here.
"""

MMHG_DYN_CM2 = 1333.22  # 1 mmHg in dyn/cm^2 (physics.md)
KPA_DYN_CM2 = 1.0e4  # 1 kPa in dyn/cm^2
PA_DYN_CM2 = 10.0  # 1 Pa in dyn/cm^2
MM_CM = 0.1  # 1 mm in cm
M_CM = 100.0  # 1 m in cm
M3_ML = 1.0e6  # 1 m^3 in ml (cm^3)
KG_M3_G_CM3 = 1.0e-3  # 1 kg/m^3 in g/cm^3
PA_S_G_CM_S = 10.0  # 1 Pa s in g/(cm s) (poise)
# Resistance: 1 Pa s m^-3 = 10 dyn/cm^2 * s / 1e6 cm^3 = 1e-5 dyn s cm^-5
PA_S_M3_DYN_S_CM5 = 1.0e-5
# Compliance: 1 m^3/Pa = 1e6 cm^3 / 10 dyn cm^-2 = 1e5 cm^5/dyn
M3_PA_CM5_DYN = 1.0e5
# Wave intensity: 1 dyn/cm^2 * cm/s per s = 1 erg/(cm^2 s^2)...; W/m^2 per (dyn cm^-2 cm s^-1) = 1e-3
DYN_CM2_CM_S_W_M2 = 1.0e-3
