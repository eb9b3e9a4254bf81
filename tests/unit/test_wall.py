"""Wall laws: identities of the tube-law family checked by finite differences, quadrature and by hand values.

The compiled functions tested here (physics/wall.py's stretch, stretch_power, pressure_of_stretch,
wave_speed_of_stretch, wave_speed_sq_of_stretch, pressure_slope, riemann_phi_of_speed,
pressure_flux_and_taper_source, pressure_taper_slope, phi_taper_slope, area_from_pressure, wave_speed) are
the ones the solver's kernels inline; the references are the laws as the literature writes them
(thesis (2.10), the beta form of Formaggia/Alastruey) and derivatives taken numerically."""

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


# ---- the kernels' forms (physics/wall.py's compiled functions that solver/kernels.py inlines) ----------

def _literature_p(A, A0, f, law, p0=0.0):
    """p(A) as the literature writes it: Olufsen 2000 / thesis (2.10) p - p0 = f (1 - sqrt(A0/A)); the
    sqrt (beta) law p - p0 = f (sqrt(A/A0) - 1)."""
    return p0 + (f * (1.0 - math.sqrt(A0 / A)) if law < 0 else f * (math.sqrt(A / A0) - 1.0))


def _kernel_p(A, A0, f, law, p0=0.0):
    """p(A) the way the kernels evaluate it (solver/kernels.py _end_state)."""
    sl = wall.stretch_power(wall.stretch(A, 1.0 / A0), law)
    return wall.pressure_of_stretch(sl, f, law, p0)


def _kernel_flux(A, A0, f, law, tap1=0.0, tap2=0.0):
    """(B, T) the way the kernels evaluate them (solver/kernels.py _flux_source)."""
    bco = wall.pressure_flux_coefficient(f, A0, law, RHO)
    return wall.pressure_flux_and_taper_source(wall.stretch(A, 1.0 / A0), bco, tap1, tap2, law > 0)


@pytest.mark.parametrize("law", [-1, +1])
def test_kernel_pressure_is_the_literature_law_and_inverts(law):
    A0, f, p0 = 0.08, 2.0e6, 1330.0
    # by hand at A = 4 A0 (s = 2): Olufsen p - p0 = f (1 - 1/2) = f/2; sqrt p - p0 = f (2 - 1) = f
    assert _kernel_p(4 * A0, A0, f, law, p0) == pytest.approx(p0 + (0.5 * f if law < 0 else f), rel=1e-15)
    for A in (0.03, 0.07, 0.08, 0.1, 0.2):
        assert _kernel_p(A, A0, f, law, p0) == pytest.approx(_literature_p(A, A0, f, law, p0), rel=1e-13)
    for p in (-4.0e5, -1.0e4, 0.0, 5.0e4, 2.0e5):  # p(A(p)) = p, within the law's range
        A = wall.area_from_pressure(p, A0, f, law, p0)
        assert A > 0
        assert _kernel_p(A, A0, f, law, p0) == pytest.approx(p, rel=1e-12, abs=1e-9 * f)
    # Olufsen's law has no area above p0 + f (its asymptote), the sqrt law none below p0 - f (A = 0)
    assert wall.area_from_pressure(p0 + (1.01 * f if law < 0 else -1.01 * f), A0, f, law, p0) == -1.0


@pytest.mark.parametrize("law", [-1, +1])
def test_kernel_wave_speed_and_dp_dA_are_those_of_the_law(law):
    """c^2 = (A/rho) dp/dA and dp/dA = rho c^2 / A, dp/dA by central differences of the literature law;
    the kernels' three evaluations of c (from c0, from c0^2, from A and f) agree."""
    A0, f = 0.08, 2.0e6
    c0 = float(wall.wave_speed0(f, RHO))
    assert c0 == pytest.approx(math.sqrt(f / (2 * RHO)), rel=1e-15)
    for A in (0.05, 0.08, 0.12):
        h = 1e-6 * A
        dpdA = (_literature_p(A + h, A0, f, law) - _literature_p(A - h, A0, f, law)) / (2 * h)
        sl = wall.stretch_power(wall.stretch(A, 1.0 / A0), law)
        c = wall.wave_speed_of_stretch(sl, c0)
        c2 = wall.wave_speed_sq_of_stretch(sl, c0)
        assert c * c == pytest.approx(A / RHO * dpdA, rel=1e-8)
        assert c2 == pytest.approx(c * c, rel=1e-14)
        assert wall.wave_speed(A, A0, f, law, RHO) == pytest.approx(c, rel=1e-14)
        assert wall.pressure_slope(A, c2, RHO) == pytest.approx(dpdA, rel=1e-8)


@pytest.mark.parametrize("law", [-1, +1])
def test_kernel_riemann_phi_integrates_c_over_A(law):
    """Phi(A) = int_{A0}^{A} c/A dA, c from the literature law's dp/dA (Olufsen: f sqrt(A0) / (2 A^1.5);
    sqrt: f / (2 sqrt(A A0))); Phi inverts (area_from_phi) and W = u + Phi gives u back."""
    from scipy.integrate import quad

    A0, f = 0.08, 2.0e6
    c0 = float(wall.wave_speed0(f, RHO))

    def c_lit(a):
        dpdA = f * math.sqrt(A0) / (2 * a**1.5) if law < 0 else f / (2 * math.sqrt(a * A0))
        return math.sqrt(a / RHO * dpdA)

    for A in (0.04, 0.08, 0.13):
        sl = wall.stretch_power(wall.stretch(A, 1.0 / A0), law)
        phi = wall.riemann_phi_of_speed(wall.wave_speed_of_stretch(sl, c0), c0, law)
        assert phi == pytest.approx(quad(lambda a: c_lit(a) / a, A0, A)[0], rel=1e-10, abs=1e-9 * c0)
        assert wall.area_from_phi(phi, A0, f, law, RHO) == pytest.approx(A, rel=1e-12)


@pytest.mark.parametrize("law", [-1, +1])
def test_kernel_flux_derivative_is_c_squared(law):
    """dB/dA = (A/rho) dp/dA = c^2 (B(A0) = 0), so the momentum flux F = q^2/A + B has dF/dA = c^2 - u^2 and
    the flux Jacobian [[0, 1], [c^2 - u^2, 2u]] the eigenvalues u +- c (the characteristic speeds)."""
    A0, f = 0.08, 2.0e6
    assert _kernel_flux(A0, A0, f, law)[0] == 0.0
    q = 3.0
    for A in (0.05, 0.08, 0.12):
        h = 1e-6 * A
        dpdA = (_literature_p(A + h, A0, f, law) - _literature_p(A - h, A0, f, law)) / (2 * h)
        c2 = A / RHO * dpdA
        dBdA = (_kernel_flux(A + h, A0, f, law)[0] - _kernel_flux(A - h, A0, f, law)[0]) / (2 * h)
        assert dBdA == pytest.approx(c2, rel=1e-7)
        F = [q * q / a + _kernel_flux(a, A0, f, law)[0] for a in (A - h, A + h)]
        u = q / A
        dFdA = (F[1] - F[0]) / (2 * h)
        assert dFdA == pytest.approx(c2 - u * u, rel=1e-7)
        lam = np.sort(np.linalg.eigvals(np.array([[0.0, 1.0], [dFdA, 2 * u]])))
        np.testing.assert_allclose(lam, [u - math.sqrt(c2), u + math.sqrt(c2)], rtol=1e-7)


def _tapered(x):
    """A tapered vessel with a non-uniform wall and an arbitrary strained state along x [cm]:
    A0, A0', f, f', A."""
    A00, f00 = 0.1, 1.5e6
    A0, dA0 = A00 * (1 - 0.3 * x) ** 2, -0.6 * A00 * (1 - 0.3 * x)
    f, df = f00 * (1 + 0.4 * x), 0.4 * f00
    A = A0 * (1.15 + 0.05 * x)
    return A0, dA0, f, df, A


@pytest.mark.parametrize("law", [-1, +1])
def test_kernel_taper_source_is_the_conservative_form_remainder(law):
    """T = dB/dx - (A/rho) dp/dx with total x-derivatives of B(A(x), A0(x), f(x)) and p(A(x), A0(x), f(x))
    (central differences along a tapered vessel): the conservative form (2.17) then equals the
    non-conservative momentum balance. At rest (A = A0) T = 0 exactly (well-balanced)."""
    x, h = 0.7, 1e-5
    A0, dA0, f, df, A = _tapered(x)
    tap1, tap2 = wall.taper_coefficients(law, f, df, A0, dA0, RHO)
    B = [_kernel_flux(a, a0, ff, law)[0] for a0, _, ff, _, a in (_tapered(x - h), _tapered(x + h))]
    p = [_literature_p(a, a0, ff, law) for a0, _, ff, _, a in (_tapered(x - h), _tapered(x + h))]
    expected = (B[1] - B[0]) / (2 * h) - A / RHO * (p[1] - p[0]) / (2 * h)
    assert _kernel_flux(A, A0, f, law, tap1, tap2)[1] == pytest.approx(expected, rel=1e-6)
    assert _kernel_flux(A0, A0, f, law, tap1, tap2)[1] == 0.0


@pytest.mark.parametrize("law", [-1, +1])
def test_kernel_taper_slopes_of_p_and_phi_at_fixed_area(law):
    """dp/dx and dPhi/dx at fixed A (the outgoing invariant's source, solver/kernels.py) against central
    differences of the literature law and of Phi = int c/A dA along a tapered vessel."""
    x, h = 0.7, 1e-5
    A0, dA0, f, df, A = _tapered(x)
    a0r, fr = dA0 / A0, df / f

    def phi_at(xx):
        a0, _, ff, _, _ = _tapered(xx)
        c0 = math.sqrt(ff / (2 * RHO))
        c = c0 * (A / a0) ** (law / 4)  # c^2 = c0^2 (A/A0)^(L/2)
        return 4 * law * (c - c0)

    dpdx = (_literature_p(A, *_tapered(x + h)[0:3:2], law) - _literature_p(A, *_tapered(x - h)[0:3:2], law)) / (2 * h)
    sl = wall.stretch_power(wall.stretch(A, 1.0 / A0), law)
    assert wall.pressure_taper_slope(sl, f, law, a0r, fr) == pytest.approx(dpdx, rel=1e-7)
    c0 = float(wall.wave_speed0(f, RHO))
    c = wall.wave_speed_of_stretch(sl, c0)
    assert wall.phi_taper_slope(c, c0, law, a0r, fr) == pytest.approx((phi_at(x + h) - phi_at(x - h)) / (2 * h),
                                                                      rel=1e-7)


def test_pressure_flux_coefficients_per_point():
    f, A0, law = np.array([1.0e6, 2.0e6]), np.array([0.1, 0.2]), np.array([1, -1], dtype=np.int64)
    np.testing.assert_allclose(wall.pressure_flux_coefficients(f, A0, law, RHO),
                               [1.0e6 * 0.1 / (3 * RHO), 2.0e6 * 0.2 / RHO], rtol=1e-15)
