"""Wall laws: pressure-area relations of the 1-D model and the wall stiffness f = (4/3) E h / r0.

Both common laws are one family, p = p0 + L f ((A/A0)^(L/2) - 1), with s = sqrt(A/A0):

* ``olufsen`` (L = -1): p - p0 = f (1 - sqrt(A0/A))          thesis (2.10), Olufsen 2000
* ``sqrt``    (L = +1): p - p0 = f (sqrt(A/A0) - 1)          Formaggia/Alastruey/openBF,
  the same as (beta/A0)(sqrt A - sqrt A0) with beta = (4/3) sqrt(pi) E h.

For both, c^2 = (A/rho) dp/dA = f s^L / (2 rho), so c0 = sqrt(f / (2 rho)) at A = A0 and the two laws
agree to first order. The Riemann invariants are W+- = u +- Phi(A), Phi = (4/L)(c - c0)
(olufsen: 4 (c0 - c), sqrt: 4 (c - c0)).

Stiffness models (E h / r0):
* ``olufsen_fit``: E h / r0 = k1 exp(k2 r0) + k3, k1 = 2e7 g/(s^2 cm), k2 = -22.53 1/cm, k3 = 8.65e5 g/(s^2 cm)
* ``constant_Eh``: E and h given
* ``openbf_thickness``: E given, h = r0 (0.2802 exp(-505.3 r0) + 0.1324 exp(-11.14 r0)) with r0 in m (openBF)
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

LAWS = ("olufsen", "sqrt")
STIFFNESS_MODELS = ("olufsen_fit", "constant_Eh", "openbf_thickness")
LAW_SIGN = {"olufsen": -1, "sqrt": +1}

# openBF's empirical wall thickness h(R0) (R0 in m): a exp(b R0) + c exp(d R0), times R0
_OPENBF_H = (0.2802, -505.3, 0.1324, -11.14)

# Ranges of a wall's and a vessel's declarations (network.py, the structured tree's in boundary.py), with reasons
EH_WHY = ("E h / r0 of arteries is 1e5-1e7 dyn/cm^2, Olufsen 2000's fit has k1 2e7 and k3 8.65e5; 1e9 is a "
          "hundred times the stiffest")
RADIUS_CM = (1.0e-3, 5.0)
RADIUS_WHY = ("from 10 um, an arteriole, where angiography resolves 0.1 mm, to 5 cm, the widest aortic aneurysms "
              "being 10 cm across")

#: Olufsen et al. 2000's fit of E h / r0 (thesis (2.12)): k1 [dyn/cm^2], k2 [1/cm], k3 [dyn/cm^2]; the
#: defaults of the network's wall (network.WALL_SPEC) and of the structured tree's vessels
OLUFSEN_K1_DYN_CM2, OLUFSEN_K2_PER_CM, OLUFSEN_K3_DYN_CM2 = 2.0e7, -22.53, 8.65e5


def olufsen_eh_over_r0(r0_cm, k1_dyn_cm2, k2_per_cm, k3_dyn_cm2):
    """E h / r0 = k1 exp(k2 r0) + k3 [dyn/cm^2] at undeformed radius r0 [cm] (Olufsen et al. 2000)."""
    return k1_dyn_cm2 * np.exp(k2_per_cm * np.asarray(r0_cm, dtype=float)) + k3_dyn_cm2


def compliance_per_length(A, c, rho):
    """C' = dA/dp = A / (rho c^2) [cm^2 / (dyn/cm^2)] at area A with wave speed c(A), for both laws
    (c^2 = (A / rho) dp/dA, module docstring); at A0, 2 A0 / f = 3 A0 r0 / (2 E h) (thesis (3.24))."""
    return A / (rho * c**2)


def characteristic_impedance(A0, f, rho):
    """Z0 = rho c0 / A0 [dyn s/cm^5], c0 = sqrt(f / (2 rho)): the impedance of a reflection-free end
    (Alastruey et al. 2007: a Windkessel's R1, an openBF absorbing outlet)."""
    return rho * float(wave_speed0(f, rho)) / A0


def stiffness_f(wall, r0_cm):
    """f = (4/3) E h / r0 in dyn/cm^2 at undeformed radius r0 [cm]."""
    r0 = np.asarray(r0_cm, dtype=float)
    if wall.stiffness == "olufsen_fit":
        return (4.0 / 3.0) * olufsen_eh_over_r0(r0, wall.k1_dyn_cm2, wall.k2_per_cm, wall.k3_dyn_cm2)
    if wall.stiffness == "constant_Eh":
        return (4.0 / 3.0) * wall.E_dyn_cm2 * wall.h_cm / r0
    a, b, c, d = _OPENBF_H
    rm = r0 / 100.0
    return (4.0 / 3.0) * wall.E_dyn_cm2 * (a * np.exp(b * rm) + c * np.exp(d * rm))


def stiffness_df_dr0(wall, r0_cm):
    """d f / d r0 in dyn/cm^3."""
    r0 = np.asarray(r0_cm, dtype=float)
    if wall.stiffness == "olufsen_fit":
        return (4.0 / 3.0) * wall.k1_dyn_cm2 * wall.k2_per_cm * np.exp(wall.k2_per_cm * r0)
    if wall.stiffness == "constant_Eh":
        return -(4.0 / 3.0) * wall.E_dyn_cm2 * wall.h_cm / r0**2
    a, b, c, d = _OPENBF_H
    rm = r0 / 100.0
    return (4.0 / 3.0) * wall.E_dyn_cm2 * (a * b * np.exp(b * rm) + c * d * np.exp(d * rm)) / 100.0


def wave_speed0(f_dyn_cm2, rho_g_cm3):
    """c0 = sqrt(f / (2 rho)) in cm/s, the wave speed at A = A0 for both laws."""
    return np.sqrt(np.asarray(f_dyn_cm2) / (2.0 * rho_g_cm3))


# ---- the compiled tube law ------------------------------------------------------------------------
# The solver's kernels (solver/kernels.py) call these; `inline="always"` puts their code into the caller
# at numba's IR level, so the kernel's own flags (fastmath, error_model) apply to it and its loops
# vectorise as if the formula were written there. They are also callable from Python on scalars.
# The kernels' forms take the stretch s = sqrt(A/A0) and what the grid computes once per point (1/A0,
# c0, the flux and taper coefficients), so that a step does no division by A0 and no square root of f.
# (numba's cache does not see a change to an inlined function of another module: after editing one,
# clear the solver's __pycache__ or use a new NUMBA_CACHE_DIR.)

_tube_law = njit(cache=True, inline="always")


@_tube_law
def stretch(A, invA0):
    """s = sqrt(A/A0), from 1/A0 [-]."""
    return math.sqrt(A * invA0)


@_tube_law
def stretch_power(s, law):
    """s^L for L = +-1 (`law`)."""
    return s if law > 0 else 1.0 / s


@_tube_law
def pressure_of_stretch(sl, f, law, p0):
    """p = p0 + L f (s^L - 1) [dyn/cm^2] with sl = s^L (module docstring; thesis (2.10) for L = -1)."""
    return p0 + law * f * (sl - 1.0)


@_tube_law
def wave_speed_of_stretch(sl, c0):
    """c = c0 s^(L/2) [cm/s] with sl = s^L, c0 = `wave_speed0` (c^2 = (A/rho) dp/dA = c0^2 s^L)."""
    return c0 * math.sqrt(sl)


@_tube_law
def wave_speed_sq_of_stretch(sl, c0):
    """c^2 = c0^2 s^L [cm^2/s^2] with sl = s^L (for dp/dA = rho c^2 / A with one square root fewer)."""
    return c0 * c0 * sl


@_tube_law
def pressure_slope(A, c2, rho):
    """dp/dA = rho c^2 / A [dyn/cm^4] at area A with c2 = c(A)^2: the inverse of the compliance A / (rho c^2)."""
    return rho * c2 / A


@_tube_law
def riemann_phi_of_speed(c, c0, law):
    """Phi = int_{A0}^{A} c/A dA = (4/L)(c - c0) = 4 L (c - c0) [cm/s] at wave speed c, the Riemann
    invariants being W+- = u +- Phi."""
    return 4.0 * law * (c - c0)


@_tube_law
def pressure_flux_coefficient(f, A0, law, rho):
    """bco of `pressure_flux_and_taper_source` [cm^4/s^2]: f A0 / (3 rho) (sqrt law), f A0 / rho (Olufsen's)."""
    return f * A0 / (3.0 * rho if law > 0 else rho)


@_tube_law
def pressure_flux_and_taper_source(s, bco, tap1, tap2, sqrt_law):
    """(B, T) at stretch s: the pressure part of the momentum flux of the conservative form (2.17),
    B = int_{A0}^{A} (A/rho) dp/dA dA [cm^4/s^2], and the momentum source the x-variation of A0 and f
    leaves in it, T = B_x - (A/rho) p_x [cm^3/s^2] (total x-derivatives, through A, A0 and f, i.e.
    T = (B_A0 - A/rho p_A0) A0' + (B_f - A/rho p_f) f'):

    sqrt law (`sqrt_law` true):  B = bco (s^3 - 1),  T = tap1 (s^3 - 1) + tap2 (-2 s^3 + 3 s^2 - 1)
    Olufsen's:                   B = bco (s - 1),    T = tap1 (s - 1) - tap2 (s - 1)^2

    with bco = `pressure_flux_coefficient` and (tap1, tap2) = `taper_coefficients`. T vanishes at s = 1:
    a tapered vessel at rest stays at rest. One function for both, as the kernel takes them from the same
    powers of s; selects, not branches, so that the kernels' loops vectorise."""
    s3 = s * s * s
    sm1 = s - 1.0
    B = bco * (s3 - 1.0 if sqrt_law else sm1)
    T = (tap1 * (s3 - 1.0) + tap2 * (-2.0 * s3 + 3.0 * s * s - 1.0)) if sqrt_law else (tap1 * sm1 - tap2 * sm1 * sm1)
    return B, T


@_tube_law
def pressure_taper_slope(sl, f, law, a0r, fr):
    """dp/dx at fixed A [dyn/cm^3] from the taper: L f' (s^L - 1) - f s^L A0' / (2 A0), with sl = s^L,
    a0r = A0'/A0 [1/cm] and fr = f'/f [1/cm]."""
    return f * (law * fr * (sl - 1.0) - 0.5 * sl * a0r)


@_tube_law
def phi_taper_slope(c, c0, law, a0r, fr):
    """dPhi/dx at fixed A [1/s] from the taper: with c = c0 s^(L/2), c0' = c0 f'/(2 f) and
    s' = -s A0'/(2 A0), dPhi/dx = 4 L (c (f'/(2 f) - L A0'/(4 A0)) - c0 f'/(2 f))."""
    return 4.0 * law * (c * (0.5 * fr - 0.25 * law * a0r) - c0 * 0.5 * fr)


# ---- the same in terms of A and A0 (compiled; callable from Python) --------------------------------

@njit(cache=True)
def pressure(A, A0, f, law, p0):
    """p(A) = p0 + L f (s^L - 1), s = sqrt(A/A0) [dyn/cm^2]."""
    return pressure_of_stretch(stretch_power(math.sqrt(A / A0), law), f, law, p0)


@njit(cache=True)
def area_from_pressure(p, A0, f, law, p0):
    """Inverse of `pressure`: A with p(A) = p [cm^2], from s^L = 1 + (p - p0) / (L f). Raises nothing;
    returns -1 where no area exists."""
    sl = 1.0 + (p - p0) / (law * f)
    if sl <= 0.0:
        return -1.0
    s = stretch_power(sl, law)
    return A0 * s * s


@njit(cache=True)
def wave_speed(A, A0, f, law, rho):
    """c = sqrt(A/rho dp/dA) = sqrt(f s^L / (2 rho)) [cm/s] (the CFL bound's and the Courant check's)."""
    return math.sqrt(f * stretch_power(math.sqrt(A / A0), law) / (2.0 * rho))


@njit(cache=True)
def riemann_phi(A, A0, f, law, rho):
    """Phi(A) = int_{A0}^{A} c/A dA = (4/L)(c - c0) [cm/s]."""
    return riemann_phi_of_speed(wave_speed(A, A0, f, law, rho), math.sqrt(f / (2.0 * rho)), law)


@njit(cache=True)
def area_from_phi(phi, A0, f, law, rho):
    """Inverse of `riemann_phi`: A = A0 (c/c0)^(4/L) with c = c0 + L phi / 4 [cm^2]; -1 where c <= 0."""
    c0 = math.sqrt(f / (2.0 * rho))
    c = c0 + law * phi / 4.0
    if c <= 0.0:
        return -1.0
    r = (c / c0) ** 2
    return A0 * stretch_power(r * r, law)


@njit(cache=True)
def pressure_flux(A, A0, f, law, rho):
    """B(A) = int_{A0}^{A} (A/rho) dp/dA dA [cm^4/s^2] (`pressure_flux_and_taper_source`):
    sqrt: f A0 (s^3 - 1) / (3 rho);  olufsen: f A0 (s - 1) / rho."""
    return pressure_flux_and_taper_source(math.sqrt(A / A0), pressure_flux_coefficient(f, A0, law, rho), 0.0, 0.0,
                                          law > 0)[0]


@njit(cache=True)
def taper_source(A, A0, tap1, tap2, law):
    """The taper source of `pressure_flux_and_taper_source` at area A [cm^3/s^2]."""
    return pressure_flux_and_taper_source(math.sqrt(A / A0), 0.0, tap1, tap2, law > 0)[1]


@njit(cache=True)
def pressure_flux_coefficients(f, A0, law, rho):
    """`pressure_flux_coefficient` over arrays of equal length (f, A0, law per point) [cm^4/s^2]."""
    out = np.empty(f.shape[0])
    for i in range(f.shape[0]):
        out[i] = pressure_flux_coefficient(f[i], A0[i], law[i], rho)
    return out


def taper_coefficients(law: int, f, df_dx, A0, dA0_dx, rho):
    """(tap1, tap2) arrays for `taper_source`."""
    if law > 0:
        return f * dA0_dx / (3.0 * rho), A0 * df_dx / (3.0 * rho)
    return f * dA0_dx / rho, A0 * df_dx / rho


def area_from_pressure_array(p, A0, f, law, p0, *, min_stretch=0.0):
    """`area_from_pressure` over numpy arrays; s^L = 1 + (p - p0) / (L f) is floored at `min_stretch`
    (a start or CFL estimate far outside the law's range then gets a finite area instead of none)."""
    sl = np.maximum(1.0 + (p - p0) / (law * f), min_stretch)
    s = np.where(law > 0, sl, 1.0 / sl)
    return A0 * s * s


def pressure_array(A, A0, f, law, p0):
    """`pressure` over numpy arrays (broadcasting; law +-1 per element) [dyn/cm^2]."""
    s = np.sqrt(A / A0)
    return p0 + law * f * (np.where(law > 0, s, 1.0 / s) - 1.0)


@njit(cache=True)
def wave_speed_array(A, A0, f, law, rho):
    """`wave_speed` over arrays of equal length (A, A0, f, law per sample) [cm/s]."""
    out = np.empty(A.shape[0])
    for i in range(A.shape[0]):
        out[i] = wave_speed(A[i], A0[i], f[i], law[i], rho)
    return out
