"""Wall laws: identities of the tube-law family checked by finite differences and by hand values."""

import math

import numpy as np
import pytest

from cow_pipeline.network import Wall
from cow_pipeline.physics import wall

RHO = 1.06


@pytest.mark.parametrize("law", [-1, +1])
def test_wave_speed_is_sqrt_A_over_rho_dp_dA(law):
    A0, f, p0 = 0.08, 2.0e6, 1000.0
    for A in (0.06, 0.08, 0.11):
        h = 1e-7
        dpdA = (wall.pressure(A + h, A0, f, law, p0) - wall.pressure(A - h, A0, f, law, p0)) / (2 * h)
        assert wall.wave_speed(A, A0, f, law, RHO) == pytest.approx(math.sqrt(A / RHO * dpdA), rel=1e-6)


@pytest.mark.parametrize("law", [-1, +1])
def test_riemann_phi_integrates_c_over_A_and_inverts(law):
    from scipy.integrate import quad

    A0, f = 0.08, 2.0e6
    for A in (0.05, 0.1):
        expected = quad(lambda a: wall.wave_speed(a, A0, f, law, RHO) / a, A0, A)[0]
        phi = wall.riemann_phi(A, A0, f, law, RHO)
        assert phi == pytest.approx(expected, rel=1e-9)
        assert wall.area_from_phi(phi, A0, f, law, RHO) == pytest.approx(A, rel=1e-12)
        p = wall.pressure(A, A0, f, law, 0.0)
        assert wall.area_from_pressure(p, A0, f, law, 0.0) == pytest.approx(A, rel=1e-12)


@pytest.mark.parametrize("law", [-1, +1])
def test_pressure_flux_integrates_A_dp_dA(law):
    from scipy.integrate import quad

    A0, f = 0.08, 2.0e6
    A = 0.1
    expected = quad(lambda a: wall.wave_speed(a, A0, f, law, RHO) ** 2, A0, A)[0]
    assert wall.pressure_flux(A, A0, f, law, RHO) == pytest.approx(expected, rel=1e-9)


def test_olufsen_law_is_thesis_2_10():
    # p - p0 = (4/3)(E h / r0)(1 - sqrt(A0/A)) with E h / r0 = k1 exp(k2 r0) + k3 (Olufsen 2000)
    r0 = 0.2
    Eh_r0 = 2.0e7 * math.exp(-22.53 * r0) + 8.65e5
    f = float(Wall().f_dyn_cm2(r0))
    assert f == pytest.approx(4.0 / 3.0 * Eh_r0, rel=1e-12)
    A0 = math.pi * r0**2
    A = 1.1 * A0
    assert wall.pressure(A, A0, f, -1, 0.0) == pytest.approx(4 / 3 * Eh_r0 * (1 - math.sqrt(A0 / A)), rel=1e-12)


def test_sqrt_law_is_beta_form():
    # p - p_ref = beta/A0 (sqrt A - sqrt A0), beta = (4/3) sqrt(pi) E h (Boileau 2015 carotid: E 700 kPa, h 0.3 mm)
    E, h, r0 = 7.0e6, 0.03, 0.3
    w = Wall(law="sqrt", stiffness="constant_Eh", E_dyn_cm2=E, h_cm=h)
    f = float(w.f_dyn_cm2(r0))
    A0 = math.pi * r0**2
    beta = 4.0 / 3.0 * math.sqrt(math.pi) * E * h
    A = 1.2 * A0
    assert wall.pressure(A, A0, f, +1, 0.0) == pytest.approx(beta / A0 * (math.sqrt(A) - math.sqrt(A0)), rel=1e-12)
    # wave speed at A0: c0^2 = beta / (2 rho A0^(1/2)) ... = (2/3) E h / (rho r0)
    assert wall.wave_speed(A0, A0, f, +1, RHO) == pytest.approx(math.sqrt(2 / 3 * E * h / (RHO * r0)), rel=1e-12)


@pytest.mark.parametrize("stiffness,extra", [("olufsen_fit", {}), ("constant_Eh", {"E_dyn_cm2": 4e6, "h_cm": 0.05}),
                                             ("openbf_thickness", {"E_dyn_cm2": 4e6})])
def test_stiffness_derivative(stiffness, extra):
    w = Wall(stiffness=stiffness, **extra)
    r = np.array([0.05, 0.2, 1.0])
    h = 1e-5
    fd = (w.f_dyn_cm2(r + h) - w.f_dyn_cm2(r - h)) / (2 * h)
    # central differences carry a rounding error of about eps |f| / h
    np.testing.assert_allclose(w.df_dr0(r), fd, rtol=1e-6, atol=1e-15 * np.max(w.f_dyn_cm2(r)) / h * 10)


@pytest.mark.parametrize("law", [-1, 1])
def test_compliance_is_dA_dp_of_the_tube_law(law):
    """C' = A / (rho c^2) equals the derivative of the tube law's inverse A(p), taken by central differences,
    at a strained state; at A0 it is 2 A0 / f = 3 A0 r0 / (2 E h) (thesis (3.24)'s C)."""
    A0, f, rho, p0 = 0.12, 1.6e6, 1.06, 0.0
    p = 9.0e4
    h = 1.0
    A = wall.area_from_pressure(p, A0, f, law, p0)
    dA_dp = (wall.area_from_pressure(p + h, A0, f, law, p0) - wall.area_from_pressure(p - h, A0, f, law, p0)) / (2 * h)
    c = wall.wave_speed(A, A0, f, law, rho)
    assert wall.compliance_per_length(A, c, rho) == pytest.approx(dA_dp, rel=1e-7)
    c0 = float(wall.wave_speed0(f, rho))
    eh = 0.75 * f * math.sqrt(A0 / math.pi)  # f = (4/3) E h / r0
    assert wall.compliance_per_length(A0, c0, rho) == pytest.approx(3 * A0 * math.sqrt(A0 / math.pi) / (2 * eh),
                                                                  rel=1e-12)


def test_characteristic_impedance_is_rho_c0_over_A0():
    # f = 1e6 dyn/cm^2, rho = 1.06: c0 = sqrt(1e6 / 2.12) = 686.80 cm/s; A0 = 0.1 cm^2: Z0 = 7280.1 dyn s/cm^5
    assert wall.characteristic_impedance(0.1, 1.0e6, 1.06) == pytest.approx(1.06 * math.sqrt(1.0e6 / 2.12) / 0.1,
                                                                            rel=1e-14)
    assert wall.characteristic_impedance(0.1, 1.0e6, 1.06) == pytest.approx(7280.1, rel=1e-5)


def test_olufsen_fit_is_one_function_for_the_network_wall_and_the_tree():
    from cow_pipeline.physics.structured_tree import TreeGeometry

    r = 0.15
    k = (wall.OLUFSEN_K1_DYN_CM2, wall.OLUFSEN_K2_PER_CM, wall.OLUFSEN_K3_DYN_CM2)
    eh = 2.0e7 * math.exp(-22.53 * r) + 8.65e5  # Olufsen et al. 2000
    assert float(wall.olufsen_eh_over_r0(r, *k)) == pytest.approx(eh, rel=1e-14)
    assert TreeGeometry(r_root_cm=r).eh_over_r(r) == pytest.approx(eh, rel=1e-14)
    assert float(Wall().f_dyn_cm2(r)) == pytest.approx(4.0 / 3.0 * eh, rel=1e-14)
