"""The network's slow modes, and the one correction after the first cycle that removes them.

Started from the linear periodic state (start.py), what is left of the transient after one cycle is what
the network's slowest modes have not yet done. Two kinds matter:

* the compliance discharging through the resistances: on the Alastruey circle of Willis every outlet's
  capacitor state changes by the same factor, 0.447 per cycle, from the third cycle on, and so does the
  network's volume (tests/accuracy/test_slow_modes.py);
* a low-frequency ringing of the whole network: on ADAN56 a 1.8 Hz mode of the aorta and the legs that
  loses only 92 % of its amplitude a cycle and left the legs' mean flows 0.1 % from periodic after the
  second cycle.

The linear start cannot remove them: they are driven by the nonlinear shift (the mean of p(A),
convection, the junctions' total pressure), which the linear network does not have.

The lumped model of the network, linear about the mean state:

    C_i dP_i/dt = sum of the piece flows into point i - the outlet's flow x at i        (S.1)
    L_p dQ_p/dt = P_a - P_b - R_p Q_p                     (piece p from point a to b)   (S.2)
    x = (P_i - sum_m y_m - 2 Re sum_j y'_j) / R_inf,   tau_m dy_m/dt = R_m x - y_m   (outlet at i)  (S.3)
    tau'_j dy'_j/dt = R'_j x - y'_j      (complex R'_j, tau'_j: a structured tree's conjugate pairs)  (S.4)

with P the pressures of the network nodes and of points along each vessel (a vessel is cut into pieces of
about PIECE_CM, at most MAX_PIECES), Q the pieces' flows and y the states of every relaxation element of
an impedance outlet (the Windkessel capacitor; a structured tree's fitted terms, of either sign, and its
conjugate pairs, each y' = u + i v two real states, a 2x2 block of the system). A piece
holds the compliance int A / (rho c(A)^2) dx at the mean state (half at each of its points), the
inertance rho int dx / A and the resistance rho int K_R(A) / A^2 dx plus the linear part (a + 2 b |q|) of
a stenosis loss inside it. Flow inlets add nothing; prescribed-pressure nodes hold P = 0.

Written M dz/dt = K z (M diagonal: C, L, tau; 1 for a pair's two states), the modes are the
eigenvectors v_j of J = M^-1 K with rates s_j (complex for ringing) and left eigenvectors w_j; a mode
changes by lambda_j = exp(s_j T) a cycle. If the first cycle changed the state by dz (the points' pressures from the volume change to the
nearest point, dA dx / C; the pieces' mean flows; the elements' states), mode j holds
a_j = w_j' dz / (w_j' v_j) of that change and, decaying geometrically, still has a_j lambda_j / (1 -
lambda_j) to go; that remainder is added to the state once, after the first cycle (pressures along each
vessel shifted linearly between its points' shifts; flows by the pieces' shifts and, at the points, the
current of the half-pieces' compliance; the elements' states).

Two kinds of mode are left alone:
* those decaying faster than MIN_LAMBDA a cycle: they are gone by the next cycle anyway;
* those turning more than MAX_TURNS a cycle. Extrapolating a mode needs its phase over the cycle,
  2 pi f T, to about 0.3 rad; a 2 % error in the lumped model's wave speed shifts that phase by
  2 pi f T x 0.02, which stays below 0.3 rad up to f T = 2.4. Faster ringing would be corrected with the
  wrong phase. It also keeps out the lightly damped modes near the cut-off of the pieces' ladder
  (60-90 Hz on ADAN56), an artefact of cutting the vessels into pieces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..physics import wall as wall_law

MIN_LAMBDA = 0.05  # modes that decay faster than this per cycle are not corrected
MAX_TURNS = 2.5  # nor modes that ring faster than this many periods per cycle (their phase is not known)
PIECE_CM = 2.0  # target length of a vessel piece in the lumped model
MAX_PIECES = 8
# up to this many states the modes come from a dense eigen-decomposition (10 ms at 200 states); above it
# (ADAN56 has 706) shift-invert Arnoldi finds only the few near s = 0 (20 ms against 0.45 s dense)
DENSE_STATES = 400


@dataclass(frozen=True)
class VesselPieces:
    """A vessel in the lumped model: K pieces between K + 1 points."""

    x_cm: np.ndarray  # (K + 1,) positions of the points along the vessel, 0 .. L
    state: tuple  # (K + 1,) state row of each point, None at a prescribed-pressure end
    flow: tuple  # (K,) state row of each piece's flow
    R: np.ndarray  # (K,) resistance of each piece [dyn s/cm^5]
    L: np.ndarray  # (K,) inertance of each piece [g/cm^4]
    C: np.ndarray  # (K,) compliance of each piece [cm^5/dyn]


@dataclass(frozen=True)
class SlowModes:
    """The modes of (S.1)-(S.4) kept for the correction: right eigenvectors `vectors` (n_states, n_modes),
    the rows `left` (n_modes, n_states) that give a state's share in each (left @ vectors = I), the rates
    `s` [1/s] and the change per cycle `lam` = exp(s T) (complex for ringing modes, in conjugate pairs);
    the states: `vessels` (each vessel's points and pieces), `element_state` ((boundary k, bstate column)
    -> row) and `point_C`, the compliance of every state row that is a point (0 elsewhere) [cm^5/dyn]."""

    vectors: np.ndarray
    left: np.ndarray
    s: np.ndarray
    lam: np.ndarray
    vessels: tuple
    element_state: dict
    point_C: np.ndarray


def _vessel_nodes(grid, vi):
    """The vessel's grid nodes in x order (segments concatenated): (global indices, x [cm])."""
    idx = np.concatenate([np.arange(grid.off[s], grid.off[s] + grid.nn[s]) for s in grid.seg_of_vessel[vi]])
    return idx, grid.x_node[idx]


def _cumulative(x, y):
    """int_0^x y dx at every x (trapezoidal; repeated x at a segment cut adds nothing)."""
    return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(x))])


def _pieces(grid, vi, q_mean, A_mean, c_mean, state_of, next_row) -> tuple[VesselPieces, int]:
    v = grid.case.network.vessels[vi]
    idx, x = _vessel_nodes(grid, vi)
    seg = np.repeat(np.arange(len(grid.segments)), grid.nn)[idx]
    A, c = A_mean[idx], c_mean[idx]
    K = int(min(MAX_PIECES, max(1, round(v.length_cm / PIECE_CM))))
    xs = np.linspace(0.0, v.length_cm, K + 1)

    def per_piece(y):
        return np.diff(np.interp(xs, x, _cumulative(x, y)))

    C, L, R = (per_piece(wall_law.compliance_per_length(A, c, grid.rho)), per_piece(grid.rho / A),
               per_piece(grid.resistance_per_cm(A, seg)))
    for sid in grid.seg_of_vessel[vi]:  # stenosis losses, linearised about the mean flow, where they are
        for e, xe in ((2 * sid, grid.segments[sid].x0_cm), (2 * sid + 1, grid.segments[sid].x1_cm)):
            la, lb, _ = grid.end_losses.get(e, (0.0, 0.0, 0.0))
            R[min(int(np.searchsorted(xs, xe, side="right")) - 1, K - 1)] += la + 2.0 * lb * abs(q_mean)
    points = (state_of(v.from_node), *range(next_row, next_row + K - 1), state_of(v.to_node))
    flows = tuple(range(next_row + K - 1, next_row + 2 * K - 1))
    return (VesselPieces(x_cm=xs, state=points, flow=flows, R=np.maximum(R, 1e-12), L=L, C=C),
            next_row + 2 * K - 1)


def _outlet_elements(row, k, next_row, element_state):
    """The state rows of impedance outlet k's elements (bpar row `row`, physics/boundary.py's layout), each
    (state row, its M entry, its coefficient b_x of the outflow x, its weight w_p in the outlet's pressure,
    its own K entries [(column, value)]): a real term (S.3) is (r, tau_m, R_m, 1, [(r, -1)]); a conjugate
    pair (S.4), y' = u + i v, a = 1 / tau', is the 2x2 block u' = Re(a R') x - Re a u + Im a v,
    v' = Im(a R') x - Im a u - Re a v with M = 1 and w_p = 2 for u (its pressure is 2 Re y'), 0 for v.
    `element_state` gets (k, bstate column) -> state row. Returns (elements, the next free row)."""
    elements = []
    n_real = int(row[2])
    for m in range(n_real):
        element_state[(k, 1 + m)] = next_row
        elements.append((next_row, row[4 + 2 * m], row[3 + 2 * m], 1.0, [(next_row, -1.0)]))
        next_row += 1
    for j in range(int(row[3 + 2 * n_real])):
        c = 4 + 2 * n_real + 4 * j
        a = 1.0 / complex(row[c + 2], row[c + 3])
        b_x = a * complex(row[c], row[c + 1])
        u, v = next_row, next_row + 1
        element_state[(k, 1 + n_real + 2 * j)] = u
        element_state[(k, 2 + n_real + 2 * j)] = v
        elements.append((u, 1.0, b_x.real, 2.0, [(u, -a.real), (v, a.imag)]))
        elements.append((v, 1.0, b_x.imag, 0.0, [(u, -a.imag), (v, -a.real)]))
        next_row += 2
    return elements, next_row


def _network_equations(grid, q_mean, p_mean):
    """(S.1)-(S.4) as M dz/dt = K z: the diagonal M, K as (rows, cols, values) triplets, the vessels'
    pieces and the element rows; None when the outlets are not of that form."""
    case = grid.case
    roles = {b.node: b.role for b in case.boundaries}
    node_state = {n: i for i, n in enumerate([n for n in case.network.nodes if roles.get(n) != "pressure"])}
    next_row = len(node_state)
    A_mean = grid.area_at(p_mean)
    c_mean = grid.wave_speed_at(A_mean)
    vessels = []
    for vi in range(len(case.network.vessels)):
        vp, next_row = _pieces(grid, vi, q_mean[vi], A_mean, c_mean, node_state.get, next_row)
        vessels.append(vp)
    element_state, outlets = {}, []
    for k, b in enumerate(grid.boundaries):
        if b.role != "impedance":
            continue
        if not grid.bpar[k, 0] > 0 or b.node not in node_state:
            return None  # no resistance in series with the elements: the outflow is not x = (P - y) / R
        elements, next_row = _outlet_elements(grid.bpar[k], k, next_row, element_state)
        outlets.append((node_state[b.node], grid.bpar[k, 0], elements))
    M = np.zeros(next_row)
    rows, cols, vals = [], [], []

    def add(r, c, v):
        rows.append(r)
        cols.append(c)
        vals.append(v)

    for vp in vessels:
        for p, r in enumerate(vp.flow):
            M[r] = vp.L[p]
            add(r, r, -vp.R[p])
            for i, sign in ((vp.state[p], 1.0), (vp.state[p + 1], -1.0)):
                if i is not None:  # (S.2): +P_a - P_b; (S.1): the flow leaves a and enters b
                    M[i] += 0.5 * vp.C[p]
                    add(r, i, sign)
                    add(i, r, -sign)
    for i, r_inf, elements in outlets:  # (S.3), (S.4): x = (P_i - sum of the elements' weighted states) g
        g = 1.0 / r_inf
        add(i, i, -g)
        for r, m_diag, b_x, w_p, own in elements:
            M[r] = m_diag
            if w_p:
                add(i, r, w_p * g)
            add(r, i, b_x * g)
            for c, v in own:
                add(r, c, v)
            for r2, _, _, w_p2, _ in elements:
                if w_p2:
                    add(r, r2, -b_x * w_p2 * g)
    if not np.all(M > 0):
        return None
    return M, (np.array(rows), np.array(cols), np.array(vals)), tuple(vessels), element_state


def _kept(s, T):
    return (np.abs(np.exp(s * T)) > MIN_LAMBDA) & (np.abs(s.imag) * T <= 2 * np.pi * MAX_TURNS)


def _dense_modes(J, T):
    s, V = np.linalg.eig(J)
    keep = _kept(s, T)
    return V[:, keep], np.linalg.inv(V)[keep], s[keep]


def _modes_near_zero(M, triplets, T):
    """Right eigenvectors, left rows (left @ right = I) and rates of J = M^-1 K for the kept modes."""
    n = M.size
    r, c, v = triplets
    if n <= DENSE_STATES:
        J = np.zeros((n, n))
        np.add.at(J, (r, c), v / M[r])
        return _dense_modes(J, T)
    # Every kept mode has |s| below `bound`; shift-invert Arnoldi about s = 0 returns the modes nearest it.
    from scipy.sparse import csc_matrix  # deferred: most networks take the dense path (scipy's import: 0.2 s)
    from scipy.sparse.linalg import eigs  # deferred: as above

    bound = np.hypot(np.log(MIN_LAMBDA), 2 * np.pi * MAX_TURNS) / T
    J = csc_matrix((v / M[r], (r, c)), shape=(n, n))
    k = 12
    # a fixed start vector: ARPACK's default one is random, and ADAN56's pressures then differed by 1e-14
    # between two runs of the same case
    v0 = np.ones(n)
    while True:
        s, V = eigs(J, k=k, sigma=0.0, v0=v0)
        if np.abs(s).max() > bound or k >= n // 2:
            break
        k *= 2
    found_all = np.abs(s).max() > bound  # else the search stopped at n / 2 modes, all slower than the bound
    s_left, W = eigs(J.T.tocsc(), k=k, sigma=0.0, v0=v0)
    keep = _kept(s, T)
    s, V = s[keep], V[:, keep]
    match = np.array([np.argmin(np.abs(s_left - x)) for x in s], dtype=int)
    if (not found_all or np.any(np.abs(s_left[match] - s) > 1e-6 * np.maximum(1.0, np.abs(s)))
            or len(set(match.tolist())) < match.size):
        return _dense_modes(J.toarray(), T)  # not every kept mode found, or a left vector not told apart
    W = W[:, match].T
    W = W / np.sum(W * V.T, axis=1)[:, None]  # w_j' v_j = 1
    return V, W, s


def slow_modes(grid, q_mean, p_mean) -> SlowModes | None:
    """The kept modes of (S.1)-(S.4); None when there are none or the outlets are not of that form.
    `q_mean` per vessel [ml/s] and `p_mean` per grid node [dyn/cm^2]: the mean state (start.mean_state)."""
    eq = _network_equations(grid, q_mean, p_mean)
    if eq is None:
        return None
    M, triplets, vessels, element_state = eq
    T = grid.case.period_s
    V, W, s = _modes_near_zero(M, triplets, T)
    if s.size == 0:
        return None
    points = [i for vp in vessels for i in vp.state if i is not None]
    point_C = np.zeros(M.size)
    point_C[points] = M[points]
    return SlowModes(vectors=V, left=W, s=s, lam=np.exp(s * T), vessels=vessels, element_state=element_state,
                     point_C=point_C)


def correct_after_cycle(grid, modes: SlowModes, start, A, Q, bstate, xprev) -> None:
    """Add to the state (A, Q, bstate, xprev), in place, what the kept modes still had to change after a
    cycle that went from `start` = (A, Q, bstate) to (A, Q, bstate).

    The flows change with the modes: the pieces' flows by their own shift and, at the points, by the
    current of the half-pieces' compliance that the mode charges there (so a flow inlet's vessel keeps its
    prescribed inflow, and an outlet's end flow is the one the outlet's elements take): a pressure shift
    without its flows starts waves."""
    A_start, Q_start, bstate_start = start
    dz = np.zeros(modes.vectors.shape[0])
    for vi, vp in enumerate(modes.vessels):
        idx, x = _vessel_nodes(grid, vi)
        w = np.zeros(x.size)  # trapezoidal weights
        w[1:] += 0.5 * np.diff(x)
        w[:-1] += 0.5 * np.diff(x)
        nearest = np.abs(x[:, None] - vp.x_cm[None, :]).argmin(axis=1)
        for j, row in enumerate(vp.state):
            if row is not None:
                dz[row] += np.sum(((A[idx] - A_start[idx]) * w)[nearest == j])
        dz[list(vp.flow)] = np.diff(np.interp(vp.x_cm, x, _cumulative(x, Q[idx] - Q_start[idx]))) / np.diff(vp.x_cm)
    points = modes.point_C > 0
    dz[points] /= modes.point_C[points]  # volume to pressure
    for (k, col), r in modes.element_state.items():
        dz[r] = bstate[k, col] - bstate_start[k, col]
    a = modes.left @ dz  # each mode's share of the change
    b = a * modes.lam / (1.0 - modes.lam)  # what each still had to change
    shift = np.real(modes.vectors @ b)
    rate = np.real(modes.vectors @ (modes.s * b))  # d(shift)/dt
    for vi, vp in enumerate(modes.vessels):
        dP = np.array([shift[r] if r is not None else 0.0 for r in vp.state])
        dPdt = np.array([rate[r] if r is not None else 0.0 for r in vp.state])
        q_piece = shift[list(vp.flow)]
        # flow at each point: its piece's flow less the current into that piece's half at the point
        q_point = np.concatenate([[q_piece[0] + 0.5 * vp.C[0] * dPdt[0]], q_piece - 0.5 * vp.C * dPdt[1:]])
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
    for (k, col), r in modes.element_state.items():
        bstate[k, col] += shift[r]
    for k, bnd in enumerate(grid.boundaries):
        if bnd.role == "impedance":
            bstate[k, 0] = xprev[grid.bend[k]]
