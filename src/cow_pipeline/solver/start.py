"""Initial state: the network's steady (mean-flow) solution plus a linear periodic estimate.

The network is reduced to a lumped model: each vessel a resistance R_v = rho int K_R(A0)/A0^2 dx in
series with an inertance L_v = rho int dx / A0 (vessel compliance neglected), stenoses as their
Young-Tsai loss, outlets by their impedance Z(w). The mean flow (w = 0, nonlinear stenosis loss by
Newton) and the first harmonics of the inflow (loss linearised about the mean) are solved on this
graph; their sum at t = 0 gives the starting pressures and flows, and each outlet's state (the
Windkessel capacitor pressure, a tree's relaxation terms) of the periodic state of the lumped model. Started this way, the slow Windkessel
modes (R2 C up to ~18 s in the thesis's PComm) are nearly at their periodic state at once.
"""

from __future__ import annotations

import math

import numpy as np



def _vessel_lumped(grid):
    """Per vessel: resistance, inertance and the stenosis coefficients (a, b, c) summed."""
    case = grid.case
    rho = grid.rho
    out = []
    for vi, v in enumerate(case.network.vessels):
        R = 0.0
        L = 0.0
        for sid in grid.seg_of_vessel[vi]:
            o, n = grid.off[sid], grid.nn[sid]
            A0 = grid.A0[o:o + n]
            kr = grid.krc[sid] + grid.krs[sid] * np.sqrt(A0)
            x = grid.x_node[o:o + n]
            R += rho * np.trapezoid(kr / A0**2, x)
            L += rho * np.trapezoid(1.0 / A0, x)
        a = b = c = 0.0
        for sid in grid.seg_of_vessel[vi]:
            for e in (2 * sid, 2 * sid + 1):
                la, lb, lc = grid.end_losses.get(e, (0.0, 0.0, 0.0))
                a, b, c = a + la, b + lb, c + lc
        out.append((R, L, a, b, c))
    return out


def _solve_graph(case, ctx, lumped, omega, q_bar, sources, nonlinear):
    """Solve the lumped graph at angular frequency omega. `sources`: node -> prescribed value
    (flow into the network for flow inlets, pressure for pressure nodes). Returns (P nodes, q vessels)."""
    nodes = case.network.nodes
    idx = {n: i for i, n in enumerate(nodes)}
    vessels = case.network.vessels
    nN, nV = len(nodes), len(vessels)
    dtype = complex if omega > 0 else float
    bmap = {b.node: b for b in case.boundaries}
    q = np.array(q_bar, dtype=float) if q_bar is not None else np.zeros(nV)
    for _ in range(100):
        M = np.zeros((nN + nV, nN + nV), dtype=dtype)
        rhs = np.zeros(nN + nV, dtype=dtype)
        for k, v in enumerate(vessels):
            R, L, a, b, c = lumped[k]
            if omega == 0:
                z = R + a + (2.0 * b * abs(q[k]) if nonlinear else 0.0)
                rhs[k] = -(b * q[k] * abs(q[k])) if nonlinear else 0.0
            else:
                z = R + a + 2.0 * b * abs(q[k]) + 1j * omega * (L + c)
            M[k, idx[v.from_node]] += 1.0
            M[k, idx[v.to_node]] -= 1.0
            M[k, nN + k] -= z
        for n, i in idx.items():
            row = nV + i
            for k, v in enumerate(vessels):  # net flow into node from its vessels
                if v.to_node == n:
                    M[row, nN + k] += 1.0
                if v.from_node == n:
                    M[row, nN + k] -= 1.0
            bnd = bmap.get(n)
            role = bnd.role if bnd is not None else None
            if role == "flow":
                rhs[row] = -sources.get(n, 0.0)
            elif role == "pressure":
                M[row, :] = 0.0
                M[row, i] = 1.0
                rhs[row] = sources.get(n, 0.0)
            elif role == "impedance":
                z = bnd.impedance(omega, ctx) if omega > 0 else bnd.mean_relation(ctx)[0]
                M[row, :] *= -z
                M[row, i] = 1.0
                rhs[row] = bnd.mean_relation(ctx)[1] if omega == 0 else 0.0
        x = np.linalg.solve(M, rhs)
        q_new = x[nN:].real if omega == 0 else q
        if omega > 0 or not nonlinear or np.max(np.abs(q_new - q)) <= 1e-12 * (1.0 + np.max(np.abs(q_new))):
            return x[:nN], x[nN:]
        q = q_new
    return x[:nN], x[nN:]


def lumped_harmonics(grid, n_harmonics: int):
    """The lumped network's periodic solution: [(omega_n, P_n nodes, q_n vessels)], n = 0..N, with
    p(t) = Re sum P_n exp(i omega_n t). n = 0 is the nonlinear mean-flow solution. Computed once per grid."""
    key = ("lumped_harmonics", n_harmonics)
    cached = getattr(grid, "_cache", {}).get(key)
    if cached is not None:
        return cached
    case = grid.case
    T = case.period_s
    lumped = _vessel_lumped(grid)
    ctx = grid.boundary_ctx
    prescribed = {b.node: b for b in case.boundaries if b.role != "impedance"}
    harm = {n: b.waveform.harmonics(n_harmonics) for n, b in prescribed.items()}
    P_bar, q_bar = _solve_graph(case, ctx, lumped, 0.0, None, {n: h[0].real for n, h in harm.items()}, True)
    out = [(0.0, P_bar.real.astype(complex), q_bar.real.astype(complex))]
    for n in range(1, n_harmonics + 1):
        w = 2.0 * math.pi * n / T
        Pn, qn = _solve_graph(case, ctx, lumped, w, q_bar.real, {m: h[n] for m, h in harm.items()}, False)
        out.append((w, Pn, qn))
    grid._cache = {**getattr(grid, "_cache", {}), key: out}
    return out


def pressure_range(grid, *, n_harmonics: int, n_samples: int = 128):
    """Per vessel (p_low, p_high, |q|_max) over a period, from the lumped network's periodic solution:
    the range the CFL bound must hold over (c grows with pressure for the sqrt law, falls for Olufsen's)."""
    case = grid.case
    idx = {n: i for i, n in enumerate(case.network.nodes)}
    t = np.arange(n_samples) * case.period_s / n_samples
    P_t = 0.0
    q_t = 0.0
    for w, Pn, qn in lumped_harmonics(grid, n_harmonics):
        e = np.exp(1j * w * t)[None, :]
        P_t = P_t + (Pn[:, None] * e).real
        q_t = q_t + (qn[:, None] * e).real
    out = []
    for vi, v in enumerate(case.network.vessels):
        pe = np.concatenate([P_t[idx[v.from_node]], P_t[idx[v.to_node]]])
        out.append((float(pe.min()), float(pe.max()), float(np.abs(q_t[vi]).max())))
    return out


def initial_state(grid, *, from_rest: bool, n_harmonics: int):
    """(A, Q, bstate, xprev) at t = 0."""
    case = grid.case
    nodes = case.network.nodes
    idx = {n: i for i, n in enumerate(nodes)}
    vessels = case.network.vessels
    A = grid.A0.copy()
    Q = np.zeros(grid.n_nodes_total)
    bstate = np.zeros((len(grid.boundaries), grid.n_bstate))
    xprev = np.zeros(2 * len(grid.segments))
    p0 = np.repeat(grid.seg_p0, grid.nn)
    if from_rest:  # p = p0, q = 0 (A = A0); outlet states at rest (Windkessel capacitors at p_out)
        return A, Q, bstate, xprev

    # every quantity at t = 0 is the sum of its harmonics' real parts
    ctx = grid.boundary_ctx
    P0 = np.zeros(len(nodes))
    q0 = np.zeros(len(vessels))
    omegas, outflow = [], {k: [] for k in range(len(grid.boundaries))}
    for w, Pn, qn in lumped_harmonics(grid, n_harmonics):
        P0 += Pn.real
        q0 += qn.real
        omegas.append(w)
        for k, bnd in enumerate(grid.boundaries):
            if bnd.role == "impedance":  # the outflow's harmonic from the node pressure's
                P = Pn[idx[bnd.node]]
                R, p_out = bnd.mean_relation(ctx)
                outflow[k].append((P.real - p_out) / R if w == 0.0 else P / bnd.impedance(w, ctx))
    lumped = _vessel_lumped(grid)
    # fill the vessels: pressure falls linearly along each vessel between its end pressures
    for vi, v in enumerate(vessels):
        R, L, a, b, c = lumped[vi]
        qv = q0[vi]
        p_from, p_to = P0[idx[v.from_node]], P0[idx[v.to_node]]
        ids = grid.seg_of_vessel[vi]
        # losses at the vessel ends and at interior cuts
        loss = lambda e: grid.end_losses.get(e, (0.0, 0.0, 0.0))  # noqa: E731
        dp_of = lambda e: loss(e)[0] * qv + loss(e)[1] * qv * abs(qv)  # noqa: E731
        p_start = p_from - dp_of(2 * ids[0])
        p_end = p_to + dp_of(2 * ids[-1] + 1)
        interior = [dp_of(2 * sid) for sid in ids[1:]]
        frict = p_start - p_end - sum(interior)
        drop_before = 0.0
        for j, sid in enumerate(ids):
            if j > 0:
                drop_before += interior[j - 1]
            o, n = grid.off[sid], grid.nn[sid]
            x = grid.x_node[o:o + n]
            p = p_start - drop_before - frict * x / v.length_cm
            s_l = 1.0 + (p - p0[o:o + n]) / (grid.seg_law[sid] * grid.f[o:o + n])
            s_l = np.maximum(s_l, 0.2)
            s = s_l if grid.seg_law[sid] > 0 else 1.0 / s_l
            A[o:o + n] = grid.A0[o:o + n] * s * s
            Q[o:o + n] = qv
            xprev[2 * sid] = -qv
            xprev[2 * sid + 1] = qv
    for k, bnd in enumerate(grid.boundaries):
        if bnd.role == "impedance":
            row = bnd.initial_state(outflow[k], omegas, ctx)
            bstate[k, :len(row)] = row
            bstate[k, 0] = xprev[grid.bend[k]]  # the outflow the vessel end starts with
    return A, Q, bstate, xprev
