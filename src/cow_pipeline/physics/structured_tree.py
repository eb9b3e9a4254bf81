"""Olufsen's structured-tree outlet (Olufsen 1999, Olufsen et al. 2000; thesis 3.3, (3.6)-(3.29)).

The small arteries beyond an outlet are an asymmetric binary tree: a vessel of radius r has daughters
alpha r and beta r (3.6), length l = lrr r, and a vessel narrower than r_min is terminal (its far end
at the outflow pressure, Z_L = 0). In each vessel, for a harmonic omega (e^{i omega t}):

    C = dA/dp = 3 A r / (2 E h)                       compliance per length (3.19a), E h / r of Olufsen's fit
    F = 2 J1(w i^{3/2}) / (w i^{3/2} J0(w i^{3/2})),  w = r sqrt(omega / nu)     (Womersley, (3.19b))
    g = sqrt(C A (1 - F) / rho),  c = sqrt(A (1 - F) / (rho C)),  kappa = omega l / c
    Z(0, omega) = (i sin(kappa) / g + Z_L cos(kappa)) / (cos(kappa) + i g Z_L sin(kappa))      (3.24)
    Z(0, 0)     = Z_L(0) + 8 mu l / (pi r^4)                                                  (3.25)
    1 / Z_L     = 1 / Z_d1 + 1 / Z_d2                                                           (3.26)

The Womersley factor F is evaluated exactly (scipy's complex Bessel functions) rather than with
Olufsen's large/small-w approximations. Subtrees depend only on their radius, so the recursion is
cached on the generation counts (a, b) of r = alpha^a beta^b r_root: a tree of thousands of vessels
costs a few hundred tube evaluations per frequency.

z(t), the impedance in time, is the inverse FFT of Z over the period (3.23); sum z dt over a period is
Z(0). For the solver the outlet pressure is p = p_out + (z * q)(t), the convolution over the outlet
flow's history (3.28)-(3.29). A direct sum costs O(steps per period) per step (69 000 at the thesis's
dt), so Z is fitted once by a passive sum of relaxation terms

    Z(omega) ~= R_inf + sum_m R_m / (1 + i omega tau_m),   tau_m log-spaced (1e-4 .. 30 s),

built from passive R-C and R-L elements (`fit_relaxation`), matching Z(0) exactly and Z at the period's
first 64 harmonics in a least-squares sense (relative weights). Its kernel
z(t) = R_inf delta(t) + sum_m (R_m / tau_m) exp(-t / tau_m) makes the convolution a set of M first-order
recursions, O(M) per step (M <= 80, in practice 5-10): the same element as the Windkessel's R2 || C, so
one kernel path serves Windkessel, resistance and tree (physics/boundary.py, `relaxation_terms`). A
passive outlet can never feed energy into the network, so the coupling is as stable as a Windkessel's.
First-order elements cannot follow the tree's sharper high-frequency ripples: the fit's largest
relative error over the fitted harmonics is kept (`fit_error`, printed in summary.json): 7 % for the
thesis's 0.25 cm root, 4 % for a 0.16 cm MCA root, 2.5 % for a 0.11 cm PComm root.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

# scipy.special (Bessel functions) and scipy.optimize (NNLS) are imported where a tree is computed: every
# pipeline stage imports this module (case.py -> physics/boundary.py), scipy costs ~0.4 s per process to
# import, and a cohort runs six processes per patient of which only those with structured-tree outlets
# ever compute a tree.

from .wall import (OLUFSEN_K1_DYN_CM2, OLUFSEN_K2_PER_CM, OLUFSEN_K3_DYN_CM2, compliance_per_length,
                   olufsen_eh_over_r0, wave_speed0)


@dataclass(frozen=True, kw_only=True)
class TreeGeometry:
    """The tree's scaling and wall: radii alpha r / beta r, l = lrr r, terminal below r_min [cm]."""

    r_root_cm: float
    alpha: float = 0.91
    beta: float = 0.58
    lrr: float = 50.0
    r_min_cm: float = 0.01
    k1_dyn_cm2: float = OLUFSEN_K1_DYN_CM2
    k2_per_cm: float = OLUFSEN_K2_PER_CM
    k3_dyn_cm2: float = OLUFSEN_K3_DYN_CM2

    def eh_over_r(self, r_cm: float) -> float:
        """E h / r0 [dyn/cm^2] of a tree vessel of radius r (Olufsen's fit, physics/wall.py)."""
        return float(olufsen_eh_over_r0(r_cm, self.k1_dyn_cm2, self.k2_per_cm, self.k3_dyn_cm2))

    def radius(self, a: int, b: int) -> float:
        return self.r_root_cm * self.alpha**a * self.beta**b

    def vessel_count(self) -> int:
        """Number of vessels in the (uncached) tree."""

        @lru_cache(maxsize=None)
        def count(a, b):
            if self.radius(a, b) < self.r_min_cm:
                return 1
            return 1 + count(a + 1, b) + count(a, b + 1)

        return count(0, 0)


def womersley_factor(w: np.ndarray) -> np.ndarray:
    """F(w) = 2 J1(z) / (z J0(z)), z = i^{3/2} w; F -> 1 - i w^2 / 8 as w -> 0."""
    from scipy.special import jv  # deferred: see the imports at the top

    w = np.asarray(w, dtype=float)
    out = np.empty(w.shape, dtype=complex)
    small = w < 1e-3
    z = (1j ** 1.5) * w[~small]
    out[~small] = 2.0 * jv(1, z) / (z * jv(0, z))
    ws = w[small]
    out[small] = 1.0 - 1j * ws**2 / 8.0 - ws**4 / 192.0
    return out


def tube_impedance(r_cm: float, l_cm: float, z_load, omega: np.ndarray, *, eh_over_r: float, rho: float,
                   mu: float) -> np.ndarray:
    """Input impedance (3.24) of one tree vessel terminated by z_load, at angular frequencies omega
    (omega = 0 gives (3.25)) [dyn s/cm^5]."""
    omega = np.asarray(omega, dtype=float)
    z_load = np.broadcast_to(np.asarray(z_load, dtype=complex), omega.shape)
    A = math.pi * r_cm**2
    out = np.empty(omega.shape, dtype=complex)
    zero = omega == 0.0
    out[zero] = z_load[zero] + 8.0 * mu * l_cm / (math.pi * r_cm**4)
    w_ = omega[~zero]
    if w_.size:
        # 3 A r / (2 E h): the wall law's compliance at A0 with f = (4/3) E h / r
        C = compliance_per_length(A, float(wave_speed0(4.0 / 3.0 * eh_over_r, rho)), rho)
        F = womersley_factor(r_cm * np.sqrt(w_ * rho / mu))
        g = np.sqrt(C * A * (1.0 - F) / rho)
        c = np.sqrt(A * (1.0 - F) / (rho * C))
        kap = w_ * l_cm / c
        zl = z_load[~zero]
        s, co = np.sin(kap), np.cos(kap)
        out[~zero] = (1j * s / g + zl * co) / (co + 1j * g * zl * s)
    return out


def root_impedance(tree: TreeGeometry, omega, *, rho: float, mu: float) -> np.ndarray:
    """Z(0, omega) of the whole tree at its root [dyn s/cm^5]."""
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    cache: dict[tuple[int, int], np.ndarray] = {}

    def z(a: int, b: int) -> np.ndarray:
        key = (a, b)
        if key in cache:
            return cache[key]
        r = tree.radius(a, b)
        if r < tree.r_min_cm:
            zl = np.zeros(omega.shape, dtype=complex)
        else:
            z1, z2 = z(a + 1, b), z(a, b + 1)
            zl = z1 * z2 / (z1 + z2)
        out = tube_impedance(r, tree.lrr * r, zl, omega, eh_over_r=tree.eh_over_r(r), rho=rho, mu=mu)
        cache[key] = out
        return out

    return z(0, 0)


def impedance_time_domain(tree: TreeGeometry, period_s: float, n_samples: int, *, rho: float, mu: float):
    """(t, z(t)) over one period from the inverse FFT of Z at the period's harmonics (3.23) [s, dyn s/cm^5/s]."""
    n_h = n_samples // 2 + 1
    omega = 2.0 * math.pi * np.arange(n_h) / period_s
    Z = root_impedance(tree, omega, rho=rho, mu=mu)
    z = np.fft.irfft(Z, n=n_samples) * n_samples / period_s
    return np.arange(n_samples) * period_s / n_samples, z


@dataclass(frozen=True)
class RelaxationFit:
    """Z(omega) ~= r_inf + sum R_m / (1 + i omega tau_m) [dyn s/cm^5, s] (R_m may be negative: see
    `fit_relaxation`)."""

    r_inf: float
    R: tuple
    tau: tuple
    fit_error: float  # largest |Z_fit - Z| / |Z| over the fitted harmonics

    def __call__(self, omega) -> np.ndarray:
        w = np.asarray(omega, dtype=float)[..., None]
        return self.r_inf + np.sum(np.asarray(self.R) / (1.0 + 1j * w * np.asarray(self.tau)), axis=-1)


def fit_relaxation(omega: np.ndarray, Z: np.ndarray, Z0: float, *, n_terms: int = 40, tau_min: float = 1e-4,
                   tau_max: float = 30.0) -> RelaxationFit:
    """A passive fit of Z at the given omega: nonnegative least squares (relative error at each omega)
    over a resistance r and, at log-spaced tau_m, parallel R-C (low-pass a_m / (1 + i omega tau_m)) and
    parallel R-L (high-pass b_m i omega tau_m / (1 + i omega tau_m)) elements in series, a, b, r >= 0:
    every element is passive, so their sum is. Z(0) = r + sum a_m is held exactly (a heavily weighted
    row). Since b i w t / (1 + i w t) = b - b / (1 + i w t), the fit is returned in the one form the
    kernel needs, r_inf = r + sum b_m and R_m = a_m - b_m."""
    from scipy.optimize import nnls  # deferred: see the imports at the top

    tau = np.geomspace(tau_min, tau_max, n_terms)
    w = np.asarray(omega, dtype=float)
    low = 1.0 / (1.0 + 1j * w[:, None] * tau[None, :])
    G = np.hstack([np.ones((w.size, 1)), low, 1.0 - low])  # columns: r, a_1..a_M, b_1..b_M
    at_zero = np.concatenate([[1.0], np.ones(n_terms), np.zeros(n_terms)])
    wt = 1.0 / np.abs(Z)
    rows = np.vstack([(G * wt[:, None]).real, (G * wt[:, None]).imag, 1e4 * at_zero[None, :] / Z0])
    rhs = np.concatenate([(Z * wt).real, (Z * wt).imag, [1e4]])
    x, _ = nnls(rows, rhs, maxiter=50 * G.shape[1])
    r, a, b = x[0], x[1:1 + n_terms], x[1 + n_terms:]
    net = a - b
    keep = np.abs(net) > 1e-12 * Z0  # terms the fit does not use cost recursions and change nothing
    fit = RelaxationFit(r_inf=float(r + b.sum()), R=tuple(float(v) for v in net[keep]),
                        tau=tuple(float(t) for t in tau[keep]), fit_error=0.0)
    err = float(np.max(np.abs(fit(w) - Z) / np.abs(Z)))
    return RelaxationFit(r_inf=fit.r_inf, R=fit.R, tau=fit.tau, fit_error=err)


@lru_cache(maxsize=256)
def tree_relaxation_fit(tree: TreeGeometry, period_s: float, rho: float, mu: float,
                        n_harmonics: int = 64) -> RelaxationFit:
    """The tree's impedance at the period's first harmonics, fitted (cached per tree, blood and period)."""
    omega = 2.0 * math.pi * np.arange(1, n_harmonics + 1) / period_s
    Z = root_impedance(tree, omega, rho=rho, mu=mu)
    Z0 = float(root_impedance(tree, [0.0], rho=rho, mu=mu)[0].real)
    return fit_relaxation(omega, Z, Z0)
