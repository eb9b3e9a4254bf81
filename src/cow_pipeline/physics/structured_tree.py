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
dt). The solver applies instead a rational fit of Z (`tree_impedance_fit`, `RationalFit`):

    Z(omega) ~= R_inf + sum_m R_m / (1 + i omega tau_m)
                      + sum_j [R'_j / (1 + i omega tau'_j) + conj(R'_j) / (1 + i omega conj(tau'_j))]

real terms and complex-conjugate pairs (R'_j, tau'_j complex), by relaxed vector fitting
(Gustavsen & Semlyen 1999, Gustavsen 2006: pole relocation by the zeros of a fitted sigma(s), unstable
zeros reflected, then the residues by least squares) on the relative error at `fit_frequencies` (0, 12
points below the first harmonic, harmonics 1..40 and the half-way points), with Z(0) held exactly (R_inf
takes Z(0) less the terms' sum). The number of pairs grows from 1 (up to 30) until the largest relative
error at harmonics 1..32 is below 0.1 % (a fifth of issue 15's 0.5 % bound) with the fit passive:
Re Z_fit(i omega) >= 0 on a dense log grid from 0 to 1e8 rad/s (far beyond any grid's Nyquist frequency
pi / dt) and at infinity (R_inf > 0); where it is not, the residues are
perturbed (poles fixed: the points below a margin of 1e-4 Z(0) added as heavily weighted least-squares
rows, round after round) until it is. Every pole -1 / tau is stable. Its kernel z(t) = R_inf delta(t) +
sum_m (R_m / tau_m) e^{-t/tau_m} + 2 Re sum_j (R'_j / tau'_j) e^{-t/tau'_j} makes the convolution a set
of first-order recursions, O(terms) per step: tau y' = R q - y, trapezoidal and implicit with the vessel
end, a pair's y' one complex state (two reals) adding 2 Re y' to the pressure (solver/kernels.py,
`_impedance_affine`): the Windkessel's R2 || C is the one real term, so one kernel path serves
Windkessel, resistance and tree (physics/boundary.py). A passive outlet can never feed energy into the
network, so the coupling is as stable as a Windkessel's; the trapezoidal rule maps the stable poles into
the unit disc and applies Z_fit at the warped frequency (2 / dt) tan(omega dt / 2), 1 + 7e-7 times
omega at the 32nd harmonic and the thesis's dt (1 + (omega dt)^2 / 12).

Why a rational fit and not a fast convolution (partitioned FFT / overlap-save with the instantaneous term
implicit), measured: on the issue's four trees (roots 0.25, 0.158, 0.4, 0.111 cm) the fit needs 6, 3,
10 and 1 pairs plus one real term and is within 0.03, 0.09, 0.03 and 0.03 % at harmonics 1-32 (the
earlier real-pole fit: 7.5, 3.8, 10.6, 0.1 % at harmonics 1-16); the kernel's own recursion at the
thesis's dt applies it to within the same (tests/accuracy/test_structured_tree.py). That costs 3-21 real
states per outlet per step: a tree run costs 1.03-1.07 times its Windkessel run on the thesis's
three-daughter patient and on TopCoW MRA 003 with a tree at each of its 8 outlets
(benchmarks/tree_outlets.py), and the coupling stays the scalar Newton of every impedance outlet, with
the slow-mode correction (solver/slow_modes.py) and the periodic start (solver/start.py) reading the same
terms. The convolution: its direct sum over the 68 750 lags of a period measured 160 us per step and
outlet (numba, one core), 35 times the thesis network's whole step (4.7 us); a uniformly partitioned FFT
(overlap-save, the instantaneous term implicit) would cut that by about B / log B for blocks of B steps
(an estimate, not built) but still cost of the order of a network step per outlet, so 3 trees would put
the run above the 1.3 bound, and it needs per outlet a period's history (69 000 values), a block FFT
pipeline, and its own handling of substeps, the slow-mode correction and the linear start, for an
accuracy gain (0.1 % -> 0) below the step's own discretisation error.

Cerebral trees (roots 0.02-0.4 cm, lrr 10-200, periods 0.5-1.1 s) take 1-26 pairs and 0.02-3 s to fit,
once per process (cached); a 1 cm root (an aortic tree, 50 cm root vessel) at a 0.5 s period resonates
too often for 30 pairs (1.2 %) and is warned about. The fit's largest relative error at harmonics 1..32
is in summary.json (`fit_error`, with `fit_harmonics`, `conjugate_pair_terms` and `fit_min_re_z`, the
smallest Re Z_fit / Z(0)).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

# scipy.special (Bessel functions) is imported where a tree is computed: every pipeline stage imports
# this module (case.py -> physics/boundary.py), scipy costs ~0.4 s per process to import, and a cohort
# runs six processes per patient of which only those with structured-tree outlets ever compute a tree.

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


# ---- the rational fit the solver applies ----------------------------------------------------------

CHECKED_HARMONICS = 32  # the fit must meet TARGET_ERROR at harmonics 1..32 of the period (issue 15)
FITTED_HARMONICS = 40  # it is fitted up to the 40th: a margin above the checked band keeps its edge tame
TARGET_ERROR = 1e-3  # the fit's goal, a fifth of the issue's 0.5 % bound: room for the recursion's own error
MAX_PAIRS = 30  # most complex-conjugate pairs tried (cerebral trees need 1-10; a 1 cm root 22 at 1.1 s)
ISSUE_BOUND = 5e-3  # a fit further than this from the tree at a checked harmonic is warned about
VF_ITERATIONS = 12  # pole relocations per pole count (vector fitting converges in 3-8 on the trees)
# Passivity is checked from 0 to 1e8 rad/s: far beyond any grid's Nyquist frequency pi / dt (dt >= 1e-6 s:
# 3e6 rad/s), so the fit cannot feed energy into the network at any frequency the recursion can carry
PASSIVITY_OMEGA_MAX = 1e8
PASSIVITY_POINTS = 6000


@dataclass(frozen=True)
class RationalFit:
    """Z(omega) ~= r_inf + sum_m R_m / (1 + i omega tau_m)
                    + sum_j [R_j / (1 + i omega tau_j) + conj(R_j) / (1 + i omega conj(tau_j))]
    [dyn s/cm^5, s]: real terms (R, tau; R_m may be negative) and complex-conjugate pairs (R_pair,
    tau_pair complex, Re tau_j > 0: stable poles -1 / tau_j), one state each in time (the pair's
    contribution to the pressure is 2 Re y_j, tau_j y_j' = R_j q - y_j).
    `fit_error`: the largest |Z_fit - Z| / |Z| at harmonics 1..CHECKED_HARMONICS of the period;
    `min_re_z`: the smallest Re Z_fit(i omega) / Z(0) on the passivity grid (>= 0: passive)."""

    r_inf: float
    R: tuple
    tau: tuple
    R_pair: tuple = ()
    tau_pair: tuple = ()
    fit_error: float = 0.0
    min_re_z: float = 0.0

    def __call__(self, omega) -> np.ndarray:
        """The fitted Z at angular frequencies omega (real; or complex s / i for the Laplace variable)."""
        w = np.asarray(omega)[..., None]
        Z = self.r_inf + np.sum(np.asarray(self.R, dtype=float) / (1.0 + 1j * w * np.asarray(self.tau, dtype=float)),
                                axis=-1)
        if self.R_pair:
            Rc, tc = np.asarray(self.R_pair, dtype=complex), np.asarray(self.tau_pair, dtype=complex)
            Z = Z + np.sum(Rc / (1.0 + 1j * w * tc) + np.conj(Rc) / (1.0 + 1j * w * np.conj(tc)), axis=-1)
        return Z

    @property
    def zero_frequency(self) -> float:
        """Z_fit(0) = r_inf + sum R_m + 2 Re sum R_j."""
        return self.r_inf + sum(self.R) + 2.0 * sum(r.real for r in self.R_pair)

    @property
    def n_states(self) -> int:
        """Real states of the recursion: one per real term, two per pair."""
        return len(self.R) + 2 * len(self.R_pair)


def _pole_basis(s: np.ndarray, poles) -> np.ndarray:
    """Vector fitting's real-coefficient basis at the points s: 1/(s - a) for a real pole a; for a complex
    pole a (Im a > 0, its conjugate implied) 1/(s - a) + 1/(s - a*) and i/(s - a) - i/(s - a*)."""
    cols = []
    for a in poles:
        if a.imag == 0.0:
            cols.append(1.0 / (s - a.real))
        else:
            cols += [1.0 / (s - a) + 1.0 / (s - np.conj(a)), 1j / (s - a) - 1j / (s - np.conj(a))]
    return np.array(cols).T


def _real_pole_form(poles):
    """(A, b): the poles as a real block-diagonal state matrix and its input vector (Gustavsen-Semlyen)."""
    n = sum(1 if a.imag == 0.0 else 2 for a in poles)
    A, b, j = np.zeros((n, n)), np.zeros(n), 0
    for a in poles:
        if a.imag == 0.0:
            A[j, j], b[j] = a.real, 1.0
            j += 1
        else:
            A[j:j + 2, j:j + 2] = [[a.real, a.imag], [-a.imag, a.real]]
            b[j] = 2.0
            j += 2
    return A, b


def _solve_scaled(rows: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Least squares with the columns scaled to unit norm (the basis columns span decades)."""
    norm = np.linalg.norm(rows, axis=0)
    norm[norm == 0.0] = 1.0
    return np.linalg.lstsq(rows / norm, rhs, rcond=None)[0] / norm


def relocate_poles(s: np.ndarray, f: np.ndarray, weight: np.ndarray, poles, iterations: int):
    """Relaxed vector fitting's pole relocation (Gustavsen & Semlyen 1999; Gustavsen 2006): solve
    sigma(s) f(s) ~= p(s) for sigma = sum c~_n phi_n + d~ (with Re sum_k sigma(s_k) = K fixing its scale)
    and p = sum c_n phi_n + d, then move the poles to sigma's zeros, eig(A - b c~' / d~); an unstable zero
    is reflected into the left half-plane. Returns the poles (Im >= 0, conjugates implied)."""
    K = s.size
    for _ in range(iterations):
        phi = _pole_basis(s, poles)
        n = phi.shape[1]
        G = np.hstack([phi, np.ones((K, 1)), -f[:, None] * phi, -f[:, None]]) * weight[:, None]
        scale = np.linalg.norm(f * weight) / K
        relax = scale * np.concatenate([np.zeros(n + 1), np.sum(phi, axis=0).real, [K]])
        x = _solve_scaled(np.vstack([G.real, G.imag, relax]), np.concatenate([np.zeros(2 * K), [scale * K]]))
        c_sigma, d_sigma = x[n + 1:2 * n + 1], x[2 * n + 1]
        if abs(d_sigma) < 1e-8:
            d_sigma = math.copysign(1e-8, d_sigma)
        A, b = _real_pole_form(poles)
        zeros = np.linalg.eigvals(A - np.outer(b, c_sigma) / d_sigma)
        zeros = np.where(zeros.real > 0.0, -zeros.real + 1j * zeros.imag, zeros)
        poles = sorted(((complex(z.real, 0.0) if abs(z.imag) <= 1e-10 * abs(z) else complex(z))
                        for z in zeros if z.imag >= 0.0), key=abs)
    return poles


def _residues(s, f, weight, poles, passive_rows=None):
    """The basis coefficients c with d = 1 - phi(0) c (so the fit's value at s = 0, f's 1, is exact),
    least squares in the weighted relative error; `passive_rows` (rows, targets, weight) are added so
    that the fit's real part reaches the targets there (passivity enforcement). Returns (c, d)."""
    phi0 = _pole_basis(np.array([0j]), poles)[0].real
    G = (_pole_basis(s, poles) - phi0[None, :]) * weight[:, None]
    rows, rhs = [G.real, G.imag], [((f - 1.0) * weight).real, ((f - 1.0) * weight).imag]
    if passive_rows is not None:
        P, target, w = passive_rows
        rows.append(w * P)
        rhs.append(w * target)
    c = _solve_scaled(np.vstack(rows), np.concatenate(rhs))
    return c, 1.0 - phi0 @ c


def _passivity_grid(w_ref: float) -> np.ndarray:
    """omega / w_ref: 0, a dense log grid to PASSIVITY_OMEGA_MAX, and infinity (the constant term)."""
    grid = np.geomspace(1e-4, PASSIVITY_OMEGA_MAX / w_ref, PASSIVITY_POINTS)
    return np.concatenate([[0.0], grid, [np.inf]])


def _real_part_rows(omega_scaled: np.ndarray, poles) -> np.ndarray:
    """Re Z_fit at i omega as rows acting on (c, with d eliminated): Re phi(i w) - phi(0), infinity -phi(0)."""
    phi0 = _pole_basis(np.array([0j]), poles)[0].real
    finite = np.isfinite(omega_scaled)
    rows = np.empty((omega_scaled.size, phi0.size))
    rows[finite] = _pole_basis(1j * omega_scaled[finite], poles).real - phi0[None, :]
    rows[~finite] = -phi0[None, :]
    return rows


def _enforce_passivity(s, f, weight, poles, c, d, grid, margin=1e-4, rounds=20):
    """Perturb the residues (poles fixed) until Re Z_fit >= margin Z(0) on the grid: the points where it is
    below are added as heavily weighted least-squares rows asking for 2 margin there, round after round
    (Gustavsen's residue perturbation, in its least-squares form). Returns (c, d, min Re Z_fit / Z(0))."""
    R = _real_part_rows(grid, poles)
    re = R @ c + 1.0
    picked = np.zeros(grid.size, dtype=bool)
    for _ in range(rounds):
        if re.min() >= margin:
            break
        picked |= re < margin
        c, d = _residues(s, f, weight, poles, (R[picked], 2.0 * margin - 1.0 + np.zeros(picked.sum()), 10.0))
        re = R @ c + 1.0
    return c, d, float(re.min())


def _as_terms(poles, c, d, Z0: float, w_ref: float):
    """Vector fitting's (poles a in units of w_ref, basis coefficients c, d; Z / Z0) as the kernel's terms:
    r/(s - p) = (-r/p) / (1 + s tau) with tau = -1/p, p = a w_ref, r = c w_ref Z0 (a pair's r = c1 + i c2).
    r_inf takes Z0 less the terms' sum, so that Z_fit(0) = Z0 to rounding."""
    R, tau, Rp, taup, j = [], [], [], [], 0
    for a in poles:
        if a.imag == 0.0:
            p, r = a.real * w_ref, c[j] * w_ref * Z0
            R.append(-r / p)
            tau.append(-1.0 / p)
            j += 1
        else:
            p, r = a * w_ref, complex(c[j], c[j + 1]) * w_ref * Z0
            Rp.append(complex(-r / p))
            taup.append(complex(-1.0 / p))
            j += 2
    r_inf = Z0 - (sum(R) + 2.0 * sum(x.real for x in Rp))
    return r_inf, tuple(R), tuple(tau), tuple(Rp), tuple(taup)


def _fit_with_pairs(s, f, weight, n_pairs: int, w_ref: float, grid):
    """One vector fit with n_pairs starting pairs (log-spaced over the fitted band, damped 1 %) and one real
    pole; its residues, passivity enforced. Returns (poles, c, d, min Re Z / Z(0))."""
    top = float(np.abs(s).max())
    start = [complex(-b / 100.0, b) for b in np.geomspace(0.5, 1.2 * top, n_pairs)] + [complex(-0.3, 0.0)]
    poles = relocate_poles(s, f, weight, start, VF_ITERATIONS)
    c, d = _residues(s, f, weight, poles)
    c, d, min_re = _enforce_passivity(s, f, weight, poles, c, d, grid)
    return poles, c, d, min_re


def fit_rational(omega: np.ndarray, Z: np.ndarray, Z0: float, omega_check: np.ndarray, Z_check: np.ndarray, *,
                 target: float = TARGET_ERROR, max_pairs: int = MAX_PAIRS) -> RationalFit:
    """A passive rational fit of Z at omega (omega[0] = 0, Z(0) = Z0 exact): relaxed vector fitting
    (`relocate_poles`) with the weight 1 / |Z| (relative error), 1, 2, ... conjugate pairs until the largest
    relative error at omega_check (the harmonics that must meet the bound; `fit_error`) is below `target`
    and Re Z_fit >= 0 from 0 to PASSIVITY_OMEGA_MAX and at infinity; the fewest terms that do it (else the
    passive fit of smallest error)."""
    w_ref = float(omega_check[0])
    s = 1j * np.asarray(omega, dtype=float) / w_ref
    f = np.asarray(Z, dtype=complex) / Z0
    weight = 1.0 / np.abs(f)
    grid = _passivity_grid(w_ref)
    best = None
    # one pair more at a time up to 10, then two (the hard trees: fewer fits, each pair count still tried
    # within one of the fewest that meets the target)
    for n_pairs in [*range(1, min(10, max_pairs) + 1), *range(12, max_pairs + 1, 2)]:
        poles, c, d, min_re = _fit_with_pairs(s, f, weight, n_pairs, w_ref, grid)
        fit = RationalFit(*_as_terms(poles, c, d, Z0, w_ref))
        err = float(np.max(np.abs(fit(omega_check) - Z_check) / np.abs(Z_check)))
        fit = RationalFit(fit.r_inf, fit.R, fit.tau, fit.R_pair, fit.tau_pair, fit_error=err, min_re_z=min_re)
        if min_re >= 0.0 and (best is None or err < best.fit_error):
            best = fit
        if min_re >= 0.0 and err <= target:
            break
    if best is None:
        raise ValueError("no passive rational fit of the tree's impedance")
    return best


def fit_frequencies(period_s: float) -> np.ndarray:
    """Where the tree is fitted [rad/s]: 0, 12 log-spaced points below the first harmonic (a tree whose
    compliance acts below it drops from Z(0) within that first octave, and harmonics alone leave the
    fit free there) and the harmonics 1..FITTED_HARMONICS with the half-way points between them."""
    w1 = 2.0 * math.pi / period_s
    below = np.geomspace(1e-3, 1.0, 13)[:-1]
    return w1 * np.concatenate([[0.0], below, np.arange(2, 2 * FITTED_HARMONICS + 1) / 2.0])


@lru_cache(maxsize=256)
def tree_impedance_fit(tree: TreeGeometry, period_s: float, rho: float, mu: float) -> RationalFit:
    """The tree's impedance at `fit_frequencies`, fitted, its error taken at harmonics 1..CHECKED_HARMONICS
    (cached per tree, blood and period)."""
    omega = fit_frequencies(period_s)
    Z = root_impedance(tree, omega, rho=rho, mu=mu)
    check = 2.0 * math.pi * np.arange(1, CHECKED_HARMONICS + 1) / period_s
    fit = fit_rational(omega, Z, float(Z[0].real), check, root_impedance(tree, check, rho=rho, mu=mu))
    if fit.fit_error > ISSUE_BOUND:
        warnings.warn(f"the structured tree rooted at r = {tree.r_root_cm:g} cm (r_min {tree.r_min_cm:g} cm, lrr "
                      f"{tree.lrr:g}) is fitted only to within {100 * fit.fit_error:.2g} % at harmonics "
                      f"1-{CHECKED_HARMONICS} of the {period_s:g} s period ({len(fit.R_pair)} pairs): its "
                      f"impedance resonates more often than the fit follows", stacklevel=2)
    return fit
