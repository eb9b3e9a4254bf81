"""The structured tree's rational fit (physics/structured_tree.py, issue 15) and how the solver's parts read
it: vector fitting recovers a known rational impedance, the kernel's parameter row has the documented
layout, and the slow-mode model's lumped outlet (solver/slow_modes.py) has the impedance of the terms it
is given, conjugate pairs included."""

from __future__ import annotations

import numpy as np
import pytest

from cow_pipeline.physics.boundary import BoundaryContext, StructuredTreeOutlet, Windkessel3
from cow_pipeline.physics.structured_tree import fit_rational
from cow_pipeline.solver.slow_modes import _outlet_elements

CTX = BoundaryContext(rho_g_cm3=1.055, mu_g_cm_s=0.049, period_s=1.1)


def known_impedance(omega):
    """A passive Z written as poles and residues: R_inf + a real pole + two resonant pairs [dyn s/cm^5]."""
    s = 1j * omega
    z = 4000.0 + 6000.0 / (1.0 + s * 0.2)
    for p, r in ((-15.0 + 40.0j, 2.0e4 + 5.0e3j), (-30.0 + 110.0j, 1.5e4 - 8.0e3j)):
        z = z + r / (s - p) + np.conj(r) / (s - np.conj(p))
    return z


def test_vector_fitting_recovers_a_rational_impedance():
    omega = 2 * np.pi * np.arange(41) / CTX.period_s
    Z = known_impedance(omega)
    fit = fit_rational(omega, Z, float(Z[0].real), omega[1:33], Z[1:33], target=1e-9)
    w_between = np.linspace(0.5, 40.5, 81) * 2 * np.pi / CTX.period_s  # also off the fitted harmonics
    err = np.abs(fit(w_between) - known_impedance(w_between)) / np.abs(known_impedance(w_between))
    print(f"{len(fit.R)} real terms, {len(fit.R_pair)} pairs; largest error {err.max():.2e}")
    assert err.max() < 1e-8
    assert fit.zero_frequency == pytest.approx(Z[0].real, rel=1e-13)


def test_kernel_rows_are_real_terms_then_pairs():
    wk = Windkessel3(node="o", R1_dyn_s_cm5=1000.0, R2_dyn_s_cm5=9000.0, C_cm5_dyn=1e-4, p_out_dyn_cm2=50.0)
    np.testing.assert_array_equal(wk.pack(CTX), [1000.0, 50.0, 1.0, 9000.0, 0.9, 0.0])
    assert wk.n_state(CTX) == 2
    tree = StructuredTreeOutlet(node="o", r_root_cm=0.25)
    f = tree.fit(CTX)
    row = tree.pack(CTX)
    M, N = len(f.R), len(f.R_pair)
    assert N > 0 and row.size == 4 + 2 * M + 4 * N and row[2] == M and row[3 + 2 * M] == N
    first = 4 + 2 * M
    assert complex(row[first], row[first + 1]) == f.R_pair[0]
    assert complex(row[first + 2], row[first + 3]) == f.tau_pair[0]
    assert tree.n_state(CTX) == 1 + M + 2 * N


@pytest.mark.parametrize("outlet", [Windkessel3(node="o", R1_dyn_s_cm5=1000.0, R2_dyn_s_cm5=9000.0, C_cm5_dyn=1e-4),
                                    StructuredTreeOutlet(node="o", r_root_cm=0.25),
                                    StructuredTreeOutlet(node="o", r_root_cm=0.4, r_min_cm=0.02, lrr=60.0)])
def test_slow_mode_outlet_block_has_the_outlets_impedance(outlet):
    """The lumped outlet of (S.3)-(S.4), M z' = K z + b P with x = (P - w.z) / R_inf, has P / x = the
    outlet's Z(omega) (for the Windkessel, R1 + R2 / (1 + i omega R2 C))."""
    row = outlet.pack(CTX)
    state = {}
    elements, n = _outlet_elements(row, 0, 0, state)
    g = 1.0 / row[0]
    Mdiag, K, b, w = np.zeros(n), np.zeros((n, n)), np.zeros(n), np.zeros(n)
    for r, m_diag, b_x, w_p, own in elements:
        Mdiag[r], b[r], w[r] = m_diag, b_x * g, w_p
        for c, v in own:
            K[r, c] += v
    K -= np.outer(b, w)
    assert sorted(state) == [(0, c) for c in range(1, outlet.n_state(CTX))]
    for omega in (0.0, 3.0, 30.0, 300.0):
        z = np.linalg.solve(1j * omega * np.diag(Mdiag) - K, b)  # the states per unit P
        Z_block = 1.0 / (g * (1.0 - w @ z))
        expected = (1000.0 + 9000.0 / (1 + 1j * omega * 0.9)) if isinstance(outlet, Windkessel3) else \
            outlet.impedance(omega, CTX)
        assert Z_block == pytest.approx(expected, rel=1e-10)
