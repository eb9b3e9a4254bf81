"""Olufsen's structured-tree outlet (issue 7; thesis 3.3-3.4; physics/structured_tree.py).

The tree's zero-frequency impedance is checked against its Poiseuille resistance computed here by an
independent recursion; its frequency response against Olufsen 2000's description (modulus falling from
Z(0), negative phase at low frequency); its time-domain kernel against the DFT identity; the impedance
the solver applies (the rational fit, run by the kernel's own trapezoidal recursion at the thesis's
time step) against the tree's exact Z at harmonics 1-32 (issue 15: within 0.5 %, Z(0) exact) and for
passivity; and the simulated outlet against the convolution (3.23) of the tree's own impedance with the
simulated outlet flow. The simulations are the thesis's 3.4 case: the 100 cm vessel tapering from 0.4 to 0.25 cm with
3.228 L/min (data/patients/kang2023_tapered_vessel).
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from cow_pipeline.cases import build_cases
from cow_pipeline.physics.boundary import BoundaryContext, StructuredTreeOutlet
from cow_pipeline.physics.structured_tree import TreeGeometry, impedance_time_domain, root_impedance
from cow_pipeline.solver import simulate
from cow_pipeline.solver.kernels import _advance_impedance, _impedance_affine

RHO, MU = 1.06, 0.0488
# issue 15's trees (blood 1.055 g/cm^3, 0.049 g/(cm s), period 1.1 s): root, r_min, alpha, beta, lrr; the
# real-pole fit of before was 7.5, 3.8, 10.6 and 0.1 % off at harmonics 1-16; the last is a PComm-like tree
ISSUE_BLOOD = BoundaryContext(rho_g_cm3=1.055, mu_g_cm_s=0.049, period_s=1.1)
ISSUE_TREES = [(0.25, 0.01, 0.91, 0.58, 50.0), (0.158, 0.01, 0.9126, 0.5806, 50.0), (0.4, 0.02, 0.91, 0.58, 60.0),
               (0.111, 0.005, 0.88, 0.68, 30.0), (0.111, 0.01, 0.91, 0.58, 50.0), (0.2, 0.005, 0.85, 0.7, 40.0)]
BOUND = 5e-3  # issue 15: the applied impedance within 0.5 % of the exact one at every harmonic up to the 32nd
THESIS_DT = 1.6e-5  # s, the thesis's time step
PATIENT = Path(__file__).resolve().parents[2] / "data" / "patients" / "kang2023_tapered_vessel" / "patient.yaml"


def poiseuille_tree_resistance(r_root, alpha, beta, lrr, r_min, mu):
    """Sum of the tree's Poiseuille resistances 8 mu l / (pi r^4), l = lrr r, daughters in parallel, a vessel
    below r_min terminal (written from Olufsen 1999's description, not from the code)."""

    @lru_cache(maxsize=None)
    def R(a, b):
        r = r_root * alpha**a * beta**b
        own = 8.0 * mu * lrr * r / (math.pi * r**4)
        if r < r_min:
            return own
        r1, r2 = R(a + 1, b), R(a, b + 1)
        return own + r1 * r2 / (r1 + r2)

    return R(0, 0)


@pytest.mark.parametrize("r_root,lrr,r_min", [(0.25, 50.0, 0.01), (0.158, 50.0, 0.02), (0.111, 30.0, 0.005)])
def test_zero_frequency_impedance_is_the_poiseuille_resistance(r_root, lrr, r_min):
    tree = TreeGeometry(r_root_cm=r_root, lrr=lrr, r_min_cm=r_min)
    z0 = root_impedance(tree, [0.0], rho=RHO, mu=MU)[0]
    expected = poiseuille_tree_resistance(r_root, 0.91, 0.58, lrr, r_min, MU)
    print(f"r_root {r_root} cm: Z(0) = {z0.real:.6g}, Poiseuille {expected:.6g} dyn s/cm^5, "
          f"{tree.vessel_count()} vessels")
    assert z0.imag == 0.0
    assert z0.real == pytest.approx(expected, rel=1e-12)


def test_modulus_falls_and_phase_is_negative_at_low_frequency():
    tree = TreeGeometry(r_root_cm=0.25)
    f = np.arange(0, 6) / 1.1  # the first harmonics of a 1.1 s period [Hz]
    Z = root_impedance(tree, 2 * np.pi * f, rho=RHO, mu=MU)
    mod, phase = np.abs(Z), np.angle(Z)
    print("|Z|/Z(0):", np.round(mod / mod[0], 3), "phase [rad]:", np.round(phase, 3))
    assert np.all(np.diff(mod[:4]) < 0)
    assert np.all(phase[1:4] < 0)


def test_time_domain_impedance_integrates_to_the_zero_frequency_impedance():
    tree = TreeGeometry(r_root_cm=0.158)
    T, n = 1.1, 2048
    t, z = impedance_time_domain(tree, T, n, rho=RHO, mu=MU)
    z0 = root_impedance(tree, [0.0], rho=RHO, mu=MU)[0].real
    assert np.sum(z) * (T / n) == pytest.approx(z0, rel=1e-10)
    assert np.all(np.isfinite(z)) and abs(z[0]) > abs(z[n // 2])  # the response is concentrated at short lags


@pytest.fixture(scope="module")
def tapered():
    cases = {c.scenario: c for c in build_cases(PATIENT)}
    return {name: (cases[name], simulate(cases[name], store_fields=False))
            for name in ("windkessel", "structured_tree", "structured_tree_matched")}


def test_tree_and_windkessel_of_equal_resistance_give_the_same_mean_pressure(tapered):
    _, wk = tapered["windkessel"]
    case, tr = tapered["structured_tree_matched"]
    k = wk.probe_index("aorta", 50.0)
    p_wk, p_tr = wk.probe_p[k].mean(), tr.probe_p[k].mean()
    print(f"mean pressure at 50 cm: Windkessel {p_wk / 1333.22:.3f}, tree {p_tr / 1333.22:.3f} mmHg")
    assert p_tr == pytest.approx(p_wk, rel=5e-3)


@pytest.mark.parametrize("name", ["structured_tree", "structured_tree_matched"])
def test_mass_balance_and_periodic_state_with_trees(tapered, name):
    _, r = tapered[name]
    print(f"{name}: {r.cycles} cycles, mass balance {r.mass_balance_error:.2e}")
    assert r.converged
    assert r.mass_balance_error < 1e-3


def test_outlet_pressure_is_the_convolution_of_the_tree_impedance_with_the_outflow(tapered):
    """At the periodic state the outlet pressure is p_out + sum_k Z(omega_k) Q_k e^{i omega_k t} (3.23),
    with Z the tree's own impedance (not the solver's fitted one) and Q_k the simulated outflow's harmonics."""
    case, r = tapered["structured_tree"]
    k = r.probe_index("aorta", 100.0)
    q, p = r.probe_q[k], r.probe_p[k]
    n = len(q)
    Q = np.fft.rfft(q) / n
    tree = next(b for b in case.boundaries if b.kind == "structured_tree")
    omega = 2 * np.pi * np.arange(Q.size) / case.period_s
    Z = root_impedance(tree.geometry, omega, rho=RHO, mu=MU)
    p_conv = tree.p_out_dyn_cm2 + np.fft.irfft(Z * Q * n, n=n)
    pulse = p.max() - p.min()
    err = np.sqrt(np.mean((p - p_conv) ** 2)) / pulse
    print(f"outlet: mean p {p.mean() / 1333.22:.2f} vs {p_conv.mean() / 1333.22:.2f} mmHg; RMS difference "
          f"{100 * err:.2f} % of the pulse pressure ({pulse / 1333.22:.2f} mmHg)")
    assert p.mean() == pytest.approx(p_conv.mean(), rel=1e-3)
    assert err < 0.002


def _outlet(r_root, r_min, alpha, beta, lrr):
    return StructuredTreeOutlet(node="out", r_root_cm=r_root, r_min_cm=r_min, alpha=alpha, beta=beta, lrr=lrr)


def _recursion_response(outlet, ctx, omega, dt):
    """The discrete transfer function of the trapezoidal recursions at z = e^{i omega dt}, written from the
    update y_{n+1} = ((1 - k) y_n + k R (x_n + x_{n+1})) / (1 + k), k = dt / (2 tau) (real or complex R, tau;
    a conjugate pair adds the partner with conj(R), conj(tau)): Y/X = k R (1 + z^-1) / ((1 + k) - (1 - k) z^-1)."""
    r_inf, _, R, tau = outlet.relaxation_terms(ctx)
    R_pair, tau_pair = outlet.pair_terms(ctx)
    zi = np.exp(-1j * omega * dt)
    terms = list(zip(R, tau)) + [t for r, ta in zip(R_pair, tau_pair) for t in ((r, ta), (np.conj(r), np.conj(ta)))]
    H = np.full(omega.shape, complex(r_inf))
    for r, ta in terms:
        k = dt / (2.0 * ta)
        H = H + k * r * (1.0 + zi) / ((1.0 + k) - (1.0 - k) * zi)
    return H


@pytest.mark.parametrize("tree", ISSUE_TREES)
def test_applied_impedance_is_within_half_a_percent_of_the_tree_at_harmonics_1_to_32(tree):
    """The fitted rational function (as physics/boundary.py hands it to the solver) and the discrete transfer
    function of its trapezoidal recursion at the thesis's dt, against the tree's exact Z(omega_n)."""
    outlet = _outlet(*tree)
    ctx = ISSUE_BLOOD
    omega = 2 * np.pi * np.arange(0, 33) / ctx.period_s
    Z = outlet.exact_impedance(omega, ctx)
    Z_fit = np.array([outlet.impedance(w, ctx) for w in omega])
    Z_rec = _recursion_response(outlet, ctx, omega, THESIS_DT)
    err_fit = np.abs(Z_fit[1:] - Z[1:]) / np.abs(Z[1:])
    err_rec = np.abs(Z_rec[1:] - Z[1:]) / np.abs(Z[1:])
    n_real, n_pair = len(outlet.relaxation_terms(ctx)[2]), len(outlet.pair_terms(ctx)[0])
    print(f"tree {tree}: {n_real} real terms, {n_pair} pairs; largest error at harmonics 1-32: fit "
          f"{100 * err_fit.max():.4f} %, recursion at dt {THESIS_DT:g} s {100 * err_rec.max():.4f} %")
    assert err_fit.max() < BOUND and err_rec.max() < BOUND
    assert Z_fit[0].real == pytest.approx(Z[0].real, rel=1e-12) and Z_fit[0].imag == 0.0
    assert outlet.mean_relation(ctx)[0] == pytest.approx(Z[0].real, rel=1e-12)
    assert Z_rec[0].real == pytest.approx(Z[0].real, rel=1e-12)


@pytest.mark.parametrize("tree", ISSUE_TREES)
def test_fitted_impedance_is_passive_and_its_poles_stable(tree):
    """Re Z_fit(i omega) >= 0 from 0 to 1e9 rad/s (the grid's Nyquist frequency pi / dt is 2e5 rad/s at the
    thesis's dt), on a grid other than the fit's own, and at infinity (R_inf); every pole -1/tau in the left
    half-plane."""
    outlet = _outlet(*tree)
    ctx = ISSUE_BLOOD
    omega = np.concatenate([[0.0], np.geomspace(1e-5, 1e9, 200_001)])
    re = np.real(outlet.impedance(omega, ctx))
    r_inf, _, R, tau = outlet.relaxation_terms(ctx)
    R_pair, tau_pair = outlet.pair_terms(ctx)
    print(f"tree {tree}: min Re Z_fit / Z(0) = {re.min() / re[0]:.3f}, R_inf / Z(0) = {r_inf / re[0]:.3f}")
    assert re.min() >= 0.0 and r_inf > 0.0
    assert all(t > 0 for t in tau) and all(t.real > 0 for t in tau_pair)


def test_kernel_recursion_applies_the_tree_impedance_to_a_periodic_flow():
    """The kernel's own `_impedance_affine` / `_advance_impedance`, stepped over one period at the thesis's dt
    with an outflow of 32 harmonics from the state `initial_state` gives: each harmonic of the resulting
    pressure over that of the flow is the tree's exact Z within 0.5 %, the mean exactly Z(0)."""
    outlet = _outlet(0.25, 0.01, 0.91, 0.58, 50.0)
    ctx = ISSUE_BLOOD
    n = round(ctx.period_s / THESIS_DT)
    dt = ctx.period_s / n
    rng = np.random.default_rng(15)
    Qh = np.concatenate([[5.0], np.exp(2j * np.pi * rng.random(32)) / np.arange(1, 33)])
    omegas = 2 * np.pi * np.arange(33) / ctx.period_s
    t = np.arange(n + 1) * dt
    x = np.real(np.exp(1j * np.outer(t, omegas)) @ Qh)
    bpar = outlet.pack(ctx)[None, :]
    bstate = outlet.initial_state(Qh, omegas, ctx)[None, :].copy()
    code = outlet.code
    p = np.empty(n)
    for i in range(n):
        R1, alpha, beta = _impedance_affine(0, code, bpar, bstate, dt, True)
        p[i] = alpha + (beta + R1) * x[i + 1]  # the pressure at t_{i+1}
        _advance_impedance(0, bpar, bstate, dt, x[i + 1], True)
    P = np.fft.rfft(np.roll(p, 1))[:33] / n  # p at t_0 .. t_{n-1}
    P[1:] *= 2.0
    Z = outlet.exact_impedance(omegas, ctx)
    err = np.abs(P[1:] / Qh[1:] - Z[1:]) / np.abs(Z[1:])
    print(f"kernel recursion over {n} steps: mean {P[0].real / Qh[0]:.6g} vs Z(0) {Z[0].real:.6g}; largest "
          f"error at harmonics 1-32 {100 * err.max():.4f} %")
    assert err.max() < BOUND
    assert P[0].real / Qh[0].real == pytest.approx(Z[0].real, rel=1e-9)
