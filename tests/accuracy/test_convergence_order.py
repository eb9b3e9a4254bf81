"""Observed order of convergence of the solver under grid and time-step refinement (issue 2).

Two-step Lax-Wendroff with second-order boundary and junction closures should converge at order 2
on smooth problems. Each case is run on five grids, dz = 0.8, 0.4, 0.2, 0.1, 0.05 cm, with the
time step halved with dz (fixed Courant number, about 0.46 on the coarsest grid) and samples at
the same times (store_dt a whole number of steps on every grid). With e_k = max over probes and
samples of |u_k - u_{k+1}| (u = p or q, grid k against the next finer one), the observed order is
p_k = log2(e_k / e_{k+1}) (Richardson: the differences fall by 2^p per halving when the error is
C h^p). The finest pair must give 1.8 <= p <= 2.3 for pressure and flow.

Smooth problems:
* a tapered vessel (exponential taper 0.5 -> 0.35 cm, Olufsen-fit stiffness so that both A0 and f
  vary along it and both taper source terms act), a three-element Windkessel outlet and
  - a prescribed inlet pressure p = P (1 - cos wt)^2, started from rest (p, dp/dt, d2p/dt2, d3p/dt3
    all zero at t = 0: the start is compatible with the initial state), one period; or
  - a prescribed inflow 8 + 3 sin(wt) ml/s started from the steady solution, four periods (the
    start is not exactly compatible; the kinks it launches leave through the near-matched
    Windkessel and are damped, so the fourth period is smooth);
  for both wall laws ('olufsen', 'sqrt');
* a bifurcation (parent and two daughters, one daughter drawn from its outlet to the junction so
  that both directions meet at the node) with Windkessel outlets, flow inlet, four periods.
"""

from __future__ import annotations

import numpy as np
import pytest

from cow_pipeline.case import Case
from cow_pipeline.solver import simulate

T = 0.4  # period [s]
N_STORE = 80  # samples per period
DZ = [0.8, 0.4, 0.2, 0.1, 0.05, 0.025]  # cm
STEPS_PER_SAMPLE = [10 * 2**k for k in range(len(DZ))]  # dt = T / (N_STORE * steps)
N_GRIDS_VESSEL = 5  # the tapered vessel is asymptotic from dz = 0.2 cm on
# The bifurcation needs the sixth grid: on 0.8 ... 0.05 cm the largest difference in q switches
# between daughters (orders 2.49, 2.04, 2.51 in q); with dz = 0.025 every vessel gives 2.00.
N_GRIDS_BIFURCATION = 6


def _solver(k, start, cycles):
    return {"dz_cm": DZ[k], "dt_s": T / (N_STORE * STEPS_PER_SAMPLE[k]), "start": start,
            "min_cycles": cycles, "max_cycles": cycles, "store_dt_s": T / N_STORE, "probe_spacing_cm": 2.0}


def _windkessel(node, R1=2000.0, R2=10000.0, C=1e-5):
    return {"kind": "windkessel3", "node": node, "R1_dyn_s_cm5": R1, "R2_dyn_s_cm5": R2, "C_cm5_dyn": C}


def tapered_vessel_case(k, law, inlet):
    if inlet == "pressure_from_rest":
        P = 4000.0  # p = P (1 - cos wt)^2 = P (1.5 - 2 cos wt + 0.5 cos 2wt), peak 16000 dyn/cm^2
        bc_in = {"kind": "pressure", "node": "in",
                 "waveform": {"kind": "fourier", "period_s": T, "a": [1.5 * P, -2.0 * P, 0.5 * P], "b": [0.0, 0.0]}}
        start, cycles = "rest", 1
    else:
        bc_in = {"kind": "flow", "node": "in",
                 "waveform": {"kind": "fourier", "period_s": T, "a": [8.0, 0.0], "b": [3.0]}}
        start, cycles = "steady", 4
    return Case.from_dict({
        "format": "cow_pipeline.case/1", "name": f"convergence-{law}-{inlet}-{k}",
        "blood": {"density_g_cm3": 1.06, "viscosity_g_cm_s": 0.04},
        "wall": {"law": law},
        "friction": {"profile": "power_law", "gamma": 9},
        "vessels": [{"name": "v", "from": "in", "to": "out", "length_cm": 16.0, "r_proximal_cm": 0.5,
                     "r_distal_cm": 0.35}],
        "boundaries": [bc_in, _windkessel("out")],
        "solver": _solver(k, start, cycles),
    })


def bifurcation_case(k, law):
    wall = {"law": law}
    return Case.from_dict({
        "format": "cow_pipeline.case/1", "name": f"convergence-bifurcation-{law}-{k}",
        "blood": {"density_g_cm3": 1.06, "viscosity_g_cm_s": 0.04},
        "wall": wall,
        "friction": {"profile": "power_law", "gamma": 9},
        "vessels": [
            {"name": "p", "from": "in", "to": "J", "length_cm": 12.0, "r_proximal_cm": 0.5, "r_distal_cm": 0.45},
            {"name": "d1", "from": "J", "to": "o1", "length_cm": 8.0, "r_proximal_cm": 0.35, "r_distal_cm": 0.3},
            # drawn from its outlet towards the junction: x = 0 at o2
            {"name": "d2", "from": "o2", "to": "J", "length_cm": 10.0, "r_proximal_cm": 0.25, "r_distal_cm": 0.3},
        ],
        "boundaries": [
            {"kind": "flow", "node": "in", "waveform": {"kind": "fourier", "period_s": T, "a": [8.0, 0.0], "b": [3.0]}},
            _windkessel("o1", R1=3000.0, R2=15000.0, C=5e-6),
            _windkessel("o2", R1=6000.0, R2=25000.0, C=3e-6),
        ],
        "solver": _solver(k, "steady", 4),
    })


def observed_orders(results):
    """Orders log2(e_k / e_{k+1}) from the differences of successive grids, for p and q."""
    out = {}
    for key in ("probe_p", "probe_q"):
        e = [float(np.max(np.abs(getattr(a, key) - getattr(b, key)))) for a, b in zip(results[:-1], results[1:])]
        out[key] = (e, [float(np.log2(e[i] / e[i + 1])) for i in range(len(e) - 1)])
    return out


def _check(results, label):
    # the grids must sample the same probes at the same times
    for r in results[1:]:
        assert r.probe_vessel == results[0].probe_vessel and list(r.probe_x_cm) == list(results[0].probe_x_cm)
        np.testing.assert_allclose(r.t_s, results[0].t_s, rtol=0, atol=1e-12)
    orders = observed_orders(results)
    for key, (e, p) in orders.items():
        print(f"{label} {key}: successive differences {['%.3g' % x for x in e]}, orders {['%.3f' % x for x in p]}")
    return {key: p[-1] for key, (e, p) in orders.items()}


@pytest.mark.parametrize("inlet", ["pressure_from_rest", "flow_from_steady"])
@pytest.mark.parametrize("law", ["olufsen", "sqrt"])
def test_order_tapered_vessel(law, inlet):
    results = [simulate(tapered_vessel_case(k, law, inlet), store_fields=False) for k in range(N_GRIDS_VESSEL)]
    for key, order in _check(results, f"tapered vessel, {law}, {inlet}").items():
        assert 1.8 <= order <= 2.3, f"observed order of {key} on the finest pair is {order:.3f}"


@pytest.mark.parametrize("law", ["olufsen", "sqrt"])
def test_order_bifurcation(law):
    results = [simulate(bifurcation_case(k, law), store_fields=False) for k in range(N_GRIDS_BIFURCATION)]
    for key, order in _check(results, f"bifurcation, {law}").items():
        assert 1.8 <= order <= 2.3, f"observed order of {key} on the finest pair is {order:.3f}"
