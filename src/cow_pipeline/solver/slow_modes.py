"""The network's slow modes, and the one correction after the first cycle that removes them.

Started from the linear periodic state (start.py), what is left of the transient after one cycle is
almost entirely the slowest mode of the network's compliance discharging through its resistances: on the
Alastruey circle of Willis every outlet's capacitor state changes by the same factor, 0.447 per cycle,
from the third cycle on, and so does the network's volume (tests/accuracy/test_slow_modes.py). The linear
start cannot remove it: it is driven by the nonlinear mean shift (the mean of p(A), convection, the
junctions' total pressure), which the linear network does not have.

The lumped RC model of the network (the slow dynamics have no inertance):

    C dP/dt = -G P                                                                  (S.1)

with P the pressures of the network nodes, of points along each vessel (a vessel is cut into pieces of
about PIECE_CM, at most MAX_PIECES: a long vessel's slow mode is not linear along it) and of every
relaxation element of an impedance outlet (the Windkessel capacitor: C = tau / R). Each piece holds the
compliance int A / (rho c(A)^2) dx at the mean state (half at each of its points) and the resistance
rho int K_R(A) / A^2 dx plus the linear part (a + 2 b |q|) of a stenosis loss inside it. An outlet's
elements slower than FAST_ELEMENT x T are capacitors (1 / R_m across each); the faster ones follow their
flow (y = R_m x) and add R_m to the series resistance R_inf that joins the outlet node to the slow ones.
Flow inlets add nothing; prescribed-pressure nodes hold P = 0.
G v = mu C v (symmetric, C > 0) gives modes v_j, C-orthonormal, decaying by lambda_j = exp(-mu_j T) a
cycle. If the first cycle changed the stored volumes by dV (vessels: dA dx to the nearest point;
elements: C dy), mode j holds a_j = v_j' dV of that change and, decaying geometrically, still has
a_j lambda_j / (1 - lambda_j) to go; that remainder is added to the state once, after the first cycle
(pressures along each vessel shifted linearly between its points' shifts, flows by the pieces' and the
points' currents, the elements' states y shifted). Modes faster than `MIN_LAMBDA` a cycle are left alone:
they are gone by the next cycle anyway.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..physics import wall as wall_law

MIN_LAMBDA = 0.05  # modes that decay faster than this per cycle are not corrected
FAST_ELEMENT = 0.2  # an outlet element with tau < this x the period follows its flow: y = R x
PIECE_CM = 2.0  # target length of a vessel piece in the lumped model
MAX_PIECES = 8


@dataclass(frozen=True)
class VesselPieces:
    """A vessel in the lumped model: K pieces between K + 1 points."""

    x_cm: np.ndarray  # (K + 1,) positions of the points along the vessel, 0 .. L
    state: tuple  # (K + 1,) state row of each point, None at a prescribed-pressure end
    R: np.ndarray  # (K,) resistance of each piece [dyn s/cm^5]
    C: np.ndarray  # (K,) compliance of each piece [cm^5/dyn]


@dataclass(frozen=True)
class SlowModes:
    """Modes of (S.1) slower than MIN_LAMBDA per cycle: `vectors` (n_states, n_modes), C-orthonormal;
    `lam` the decay per cycle and `mu` the rate [1/s], lam = exp(-mu T); the states: `vessels` (each
    vessel's points) and `element_state` ((boundary k, element m) -> row) with `element_C` [cm^5/dyn]."""

    vectors: np.ndarray
    lam: np.ndarray
    mu: np.ndarray
    vessels: tuple
    element_state: dict
    element_C: np.ndarray
    fast_elements: dict  # (boundary k, element m) -> R_m of the elements that follow their flow


def _vessel_nodes(grid, vi):
    """The vessel's grid nodes in x order (segments concatenated): (global indices, x [cm])."""
    idx = np.concatenate([np.arange(grid.off[s], grid.off[s] + grid.nn[s]) for s in grid.seg_of_vessel[vi]])
    return idx, grid.x_node[idx]


def _cumulative(x, y):
    """int_0^x y dx at every x (trapezoidal; repeated x at a segment cut adds nothing)."""
    return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(x))])


def _pieces(grid, vi, q_mean, p_mean, state_of, next_row) -> tuple[VesselPieces, int]:
    v = grid.case.network.vessels[vi]
    idx, x = _vessel_nodes(grid, vi)
    seg = np.repeat(np.arange(len(grid.segments)), grid.nn)[idx]
    A_all = grid.area_at(p_mean)
    A, c = A_all[idx], grid.wave_speed_at(A_all)[idx]
    kr = grid.krc[seg] + grid.krs[seg] * np.sqrt(A)
    K = int(min(MAX_PIECES, max(1, round(v.length_cm / PIECE_CM))))
    xs = np.linspace(0.0, v.length_cm, K + 1)
    C = np.diff(np.interp(xs, x, _cumulative(x, A / (grid.rho * c**2))))
    R = np.diff(np.interp(xs, x, _cumulative(x, grid.rho * kr / A**2)))
    for sid in grid.seg_of_vessel[vi]:  # stenosis losses, linearised about the mean flow, where they are
        for e, xe in ((2 * sid, grid.segments[sid].x0_cm), (2 * sid + 1, grid.segments[sid].x1_cm)):
            la, lb, _ = grid.end_losses.get(e, (0.0, 0.0, 0.0))
            R[min(int(np.searchsorted(xs, xe, side="right")) - 1, K - 1)] += la + 2.0 * lb * abs(q_mean)
    rows = [state_of(v.from_node)]
    for _ in range(K - 1):
        rows.append(next_row)
        next_row += 1
    rows.append(state_of(v.to_node))
    return VesselPieces(x_cm=xs, state=tuple(rows), R=np.maximum(R, 1e-12), C=C), next_row


def slow_modes(grid, q_mean, p_mean) -> SlowModes | None:
    """The modes of (S.1) slower than MIN_LAMBDA per cycle; None when there are none. `q_mean` per vessel
    [ml/s] and `p_mean` per grid node [dyn/cm^2]: the mean state (start.mean_state)."""
    case = grid.case
    roles = {b.node: b.role for b in case.boundaries}
    node_state = {n: i for i, n in enumerate([n for n in case.network.nodes if roles.get(n) != "pressure"])}
    next_row = len(node_state)
    vessels = []
    for vi in range(len(case.network.vessels)):
        vp, next_row = _pieces(grid, vi, q_mean[vi], p_mean, node_state.get, next_row)
        vessels.append(vp)
    # Outlet elements much faster than a cycle follow their flow (y = R x) and add to the series
    # resistance; a structured tree's fit has such elements of either sign. The slower ones are states.
    element_state, element_C, element_R, fast, series_R = {}, [], [], {}, {}
    for k, b in enumerate(grid.boundaries):
        if b.role != "impedance":
            continue
        r_series = grid.bpar[k, 0]
        for m in range(int(grid.bpar[k, 2])):
            R_m, tau_m = grid.bpar[k, 3 + 2 * m], grid.bpar[k, 4 + 2 * m]
            if tau_m < FAST_ELEMENT * case.period_s:
                fast[(k, m)] = R_m
                r_series += R_m
            elif R_m > 0:
                element_state[(k, m)] = next_row
                next_row += 1
                element_C.append(tau_m / R_m)
                element_R.append(R_m)
            else:
                return None  # a slow element that is not a resistor-capacitor pair
        if not r_series > 0 or b.node not in node_state:
            return None  # no resistance in series with the slow elements: not a lumped RC network
        series_R[k] = r_series
    n = next_row
    if n == 0:
        return None
    C = np.zeros(n)
    G = np.zeros((n, n))
    for vp in vessels:
        for p in range(len(vp.R)):
            a, b = vp.state[p], vp.state[p + 1]
            g = 1.0 / vp.R[p]
            for i in (a, b):
                if i is not None:
                    C[i] += 0.5 * vp.C[p]
                    G[i, i] += g
            if a is not None and b is not None:
                G[a, b] -= g
                G[b, a] -= g
    for k, b in enumerate(grid.boundaries):
        if b.role != "impedance":
            continue
        i = node_state[b.node]
        rows = [element_state[(k, m)] for m in range(int(grid.bpar[k, 2])) if (k, m) in element_state]
        # x = (P_i - sum_m y_m) / R_series leaves node i and charges every slow element in the chain
        g = 1.0 / series_R[k]
        for a in [i, *rows]:
            for c in [i, *rows]:
                G[a, c] += g if (a == i) == (c == i) else -g
    for r, Cm, Rm in zip(element_state.values(), element_C, element_R):
        C[r] = Cm
        G[r, r] += 1.0 / Rm
    if not np.all(C > 0):
        return None
    # G v = mu C v with C diagonal: the symmetric C^-1/2 G C^-1/2 u = mu u, v = C^-1/2 u (v' C v = 1)
    scale = 1.0 / np.sqrt(C)
    mu, U = np.linalg.eigh(scale[:, None] * G * scale[None, :])
    V = scale[:, None] * U
    mu = np.maximum(mu, 0.0)
    lam = np.exp(-mu * case.period_s)
    keep = lam > MIN_LAMBDA
    if not np.any(keep):
        return None
    return SlowModes(vectors=V[:, keep], lam=lam[keep], mu=mu[keep], vessels=tuple(vessels),
                     element_state=element_state, element_C=np.array(element_C), fast_elements=fast)


def correct_after_cycle(grid, modes: SlowModes, A_start, bstate_start, A, Q, bstate, xprev) -> None:
    """Add to the state (A, Q, bstate, xprev), in place, what the slow modes still had to change after a
    cycle that went from (A_start, bstate_start) to (A, bstate).

    The flows change with the modes as in (S.1): through each piece's resistance by dP / R, and at each
    point also by the current of the compliance that the decaying mode discharges there, mu C dP (so a
    flow inlet's vessel keeps its prescribed inflow, and an outlet's end flow is the one the outlet's
    elements take): a pressure shift without its flows starts waves."""
    n = modes.vectors.shape[0]
    dV = np.zeros(n)
    for vi, vp in enumerate(modes.vessels):
        idx, x = _vessel_nodes(grid, vi)
        w = np.zeros(x.size)  # trapezoidal weights
        w[1:] += 0.5 * np.diff(x)
        w[:-1] += 0.5 * np.diff(x)
        nearest = np.abs(x[:, None] - vp.x_cm[None, :]).argmin(axis=1)
        for j, row in enumerate(vp.state):
            if row is not None:
                dV[row] += np.sum(((A[idx] - A_start[idx]) * w)[nearest == j])
    for j, ((k, m), r) in enumerate(modes.element_state.items()):
        dV[r] = modes.element_C[j] * (bstate[k, 1 + m] - bstate_start[k, 1 + m])
    a = modes.vectors.T @ dV  # C-orthonormal modes: the share of the change in each
    b = a * modes.lam / (1.0 - modes.lam)  # what each still had to change
    shift = modes.vectors @ b
    rate = modes.vectors @ (modes.mu * b)  # -d(shift)/dt of the decaying modes
    for vi, vp in enumerate(modes.vessels):
        dP = np.array([shift[r] if r is not None else 0.0 for r in vp.state])
        dR = np.array([rate[r] if r is not None else 0.0 for r in vp.state])
        q_piece = -np.diff(dP) / vp.R
        # flow at each point: the piece before it plus the current of that piece's half at the point
        q_point = np.concatenate([[q_piece[0] - 0.5 * vp.C[0] * dR[0]], q_piece + 0.5 * vp.C * dR[1:]])
        xq = np.concatenate([vp.x_cm, 0.5 * (vp.x_cm[1:] + vp.x_cm[:-1])])
        order = np.argsort(xq, kind="stable")
        xq, qq = xq[order], np.concatenate([q_point, q_piece])[order]
        for sid in grid.seg_of_vessel[vi]:
            sl = slice(grid.off[sid], grid.off[sid] + grid.nn[sid])
            x = grid.x_node[sl]
            p = wall_law.pressure_array(A[sl], grid.A0[sl], grid.f[sl], grid.seg_law[sid], grid.seg_p0[sid])
            A[sl] = wall_law.area_from_pressure_array(p + np.interp(x, vp.x_cm, dP), grid.A0[sl], grid.f[sl],
                                                      grid.seg_law[sid], grid.seg_p0[sid], min_stretch=0.2)
            Q[sl] += np.interp(x, xq, qq)
            xprev[2 * sid] = -Q[sl.start]  # the ends' last outflows, as the start sets them
            xprev[2 * sid + 1] = Q[sl.stop - 1]
    for (k, m), r in modes.element_state.items():
        bstate[k, 1 + m] += shift[r]
    for k, bnd in enumerate(grid.boundaries):
        if bnd.role == "impedance":
            x_new = xprev[grid.bend[k]]
            for (kk, m), R_m in modes.fast_elements.items():
                if kk == k:
                    bstate[k, 1 + m] += R_m * (x_new - bstate[k, 0])
            bstate[k, 0] = x_new
