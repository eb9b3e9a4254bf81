"""Olufsen's structured-tree outlet (issue 7; thesis 3.3-3.4; physics/structured_tree.py).

The tree's zero-frequency impedance is checked against its Poiseuille resistance computed here by an
independent recursion; its frequency response against Olufsen 2000's description (modulus falling from
Z(0), negative phase at low frequency); its time-domain kernel against the DFT identity; and the
simulated outlet against the convolution (3.23) of the tree's own impedance with the simulated outlet
flow. The simulations are the thesis's 3.4 case: the 100 cm vessel tapering from 0.4 to 0.25 cm with
3.228 L/min (data/patients/kang2023_tapered_vessel).
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from cow_pipeline.cases import build_cases
from cow_pipeline.physics.structured_tree import TreeGeometry, impedance_time_domain, root_impedance
from cow_pipeline.solver import simulate

RHO, MU = 1.06, 0.0488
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
    assert err < 0.05
