"""Wave intensity analysis (Parker and Jones 1990; Parker 2009; thesis 5.4).

For successive samples of pressure P and velocity U at one site, with dP, dU their changes over one
sampling interval dt and c the local wave speed:

    dI   = dP dU                                   net wave intensity          (thesis 5.4)
    dP+- = (dP +- rho c dU) / 2,  dU+- = (dU +- dP / (rho c)) / 2               (water-hammer split)
    dI+  = +(dP + rho c dU)^2 / (4 rho c) >= 0,   dI- = -(dP - rho c dU)^2 / (4 rho c) <= 0
    dI   = dI+ + dI-                               (exact, for any c)

A forward interval is a compression wave (FCW) where dP+ > 0 and an expansion wave (FEW) where
dP+ < 0; a backward interval is BCW where dP- > 0 and BEW where dP- < 0.

dI depends on the sampling interval (dI ~ dt^2 for smooth signals), so the sampling-independent
form dI/dt^2 = (dP/dt)(dU/dt) is reported beside it, and the energy of a wave over a cycle is the
integral of dI/dt^2 over its intervals, sum(dI/dt^2) dt.

The wave speed is the model's own, c(A) from the tube law (physics/wall.py) at each interval's mean
area; the sum-of-squares estimate c_ss = sqrt(sum dP^2 / sum dU^2) / rho (Davies et al. 2006), which
holds where there are no reflections, is reported next to it as a cross-check.

Units: CGS in (dyn/cm^2, cm/s, g/cm^3); `dI` and friends are returned in W/m^2 (1 dyn/cm^2 x 1 cm/s
= 1e-3 W/m^2), dI/dt^2 in W/m^2/s^2, energies in J/m^2/s^2, wave speeds in cm/s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..network import Vessel
from ..physics import wall as wall_law
from ..units import DYN_CM2_CM_S_W_M2

WAVES = ("FCW", "FEW", "BCW", "BEW")
WAVE_NAMES = {"FCW": "forward compression", "FEW": "forward expansion",
              "BCW": "backward compression", "BEW": "backward expansion"}


@dataclass(frozen=True)
class WaveIntensity:
    """Separated wave intensity at one site, one value per sampling interval (n - 1 for n samples)."""

    t_s: np.ndarray  # interval midpoints [s]
    dt_s: float  # sampling interval [s]
    c_cm_s: np.ndarray  # wave speed used for the split, per interval
    dP_fw: np.ndarray  # dP+ [dyn/cm^2]
    dP_bw: np.ndarray  # dP- [dyn/cm^2]
    dI: np.ndarray  # net wave intensity [W/m^2] per sampling interval
    dI_fw: np.ndarray  # dI+ >= 0 [W/m^2]
    dI_bw: np.ndarray  # dI- <= 0 [W/m^2]
    c_ss_cm_s: float  # sum-of-squares wave speed estimate

    @property
    def per_dt2(self) -> float:
        """Factor from dI per sampling interval [W/m^2] to dI/dt^2 [W/m^2/s^2]."""
        return 1.0 / self.dt_s**2

    def wave_mask(self, wave: str) -> np.ndarray:
        """Intervals that belong to `wave` (one of WAVES)."""
        if wave == "FCW":
            return self.dP_fw > 0
        if wave == "FEW":
            return self.dP_fw < 0
        if wave == "BCW":
            return self.dP_bw > 0
        if wave == "BEW":
            return self.dP_bw < 0
        raise ValueError(f"unknown wave {wave!r}; accepted: {', '.join(WAVES)}")

    def wave_series(self, wave: str) -> np.ndarray:
        """dI+ (forward waves) or dI- (backward waves) where the interval is of this wave, else 0 [W/m^2]."""
        d = self.dI_fw if wave[0] == "F" else self.dI_bw
        return np.where(self.wave_mask(wave), d, 0.0)


def separate(p_dyn_cm2, u_cm_s, c_cm_s, rho_g_cm3: float, dt_s: float) -> WaveIntensity:
    """Net and separated wave intensity of samples p, u taken every dt; `c_cm_s` is the wave speed,
    a scalar or one value per interval (len(p) - 1)."""
    p = np.asarray(p_dyn_cm2, dtype=float)
    u = np.asarray(u_cm_s, dtype=float)
    dP = np.diff(p)
    dU = np.diff(u)
    c = np.broadcast_to(np.asarray(c_cm_s, dtype=float), dP.shape)
    rc = rho_g_cm3 * c
    dP_fw = 0.5 * (dP + rc * dU)
    dP_bw = 0.5 * (dP - rc * dU)
    k = DYN_CM2_CM_S_W_M2
    dI_fw = k * (dP + rc * dU) ** 2 / (4.0 * rc)
    dI_bw = -k * (dP - rc * dU) ** 2 / (4.0 * rc)
    sdu = float(np.sum(dU**2))
    c_ss = float(np.sqrt(np.sum(dP**2) / sdu) / rho_g_cm3) if sdu > 0 else float("nan")
    t_mid = dt_s * (np.arange(dP.size) + 0.5)
    return WaveIntensity(t_s=t_mid, dt_s=float(dt_s), c_cm_s=np.array(c), dP_fw=dP_fw, dP_bw=dP_bw,
                         dI=k * dP * dU, dI_fw=dI_fw, dI_bw=dI_bw, c_ss_cm_s=c_ss)


def tube_law_wave_speed(vessel: Vessel, x_cm: float, a_cm2, rho_g_cm3: float) -> np.ndarray:
    """c(A) of `vessel`'s own tube law at position x for each area in `a_cm2` [cm/s]."""
    a = np.ascontiguousarray(a_cm2, dtype=float)
    r0 = float(vessel.r0_cm(x_cm))
    n = a.shape[0]
    return wall_law.wave_speed_array(a, np.full(n, np.pi * r0 * r0), np.full(n, float(vessel.wall.f_dyn_cm2(r0))),
                                     np.full(n, wall_law.LAW_SIGN[vessel.wall.law], dtype=np.int64),
                                     float(rho_g_cm3))


def site_wave_intensity(vessel: Vessel, x_cm: float, p_dyn_cm2, q_ml_s, a_cm2, rho_g_cm3: float,
                        dt_s: float) -> WaveIntensity:
    """Separated wave intensity at a probe from its p, q, A series, with the model's c(A) at each
    interval's mean area."""
    p = np.asarray(p_dyn_cm2, dtype=float)
    q = np.asarray(q_ml_s, dtype=float)
    a = np.asarray(a_cm2, dtype=float)
    c = tube_law_wave_speed(vessel, x_cm, 0.5 * (a[1:] + a[:-1]), rho_g_cm3)
    return separate(p, q / a, c, rho_g_cm3, dt_s)


def wave_summary(wi: WaveIntensity) -> dict:
    """Per wave: peak dI [W/m^2] and dI/dt^2 [W/m^2/s^2] (signed: backward waves negative), time of the
    peak [s], and energy over the cycle, the integral of dI/dt^2 over the wave's intervals [J/m^2/s^2]."""
    out = {}
    for w in WAVES:
        s = wi.wave_series(w)
        if not np.any(s):
            out[w] = {"peak_W_m2": 0.0, "peak_W_m2_s2": 0.0, "t_peak_s": float("nan"), "energy_J_m2_s2": 0.0}
            continue
        k = int(np.argmax(np.abs(s)))
        out[w] = {"peak_W_m2": float(s[k]), "peak_W_m2_s2": float(s[k] * wi.per_dt2),
                  "t_peak_s": float(wi.t_s[k]), "energy_J_m2_s2": float(np.sum(s) * wi.per_dt2 * wi.dt_s)}
    return out
