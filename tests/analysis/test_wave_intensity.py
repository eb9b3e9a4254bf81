"""Wave intensity analysis against known answers (issue 6).

Simulated cases: a long uniform tube (constant E h, so c0 = sqrt(f / (2 rho)) with f = (4/3) E h / r0 is
known from the inputs alone, tests/accuracy/_theory.py), a smooth Gaussian flow pulse at the inlet and,
at the far end, either the matched resistance rho c0 / A0 (no linear reflection), a closed end (a
a resistance 1000 times the characteristic impedance: reflection coefficient +0.998) or an open end (prescribed pressure: -1).
Viscosity is 1e-6 g/(cm s), so friction plays no part. Probes are recorded at every solver step.
"""

from __future__ import annotations

import numpy as np
import pytest

from cow_pipeline.analysis.wave_intensity import separate, site_wave_intensity, wave_summary
from cow_pipeline.case import Case
from cow_pipeline.solver import simulate

from ..accuracy._theory import f_constant_Eh, wave_speed

RHO, MU, E, H, R0 = 1.06, 1e-6, 4e6, 0.05, 0.3
L = 60.0  # cm
T = 0.4  # s: the pulse and its first reflection pass within one period
C0 = float(wave_speed(f_constant_Eh(E, H, R0), RHO))
A0 = np.pi * R0**2


def pulse(t0=0.03, tau=0.008, q=0.02, n=4001):
    """A Gaussian flow pulse, u/c0 ~ 1e-4: linear. (At q = 2 ml/s, u/c0 ~ 1 %, the compression front steepens
    on its way to a closed end and back, arriving 1.3 ms early and 1.3 times steeper at the inlet.)"""
    t = np.linspace(0.0, T, n)
    return {"kind": "table", "period_s": T, "t_s": t.tolist(), "q_ml_s": (q * np.exp(-((t - t0) / tau) ** 2)).tolist()}


def tube(end: str, *, dt_s=None) -> Case:
    outlet = {"matched": {"kind": "resistance", "node": "out", "R_dyn_s_cm5": RHO * C0 / A0},
              "closed": {"kind": "resistance", "node": "out", "R_dyn_s_cm5": 1e3 * RHO * C0 / A0},
              "open": {"kind": "pressure", "node": "out", "p_dyn_cm2": 0.0}}[end]
    solver = {"dz_cm": 0.1, "start": "rest", "min_cycles": 1, "max_cycles": 1, "probe_sampling": "step",
              "probe_spacing_cm": 10.0, "store_dt_s": 1e-3}
    if dt_s is not None:
        solver["dt_s"] = dt_s
    return Case.from_dict({
        "format": "cow_pipeline.case/1", "name": f"wia-{end}",
        "blood": {"density_g_cm3": RHO, "viscosity_g_cm_s": MU},
        "wall": {"law": "sqrt", "stiffness": "constant_Eh", "E_dyn_cm2": E, "h_cm": H},
        "friction": {"profile": "power_law", "gamma": 9},
        "vessels": [{"name": "v", "from": "in", "to": "out", "length_cm": L, "r_proximal_cm": R0}],
        "boundaries": [{"kind": "flow", "node": "in", "waveform": pulse()}, outlet],
        "solver": solver,
    })


def wia_at(result, case, x_cm):
    k = result.probe_index("v", x_cm)
    return site_wave_intensity(case.network.vessel("v"), x_cm, result.probe_p[k], result.probe_q[k],
                               result.probe_a[k], RHO, float(result.t_s[1] - result.t_s[0]))


@pytest.fixture(scope="module")
def runs():
    out = {}
    for end in ("matched", "closed", "open"):
        case = tube(end)
        out[end] = (case, simulate(case, store_fields=False))
    return out


def test_no_backward_wave_at_a_matched_outlet(runs):
    case, r = runs["matched"]
    for x in (10.0, 30.0, 50.0):
        wi = wia_at(r, case, x)
        ratio = np.max(np.abs(wi.dI_bw)) / np.max(wi.dI_fw)
        print(f"x = {x} cm: max |dI-| / max dI+ = {ratio:.2e}")
        assert ratio < 0.01


def test_sum_of_squares_wave_speed_matches_the_model_without_reflections(runs):
    case, r = runs["matched"]
    wi = wia_at(r, case, 30.0)
    print(f"c0 = {C0:.2f} cm/s, model c(A) mean {np.mean(wi.c_cm_s):.2f}, sum of squares {wi.c_ss_cm_s:.2f}")
    assert np.mean(wi.c_cm_s) == pytest.approx(C0, rel=1e-3)
    assert wi.c_ss_cm_s == pytest.approx(np.mean(wi.c_cm_s), rel=0.10)


def first_peak(wi, wave, t_from, t_to):
    """(time, value) of the largest |dI/dt^2| of `wave` within [t_from, t_to)."""
    s = wi.wave_series(wave) * wi.per_dt2
    win = (wi.t_s >= t_from) & (wi.t_s < t_to)
    k = int(np.argmax(np.abs(np.where(win, s, 0.0))))
    return float(wi.t_s[k]), float(s[k])


@pytest.mark.parametrize("end,reflected", [("closed", "BCW"), ("open", "BEW")])
def test_reflection_arrives_at_2L_over_c0_with_its_type(runs, end, reflected):
    """At the inlet, the compression front of the pulse leaves as FCW; its reflection returns 2L/c0 later
    as a compression (closed end) or an expansion (open end), with the incident energy (|R| = 1)."""
    case, r = runs[end]
    wi = wia_at(r, case, 0.0)
    t_trip = 2 * L / C0
    t_inc, fcw = first_peak(wi, "FCW", 0.0, 0.5 * t_trip)
    t_ref, ref = first_peak(wi, reflected, 0.5 * t_trip, 1.5 * t_trip)
    other = "BEW" if reflected == "BCW" else "BCW"
    _, wrong = first_peak(wi, other, t_ref - 0.01, t_ref + 0.001)  # before the tail of the pulse arrives
    print(f"{end}: {reflected} {t_ref - t_inc:.5f} s after the FCW; 2L/c0 = {t_trip:.5f} s; dt = {wi.dt_s:.2e} s; "
          f"peaks FCW {fcw:.4g}, {reflected} {ref:.4g}, {other} near it {wrong:.3g} W/m^2/s^2")
    assert abs((t_ref - t_inc) - t_trip) <= wi.dt_s
    assert abs(ref) == pytest.approx(fcw, rel=0.05)
    assert abs(wrong) < 0.01 * fcw


def test_net_intensity_is_the_sum_of_the_separated_ones(runs):
    case, r = runs["closed"]
    for x in (0.0, 30.0, 60.0):
        wi = wia_at(r, case, x)
        np.testing.assert_allclose(wi.dI, wi.dI_fw + wi.dI_bw, rtol=1e-12, atol=1e-12 * np.max(np.abs(wi.dI)))


def test_synthetic_forward_compression_wave_is_FCW_only():
    # a forward wave obeys the water-hammer relation dP = rho c dU; a rising pressure is a compression
    rho, c, dt = 1.06, 600.0, 1e-4
    t = np.arange(0, 0.2, dt)
    p = 80 * 1333.22 + 2000.0 * (1 + np.tanh((t - 0.1) / 0.01))
    u = (p - p[0]) / (rho * c)
    s = wave_summary(separate(p, u, c, rho, dt))
    fcw = s["FCW"]
    assert fcw["peak_W_m2"] > 0 and fcw["energy_J_m2_s2"] > 0
    assert fcw["t_peak_s"] == pytest.approx(0.1, abs=dt)  # the steepest point of the front
    for w in ("FEW", "BCW", "BEW"):  # zero, up to the rounding of dP - rho c dU
        assert abs(s[w]["energy_J_m2_s2"]) < 1e-12 * fcw["energy_J_m2_s2"]
        assert abs(s[w]["peak_W_m2"]) < 1e-12 * fcw["peak_W_m2"]


def test_halving_the_sampling_interval():
    """dI/dt^2 is a property of the wave, dI of the sampling: halving dt keeps the first and divides the second
    by about 4."""
    case = tube("matched")
    coarse = simulate(case, store_fields=False)
    dt = float(coarse.t_s[1] - coarse.t_s[0])
    fine = simulate(tube("matched", dt_s=dt / 2), store_fields=False)
    sc, sf = (wave_summary(wia_at(r, case, 30.0)) for r in (coarse, fine))
    for w in ("FCW", "FEW"):
        ratio_rate = sf[w]["peak_W_m2_s2"] / sc[w]["peak_W_m2_s2"]
        ratio_di = sc[w]["peak_W_m2"] / sf[w]["peak_W_m2"]
        print(f"{w}: dI/dt^2 peak ratio {ratio_rate:.4f}, dI peak ratio coarse/fine {ratio_di:.3f}")
        assert ratio_rate == pytest.approx(1.0, abs=0.02)
        assert ratio_di == pytest.approx(4.0, rel=0.05)
