"""Initial state: the network's mean state plus the linear periodic response about it.

The mean: the lumped network (each vessel a resistance R_v = rho int K_R(A)/A^2 dx at the area A of its
mean pressure, found as a fixed point; stenoses as their Young-Tsai loss, by Newton; outlets by their
resistance), in total pressures when the junctions conserve total pressure (a boundary's static pressure
is then its node's less rho u^2 / 2). The oscillation: the first harmonics of the inflow on the
transmission-line network linearised about that mean state (every grid cell with its own R', L' and
compliance C' = A / (rho c(A)^2), stenoses linearised about the mean flow, outlets by Z(w)). Their sum at
t = 0 gives the starting pressures and flows, and each outlet's state (the Windkessel capacitor pressure,
a tree's relaxation terms) of that periodic solution; the slow modes it leaves are corrected after the
first cycle (slow_modes.py). docs/solver.md has the cycles this takes on the benchmark networks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..physics import wall as wall_law
from .grid import Grid

MEAN_ITERATIONS = 20  # fixed-point iterations of the mean solution (resistance at the mean area)


def _vessel_lumped(grid, area):
    """Per vessel: resistance, inertance, the stenosis coefficients (a, b, c) summed, and the areas at
    x = 0 and x = L, at the given area of every grid node (the mean state's, or A0). (A vessel at
    240 mmHg, 1.8 times its reference area, has a third of its reference resistance.)"""
    case = grid.case
    rho = grid.rho
    out = []
    for vi, v in enumerate(case.network.vessels):
        R = 0.0
        L = 0.0
        ends = []
        for sid in grid.seg_of_vessel[vi]:
            o, n = grid.off[sid], grid.nn[sid]
            A = area[o:o + n]
            x = grid.x_node[o:o + n]
            R += np.trapezoid(grid.resistance_per_cm(A, sid), x)
            L += rho * np.trapezoid(1.0 / A, x)
            ends += [A[0], A[-1]]
        a = b = c = 0.0
        for sid in grid.seg_of_vessel[vi]:
            for e in (2 * sid, 2 * sid + 1):
                la, lb, lc = grid.end_losses.get(e, (0.0, 0.0, 0.0))
                a, b, c = a + la, b + lb, c + lc
        out.append((R, L, a, b, c, float(ends[0]), float(ends[-1])))
    return out


def _node_condition(M, rhs, row, i, bnd, omega, ctx, source, kinetic=(0.0, 0.0)):
    """Make row `row` (which holds node i's balance: the net flow into it from its vessels) the node's
    condition: a junction keeps the balance = 0; a flow inlet adds its flow; a prescribed pressure fixes
    P_i; an impedance outlet sets P_i = p_out + Z(omega) (net inflow) (p_out only in the mean; a pressure
    source's harmonic `source` at omega > 0, zero for an outlet).
    `kinetic` = (k, x~): node pressures are total pressures, so a boundary's static pressure is
    P_i - k x^2 (k = rho / (2 A_end^2), x the net inflow), linearised about x~ (mean solution only)."""
    k, xt = kinetic
    role = bnd.role if bnd is not None else None
    if role == "flow":
        rhs[row] = -source
    elif role == "pressure":
        M[row, :] *= -2.0 * k * xt
        M[row, i] = 1.0
        rhs[row] = source - k * xt * xt
    elif role == "impedance":
        R, p_out = bnd.mean_relation(ctx)
        M[row, :] *= -(bnd.impedance(omega, ctx) if omega > 0 else R + 2.0 * k * xt)
        M[row, i] = 1.0
        rhs[row] = p_out - k * xt * xt if omega == 0 else source


def _solve_graph(case, ctx, lumped, omega, q_bar, sources, nonlinear, total_pressure=False):
    """Solve the lumped graph at angular frequency omega. `sources`: node -> prescribed value
    (flow into the network for flow inlets, pressure for pressure nodes). Returns (P nodes, q vessels).
    With `total_pressure` (the mean solution when junctions conserve p + rho u^2 / 2) the node
    pressures are total pressures: along a vessel the total pressure falls by the friction and lesion
    losses only (the steady momentum balance; the Bernoulli term is in the total pressure), and a
    boundary's static pressure is its node's less rho u^2 / 2 at the vessel end. Without it, the mean
    static pressure also changes between a vessel's ends by the Bernoulli term rho q^2 / 2 (1 / A_L^2 -
    1 / A_0^2) (a tapered vessel's)."""
    nodes = case.network.nodes
    idx = {n: i for i, n in enumerate(nodes)}
    vessels = case.network.vessels
    nN, nV = len(nodes), len(vessels)
    dtype = complex if omega > 0 else float
    bmap = {b.node: b for b in case.boundaries}
    # a boundary node's one vessel end: (vessel, its area there, +1 if the vessel flows into the node)
    boundary_end = {}
    for k, v in enumerate(vessels):
        if v.to_node in bmap:
            boundary_end[v.to_node] = (k, lumped[k][6], 1.0)
        if v.from_node in bmap:
            boundary_end[v.from_node] = (k, lumped[k][5], -1.0)
    q = np.array(q_bar, dtype=float) if q_bar is not None else np.zeros(nV)
    for _ in range(100):
        M = np.zeros((nN + nV, nN + nV), dtype=dtype)
        rhs = np.zeros(nN + nV, dtype=dtype)
        for k, v in enumerate(vessels):
            R, L, a, b, c = lumped[k][:5]
            if omega == 0:
                z = R + a + (2.0 * b * abs(q[k]) if nonlinear else 0.0)
                rhs[k] = -(b * q[k] * abs(q[k])) if nonlinear else 0.0
                if nonlinear and not total_pressure:
                    # static node pressures: the Bernoulli change between the ends, kd q^2, linearised
                    kd = 0.5 * case.blood.density_g_cm3 * (1.0 / lumped[k][6] ** 2 - 1.0 / lumped[k][5] ** 2)
                    z += 2.0 * kd * q[k]
                    rhs[k] -= kd * q[k] ** 2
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
            kinetic = (0.0, 0.0)
            if total_pressure and omega == 0 and n in boundary_end:
                kv, a_end, sign = boundary_end[n]
                kinetic = (0.5 * case.blood.density_g_cm3 / a_end**2, sign * q[kv])
            _node_condition(M, rhs, row, i, bmap.get(n), omega, ctx, sources.get(n, 0.0), kinetic)
        x = np.linalg.solve(M, rhs)
        q_new = x[nN:].real if omega == 0 else q
        if omega > 0 or not nonlinear or np.max(np.abs(q_new - q)) <= 1e-12 * (1.0 + np.max(np.abs(q_new))):
            return x[:nN], x[nN:]
        q = q_new
    return x[:nN], x[nN:]


def _segment_cells(grid, sid, p_mean):
    """Per-cell (length, R', L', C') of a segment, linearised about the mean state: at each cell midpoint
    the area A of the mean pressure (p_mean per grid node), R' = rho K_R(A) / A^2, L' = rho / A and the
    compliance C' = dA/dp = A / (rho c(A)^2) of physics/wall.py's c. (Linearised about A0 instead, a
    vessel at 240 mmHg, stretched far from its reference, gets the wrong wave speed, and the start's waves
    then take cycles to leave.)"""
    o, n = grid.off[sid], grid.nn[sid]
    A0 = 0.5 * (grid.A0[o:o + n - 1] + grid.A0[o + 1:o + n])
    f = 0.5 * (grid.f[o:o + n - 1] + grid.f[o + 1:o + n])
    p = 0.5 * (p_mean[o:o + n - 1] + p_mean[o + 1:o + n])
    law = np.full(n - 1, grid.seg_law[sid], dtype=np.int64)
    A = wall_law.area_from_pressure_array(p, A0, f, law, grid.seg_p0[sid], min_stretch=0.2)
    c = wall_law.wave_speed_array(np.ascontiguousarray(A), np.ascontiguousarray(A0), np.ascontiguousarray(f), law,
                                  grid.rho)
    dx = np.diff(grid.x_node[o:o + n])
    return dx, grid.resistance_per_cm(A, sid), grid.rho / A, wall_law.compliance_per_length(A, c, grid.rho)


def _cell_matrices(cells, omega):
    """Two-port matrices (n, 2, 2) of the cells at angular frequency omega > 0."""
    dx, Rp, Lp, Cp = cells
    z = Rp + 1j * omega * Lp
    y = 1j * omega * Cp
    g = np.sqrt(z * y) * dx
    zc = np.sqrt(z / y)
    ch, sh = np.cosh(g), np.sinh(g)
    M = np.empty((dx.size, 2, 2), dtype=complex)
    M[:, 0, 0], M[:, 0, 1], M[:, 1, 0], M[:, 1, 1] = ch, zc * sh, sh / zc, ch
    return M


def _vessel_chain(grid, vi, omega, q_mean, cells):
    """[(matrix, node)] from the vessel's x = 0 to x = L: per segment its start loss, its cells and its end
    loss; `node` is the global grid node at the element's right end (None after an end loss, which ends at
    the junction). [P; Q] at the left of an element = matrix @ [P; Q] at its right (Q in the x direction)."""
    out = []
    for sid in grid.seg_of_vessel[vi]:
        o = grid.off[sid]

        def loss(e):
            la, lb, lc = grid.end_losses.get(e, (0.0, 0.0, 0.0))
            return np.array([[1.0, la + 2.0 * lb * abs(q_mean) + 1j * omega * lc], [0.0, 1.0]], dtype=complex)

        out.append((loss(2 * sid), o))
        out += [(M, o + k + 1) for k, M in enumerate(_cell_matrices(cells[sid], omega))]
        out.append((loss(2 * sid + 1), None))
    return out


def _solve_lines(grid, ctx, omega, q_bar, cells, sources):
    """The transmission-line network at omega > 0: (P at nodes, Q into each vessel, chains, end states)."""
    case = grid.case
    nodes = case.network.nodes
    idx = {n: i for i, n in enumerate(nodes)}
    vessels = case.network.vessels
    nN, nV = len(nodes), len(vessels)
    bmap = {b.node: b for b in case.boundaries}
    chains, T = [], []
    for vi in range(nV):
        chain = _vessel_chain(grid, vi, omega, q_bar[vi], cells)
        M = np.eye(2, dtype=complex)
        for Mk, _ in chain:
            M = M @ Mk
        chains.append(chain)
        T.append(M)
    # unknowns: node pressures, then per vessel the flow in at x = 0 and out at x = L
    n = nN + 2 * nV
    A = np.zeros((n, n), dtype=complex)
    rhs = np.zeros(n, dtype=complex)
    for k, v in enumerate(vessels):
        qi, qo = nN + 2 * k, nN + 2 * k + 1
        (a, b), (c, d) = T[k]
        A[2 * k, idx[v.from_node]] = 1.0  # P_from = a P_to + b q_out
        A[2 * k, idx[v.to_node]] -= a
        A[2 * k, qo] = -b
        A[2 * k + 1, qi] = 1.0  # q_in = c P_to + d q_out
        A[2 * k + 1, idx[v.to_node]] = -c
        A[2 * k + 1, qo] = -d
    for nd, i in idx.items():
        row = 2 * nV + i
        for k, v in enumerate(vessels):  # net flow into the node from its vessels
            if v.to_node == nd:
                A[row, nN + 2 * k + 1] += 1.0
            if v.from_node == nd:
                A[row, nN + 2 * k] -= 1.0
        _node_condition(A, rhs, row, i, bmap.get(nd), omega, ctx, sources.get(nd, 0.0))
    x = np.linalg.solve(A, rhs)
    P = x[:nN]
    ends = [(P[idx[v.to_node]], x[nN + 2 * k + 1]) for k, v in enumerate(vessels)]
    return P, x[nN:][0::2], chains, ends


def mean_node_pressure(grid, P_nodes, q_vessels, area, *, total: bool) -> np.ndarray:
    """The mean static pressure at every grid node [dyn/cm^2] from the mean solution (network node
    pressures, vessel flows), at the grid's `area` per node: the steady momentum balance along each vessel.
    Its friction drop is shared along it as the resistance int rho K_R(A) / A^2 dx is (not linearly in x:
    on the thesis's tapered vessel, r 0.4 to 0.25 cm, a linear share put the middle 3.8 mmHg off), less
    the stenoses' losses at the vessel's ends and interior cuts; the static pressure is the total less
    rho (q / A)^2 / 2 at each node. With `total` the node pressures are total pressures; else static ones,
    and the Bernoulli change between the vessel's ends is part of the drop (_solve_graph)."""
    idx = {n: i for i, n in enumerate(grid.case.network.nodes)}
    out = np.zeros(grid.n_nodes_total)
    for vi, v in enumerate(grid.case.network.vessels):
        qv = q_vessels[vi]
        ids = grid.seg_of_vessel[vi]

        def dp_of(e):
            la, lb, _ = grid.end_losses.get(e, (0.0, 0.0, 0.0))
            return la * qv + lb * qv * abs(qv)

        kinetic = {sid: 0.5 * grid.rho * (qv / area[grid.off[sid]:grid.off[sid] + grid.nn[sid]]) ** 2 for sid in ids}
        p_start = P_nodes[idx[v.from_node]] - dp_of(2 * ids[0])
        p_end = P_nodes[idx[v.to_node]] + dp_of(2 * ids[-1] + 1)
        if not total:  # static end pressures: to total ones
            p_start, p_end = p_start + kinetic[ids[0]][0], p_end + kinetic[ids[-1]][-1]
        interior = [dp_of(2 * sid) for sid in ids[1:]]
        frict = p_start - p_end - sum(interior)
        # the resistance from x = 0 to each node, over the vessel's segments in order
        share = []
        before = 0.0
        for sid in ids:
            o, n = grid.off[sid], grid.nn[sid]
            r = grid.resistance_per_cm(area[o:o + n], sid)
            cum = before + np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(grid.x_node[o:o + n]))])
            share.append(cum)
            before = cum[-1]
        drop_before = 0.0
        for j, sid in enumerate(ids):
            if j > 0:
                drop_before += interior[j - 1]
            o, n = grid.off[sid], grid.nn[sid]
            frac = share[j] / before if before > 0 else grid.x_node[o:o + n] / v.length_cm  # inviscid: linear
            out[o:o + n] = p_start - drop_before - frict * frac - kinetic[sid]
    return out


def _mean_solution(grid, ctx, sources, total):
    """(p_mean per grid node, P per network node, q per vessel) of the mean flow: the fixed point of the
    lumped solve with each vessel's resistance at its mean area, which depends on the mean pressures (a
    few iterations). With `total`, the node pressures are total pressures (_solve_graph)."""
    case = grid.case
    p_mean = q_bar = None
    area = grid.A0
    for _ in range(MEAN_ITERATIONS):
        lumped = _vessel_lumped(grid, area)
        P_bar, q_bar = _solve_graph(case, ctx, lumped, 0.0, q_bar, sources, True, total_pressure=total)
        P_bar, q_bar = P_bar.real, q_bar.real
        p_new = mean_node_pressure(grid, P_bar, q_bar, area, total=total)
        done = p_mean is not None and np.max(np.abs(p_new - p_mean)) <= 1e-6 * (1.0 + np.max(np.abs(p_new)))
        p_mean = p_new
        area = grid.area_at(p_mean)
        if done:
            break
    return p_mean, P_bar, q_bar


@dataclass(frozen=True)
class MeanFlow:
    """A case's mean state as the solver starts from it (`_mean_solution`): the one mean-flow model of the
    pipeline. The cases stage sizes outlets on it (boundaries/), the short-vessel fit asks it for the
    pressure drops merging would lose, the calibration's linear model starts from it."""

    q_ml_s: dict  # vessel name -> mean flow in its from -> to direction [ml/s]
    p_node: dict  # network node -> mean pressure [dyn/cm^2]: total where the junctions conserve it, else static
    p_end: dict  # boundary node -> the mean static pressure at its vessel end [dyn/cm^2]


def mean_flow(case) -> MeanFlow:
    """The mean flow of `case` (its grid, its solver settings, its boundaries' mean relations): the fixed
    point `_mean_solution` that the periodic start linearises about, without the harmonics."""
    grid = Grid(case)
    n_h = case.solver.start_harmonics  # the means as lumped_harmonics takes them, so the two agree exactly
    sources = {b.node: b.waveform.harmonics(n_h)[0].real for b in case.boundaries if hasattr(b, "waveform")}
    p_grid, P_bar, q_bar = _mean_solution(grid, grid.boundary_ctx, sources, case.solver.junction_pressure == "total")
    nodes = case.network.nodes
    ends = {b.node: float(p_grid[grid.end_node_index(grid.bend[k])]) for k, b in enumerate(grid.boundaries)}
    return MeanFlow(q_ml_s={v.name: float(q) for v, q in zip(case.network.vessels, q_bar)},
                    p_node={n: float(P_bar[i]) for i, n in enumerate(nodes)}, p_end=ends)


def _walk_chains(grid, along):
    """[(omega_n, P at every grid node, Q at every grid node)] from the line solutions, walking each
    vessel's chain back from the state at its x = L end."""
    out = []
    NT = grid.n_nodes_total
    for w, chains, ends in along:
        P = np.zeros(NT, dtype=complex)
        Q = np.zeros(NT, dtype=complex)
        for chain, (p_end, q_end) in zip(chains, ends):
            state = np.array([p_end, q_end], dtype=complex)
            for M, node in reversed(chain):
                if node is not None:
                    P[node], Q[node] = state
                state = M @ state
        out.append((w, P, Q))
    return out


def lumped_harmonics(grid, n_harmonics: int):
    """The network's periodic solution: [(omega_n, P_n nodes, q_n into each vessel)], n = 0..N, with
    p(t) = Re sum P_n exp(i omega_n t). n = 0 is the nonlinear mean-flow solution of the lumped network,
    n >= 1 the transmission-line network's response; `node_harmonics` has p and q at every grid node.
    Computed once per grid."""
    key = ("harmonics", n_harmonics)
    cached = getattr(grid, "_cache", {}).get(key)
    if cached is not None:
        return cached[0]
    case = grid.case
    T = case.period_s
    ctx = grid.boundary_ctx
    # prescribed flows and pressures, and the pressure sources' pressures (physics/boundary.py)
    prescribed = {b.node: b for b in case.boundaries if hasattr(b, "waveform")}
    harm = {n: b.waveform.harmonics(n_harmonics) for n, b in prescribed.items()}
    # the mean flow, then its harmonics on the transmission lines linearised about it
    p_mean, P_bar, q_bar = _mean_solution(grid, ctx, {n: h[0].real for n, h in harm.items()},
                                          case.solver.junction_pressure == "total")
    out = [(0.0, P_bar.astype(complex), q_bar.astype(complex))]
    cells = [_segment_cells(grid, sid, p_mean) for sid in range(len(grid.segments))]  # the same at every omega
    along = []
    for n in range(1, n_harmonics + 1):
        w = 2.0 * math.pi * n / T
        Pn, qn, chains, ends = _solve_lines(grid, ctx, w, q_bar, cells, {m: h[n] for m, h in harm.items()})
        out.append((w, Pn, qn))
        along.append((w, chains, ends))
    grid._cache = {**getattr(grid, "_cache", {}), key: (out, along), ("mean", n_harmonics): p_mean}
    return out


def mean_state(grid, n_harmonics: int) -> tuple[np.ndarray, np.ndarray]:
    """The mean state the start linearises about: the mean flow of each vessel [ml/s] and the mean
    pressure at every grid node [dyn/cm^2]."""
    _, _, q_mean = lumped_harmonics(grid, n_harmonics)[0]
    return q_mean.real, grid._cache[("mean", n_harmonics)]


def node_harmonics(grid, n_harmonics: int):
    """[(omega_n, P at every grid node, Q at every grid node)] for n >= 1 (Q in each vessel's x direction),
    walking each vessel's chain back from the state at its x = L end."""
    lumped_harmonics(grid, n_harmonics)
    _, along = grid._cache[("harmonics", n_harmonics)]
    return _walk_chains(grid, along)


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
    if from_rest:  # p = p0, q = 0 (A = A0); outlet states at rest (Windkessel capacitors at p_out)
        return A, Q, bstate, xprev

    # every quantity at t = 0 is the sum of its harmonics' real parts
    ctx = grid.boundary_ctx
    harmonics = lumped_harmonics(grid, n_harmonics)
    q0, p_bar = mean_state(grid, n_harmonics)
    omegas, outflow = [], {k: [] for k in range(len(grid.boundaries))}
    for w, Pn, qn in harmonics:
        omegas.append(w)
        for k, bnd in enumerate(grid.boundaries):
            if bnd.role == "impedance":  # the outflow's harmonic from the pressure's (mean: the static one)
                R, p_out = bnd.mean_relation(ctx)
                outflow[k].append((p_bar[grid.end_node_index(grid.bend[k])] - p_out) / R if w == 0.0
                                  else Pn[idx[bnd.node]] / bnd.impedance(w, ctx))
    # the oscillating part at every grid node, from the transmission lines
    p_osc = np.zeros(grid.n_nodes_total)
    q_osc = np.zeros(grid.n_nodes_total)
    for w, Pn, Qn in node_harmonics(grid, n_harmonics):
        p_osc += Pn.real
        q_osc += Qn.real
    # the mean part (mean_state) plus the oscillating part
    A = grid.area_at(p_bar + p_osc)
    for vi, v in enumerate(vessels):
        for sid in grid.seg_of_vessel[vi]:
            o, n = grid.off[sid], grid.nn[sid]
            Q[o:o + n] = q0[vi] + q_osc[o:o + n]
            xprev[2 * sid] = -Q[o]
            xprev[2 * sid + 1] = Q[o + n - 1]
    for k, bnd in enumerate(grid.boundaries):
        if bnd.role == "impedance":
            row = bnd.initial_state(outflow[k], omegas, ctx)
            bstate[k, :len(row)] = row
            bstate[k, 0] = xprev[grid.bend[k]]  # the outflow the vessel end starts with
    return A, Q, bstate, xprev
