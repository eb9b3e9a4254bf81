"""The network's steady (mean-flow) solution from the vessels' viscous resistances: the linear Kirchhoff
problem the cases stage uses to size automatic outlets (`outlets_auto: pressure_at: inlets`) and to tell
whether merging a short vessel would lose a pressure drop that matters (short_vessels.py).

Each vessel is its mean-flow resistance, the integral of the solver's friction rho K_R(A0) / A0^2 along it
at its reference area (physics/friction.py; thesis (2.7)-(2.9)); nodes conserve mass. Flow inlets inject
their mean flow; an outlet either draws a given flow or is its zero-frequency resistance to its outflow
pressure. Inertia and the nonlinear terms have no mean effect to first order, so this is the mean state
the 1-D solution oscillates about (the solver's own start, solver/start.py, adds the dynamic pressures).
"""

from __future__ import annotations

import math

import numpy as np

from .physics.boundary import BoundaryContext, FlowInlet, PressureBoundary
from .physics.friction import friction_coefficients


def vessel_resistance(v, blood, period_s: float, n: int = 33) -> float:
    """Mean-flow (viscous) resistance of a vessel at its reference area [dyn s/cm^5]: the integral of
    rho K_R(A0) / A0^2 along it, Simpson's rule on n points."""
    kr_const, kr_sqrt = friction_coefficients(v.friction, blood.nu_cm2_s, period_s)
    x = np.linspace(0.0, v.length_cm, n)
    A0 = math.pi * np.asarray(v.r0_cm(x), float) ** 2
    per_cm = blood.density_g_cm3 * (kr_const + kr_sqrt * np.sqrt(A0)) / A0**2
    h = v.length_cm / (n - 1)
    return float(h / 3.0 * (per_cm[0] + per_cm[-1] + 4.0 * per_cm[1:-1:2].sum() + 2.0 * per_cm[2:-1:2].sum()))


def _conductance_matrix(network, blood, period_s):
    nodes = list(network.nodes)
    idx = {n: i for i, n in enumerate(nodes)}
    G = np.zeros((len(nodes), len(nodes)))
    for v in network.vessels:
        g = 1.0 / vessel_resistance(v, blood, period_s)
        a, b = idx[v.from_node], idx[v.to_node]
        G[a, a] += g
        G[b, b] += g
        G[a, b] -= g
        G[b, a] -= g
    return nodes, idx, G


def pressures_with_outflows(network, inflow: dict, outflow: dict, *, blood, period_s: float) -> dict:
    """Node pressures [dyn/cm^2] with the mean flows given at every boundary (in at `inflow`'s nodes, out at
    `outflow`'s): defined up to a constant per separate system, returned as the least-norm solution."""
    nodes, idx, G = _conductance_matrix(network, blood, period_s)
    rhs = np.zeros(len(nodes))
    for n, q in inflow.items():
        rhs[idx[n]] += q
    for n, q in outflow.items():
        rhs[idx[n]] -= q
    p = np.linalg.lstsq(G, rhs, rcond=None)[0]
    return {n: float(p[idx[n]]) for n in nodes}


def outlet_mean_relation(b, ctx) -> tuple[float, float]:
    """(zero-frequency resistance, outflow pressure) of an impedance outlet; a structured tree's exact Z(0)
    (its relaxation fit is not needed for a mean)."""
    if hasattr(b, "exact_impedance"):
        return float(np.real(b.exact_impedance(np.array([0.0]), ctx)[0])), float(b.p_out_dyn_cm2)
    return b.mean_relation(ctx)


def pressures_with_boundaries(network, boundaries, *, blood, period_s: float) -> dict:
    """Node pressures [dyn/cm^2] of the steady state with the case's own boundaries: flow inlets inject
    their mean flow, pressure boundaries hold their mean pressure, impedance outlets are their
    zero-frequency resistance to their outflow pressure."""
    nodes, idx, G = _conductance_matrix(network, blood, period_s)
    ctx = BoundaryContext(rho_g_cm3=blood.density_g_cm3, mu_g_cm_s=blood.viscosity_g_cm_s, period_s=period_s)
    rhs = np.zeros(len(nodes))
    fixed = {}
    for b in boundaries:
        i = idx[b.node]
        if isinstance(b, FlowInlet):
            rhs[i] += b.mean_flow()
        elif isinstance(b, PressureBoundary):
            fixed[i] = b.mean_pressure()
        else:
            R, p_out = outlet_mean_relation(b, ctx)
            G[i, i] += 1.0 / R
            rhs[i] += p_out / R
    for i, p in fixed.items():
        G[i, :] = 0.0
        G[i, i] = 1.0
        rhs[i] = p
    p = np.linalg.lstsq(G, rhs, rcond=None)[0]
    return {n: float(p[idx[n]]) for n in nodes}
