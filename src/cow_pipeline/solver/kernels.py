"""Compiled time stepping (numba). One call advances the whole network by a cycle's worth of steps.

Each step has two phases (as openBF): (1) the vessel interiors by the two-step Lax-Wendroff scheme
(2.19)-(2.21) from the state at t^n; (2) every vessel end, from the new interior values: the
outgoing Riemann invariant is extrapolated linearly from the two nearest interior nodes, and the end's
(A, q) solve the boundary model or, at a junction, mass conservation plus pressure continuity (with
a stenosis loss on any end) by Newton with a residual test. Segments whose own CFL bound is below the
step then take their remaining substeps, their junctions and boundaries solved at each (local time
stepping, solver/substeps.py). No Python runs per time step.

The tube law (pressure, wave speed, Riemann invariant, pressure flux, taper source) is physics/wall.py's
compiled functions, inlined here; this module writes none of it. The helpers split out of the step
loop and of the junction and boundary solves are inlined too (`inline="always"`), so that splitting
costs no call: one that passes a few dozen arrays costs about a microsecond, a hundred cell updates.

Status codes returned in `status[0]`: 0 ok, 1 bad area (negative, NaN), 2 CFL bound violated,
3 junction Newton failed, 4 boundary Newton failed; status[1] = segment or junction or boundary,
status[2] = step; fstatus[0] = the offending value.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from ..physics import wall as wall_law
from ..physics.boundary import CODE_FLOW, CODE_IMPEDANCE, CODE_PRESSURE

OK, BAD_AREA, CFL_VIOLATION, JUNCTION_NEWTON, BOUNDARY_NEWTON = 0, 1, 2, 3, 4

# The step's arrays, grouped by what they describe (numba takes named tuples of arrays as they are; a
# field is resolved when compiling, so a group costs nothing over separate arguments).
# Per segment: off nn dx seg_law seg_p0 krc krs; per node: invA0 = 1/A0, f, c0 = sqrt(f / (2 rho)),
# a0r = A0'/A0 and fr = f'/f (the outgoing invariants' taper source), bco (the pressure flux's
# coefficient), sqA0 = sqrt(A0), t1 t2 (the taper source's); the same at the half points (*h).
GridArrays = namedtuple("GridArrays", "rho off nn dx seg_law seg_p0 krc krs invA0 f c0 a0r fr bco sqA0 t1 t2 invA0h "
                                      "bcoh sqA0h t1h t2h")
JunctionArrays = namedtuple("JunctionArrays", "total_pressure jptr jend loss_a loss_b loss_c")
# pairs: None when no outlet has complex-conjugate pairs, else True. A None is a type of its own to numba,
# which compiles the boundary pass for it without the pairs' code (`if pairs is not None` is pruned at
# compile time): compiled in, that code made the boundary pass of every Windkessel network 40 % slower,
# through the reference counting of the arrays it reads (the thesis model 22.3 -> 26.7 ns per cell update;
# docs/structure.md).
BoundaryArrays = namedtuple("BoundaryArrays", "bend bcode bpar bwave pairs")
StateArrays = namedtuple("StateArrays", "A Q An Qn xprev bstate")
Recording = namedtuple("Recording", "probe_i probe_w probe_every_step store_t probe_A probe_Q field_A field_Q "
                                    "store_fields bqsum bpsum")
Controls = namedtuple("Controls", "nsteps dt tol maxit cfl_every status fstatus")
# Local time stepping (solver/substeps.py): m substeps for the segments seg_fast; the junctions and
# boundaries they touch (jfast, bfast); fast_segs their indices; copy_nodes the nodes a substep reads
# (their own, and the end nodes of the other segments at their junctions)
SubstepArrays = namedtuple("SubstepArrays", "m seg_fast jfast bfast fast_segs copy_nodes")
# One pass over the junctions or boundaries: the one-step pass, or substep k of m (theta = (k + 1) / m)
Substep = namedtuple("Substep", "fast_pass theta dt_fast weight seg_fast jfast bfast")
# Made by `run_steps`: the per-node copies of the per-segment data (`_node_layout`), the Lax-Wendroff
# pass's scratch (fluxes, sources and half-step state; A0 at the half points) and the junction Newton's
# (one entry per end of the largest junction: invariant, area, Jacobian diagonal, residual, mass row,
# flow, the time its stenosis loss's dq/dt is taken over)
NodeLayout = namedtuple("NodeLayout", "seg_dt lam sqrt_law krc krs interior half_valid interior_f half_valid_f")
# The junction Newton's scratch is one 2-D array, a row per quantity (rows JS_W ... JS_DT below), not a
# namedtuple of seven arrays: each attribute of a namedtuple read inside the Newton loop cost a reference
# count increment and decrement per end and iteration, which made the junction pass 1.6 times slower
# (ADAN56, benchmarks/solver_speed.py; docs/structure.md).
JS_W, JS_A, JS_D, JS_R, JS_M, JS_Q, JS_DT = range(7)
# Each call is given only the arrays it reads: on the thesis model (149 nodes, 3.5 us a step) the junction
# and boundary passes took 10-20 % longer when each was given the whole grid.
# The interiors' pass: per node lam = dt/dx, the law, the friction, the wall data at nodes and half points
# (A0h = A0 at the half points) and the scratch (fluxes F2, sources S2, half-step state Ah, Qh)
LaxWendroffArrays = namedtuple("LaxWendroffArrays", "lam sqrt_law krc krs invA0 bco sqA0 t1 t2 invA0h bcoh sqA0h t1h "
                                                    "t2h A0h F2 S2 Ah Qh")
# The vessel ends' (junctions, boundaries, the Courant check): GridArrays' per-segment data and the wall
# data at the nodes
EndArrays = namedtuple("EndArrays", "rho off nn dx seg_law seg_p0 krc krs invA0 f c0 a0r fr sqA0")


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _flux_source(A, Q, invA0, bco, sqA0, tap1, tap2, sqrt_law, krc, krs):
    """Momentum flux F2 = q^2/A + B(A) and source S2 = -K_R q/A + taper term (pure function), B and the
    taper term physics/wall.py's; K_R = krc + krs sqrt(A). Branch-free (the law's forms are selects on
    `sqrt_law`) so that loops over nodes vectorise."""
    s = wall_law.stretch(A, invA0)
    B, tap = wall_law.pressure_flux_and_taper_source(s, bco, tap1, tap2, sqrt_law)
    u = Q / A
    F2 = Q * u + B
    S2 = -(krc + krs * s * sqA0) * u + tap
    return F2, S2


def _lax_wendroff(A, Q, An, Qn, half_dt, lw, interior, half_valid, lo, hi):
    """Richtmyer two-step Lax-Wendroff for the interior nodes of the nodes lo..hi-1 (the whole network, or
    one substepped segment) (thesis (2.19)-(2.21), with the full-step source dt/2 (S_{m+1/2} + S_{m-1/2})
    of Olufsen 2000).

    All segments are concatenated, so each pass is one vectorisable loop over every node: node
    fluxes, half-step values (index i is the point i + 1/2), half-step fluxes, update. Half points
    that straddle two segments (`half_valid` false) are given a harmless state and never used;
    segment end nodes are overwritten by the boundary/junction phase. `lw` (LaxWendroffArrays) gives
    lam = dt/dx, the law, the friction and the wall data per node, and the scratch. Returns the lowest
    A/A0 over the half points and interior nodes (<= 0 or NaN means the solution broke down).
    """
    lam, sqrt_law, krc, krs = lw.lam, lw.sqrt_law, lw.krc, lw.krs
    invA0, bco, sqA0, t1, t2 = lw.invA0, lw.bco, lw.sqA0, lw.t1, lw.t2
    invA0h, bcoh, sqA0h, t1h, t2h = lw.invA0h, lw.bcoh, lw.sqA0h, lw.t1h, lw.t2h
    F2, S2, Ah, Qh, A0h = lw.F2, lw.S2, lw.Ah, lw.Qh, lw.A0h
    for i in range(lo, hi):
        F2[i], S2[i] = _flux_source(A[i], Q[i], invA0[i], bco[i], sqA0[i], t1[i], t2[i], sqrt_law[i], krc[i],
                                    krs[i])
    worst = 1.0
    for i in range(lo, hi - 1):
        ah = 0.5 * (A[i] + A[i + 1]) - 0.5 * lam[i] * (Q[i + 1] - Q[i])
        qh = 0.5 * (Q[i] + Q[i + 1]) - 0.5 * lam[i] * (F2[i + 1] - F2[i]) + 0.5 * half_dt * (S2[i] + S2[i + 1])
        ok = half_valid[i]
        Ah[i] = ah if ok else A0h[i]
        Qh[i] = qh if ok else 0.0
        worst = min(worst, ah * invA0h[i] if ok else 1.0)
    for i in range(lo, hi - 1):
        F2[i], S2[i] = _flux_source(Ah[i], Qh[i], invA0h[i], bcoh[i], sqA0h[i], t1h[i], t2h[i], sqrt_law[i],
                                    krc[i], krs[i])
    for i in range(lo + 1, hi - 1):
        an = A[i] - lam[i] * (Qh[i] - Qh[i - 1])
        An[i] = an
        Qn[i] = Q[i] - lam[i] * (F2[i] - F2[i - 1]) + half_dt * (S2[i] + S2[i - 1])
        worst = min(worst, an * invA0[i] if interior[i] else 1.0)
    return worst


lax_wendroff_interior = njit(cache=True, fastmath=True, error_model="numpy")(_lax_wendroff)
# the same, inlined where it runs once per substepped segment; not cached itself: it is compiled into
# its caller
_lax_wendroff_inline = njit(fastmath=True, error_model="numpy", inline="always")(_lax_wendroff)


@njit(cache=True, fastmath=True, error_model="numpy")
def lax_wendroff_segments(A, Q, An, Qn, half_dt, lw, interior, half_valid, off, nn, segs):
    """`lax_wendroff_interior` for each segment of `segs` (the substepped ones), in one call."""
    worst = 1.0
    for s in segs:
        worst = min(worst, _lax_wendroff_inline(A, Q, An, Qn, half_dt, lw, interior, half_valid, off[s],
                                                off[s] + nn[s]))
    return worst


@njit(cache=True, inline="always")
def _fail(ctl, code, where, step, value):
    """Record a failure in `ctl.status` / `ctl.fstatus` (module docstring)."""
    ctl.status[0] = code
    ctl.status[1] = where
    ctl.status[2] = step
    ctl.fstatus[0] = value


@njit(cache=True)
def _report_bad(An, lw, ends, interior, half_valid, step, ctl):
    """Find the first node or half point whose area is not positive (or NaN) and record it."""
    off, nn, Ah = ends.off, ends.nn, lw.Ah
    for s in range(off.shape[0]):
        for i in range(off[s], off[s] + nn[s]):
            bad_half = half_valid[i] and not (Ah[i] * lw.invA0h[i] > 0.0)
            bad_node = interior[i] and not (An[i] * lw.invA0[i] > 0.0)
            if bad_half or bad_node:
                _fail(ctl, BAD_AREA, s, step, Ah[i] if bad_half else An[i])
                ctl.status[3] = i - off[s]
                return
    _fail(ctl, BAD_AREA, 0, step, math.nan)


@njit(cache=True)
def _end_node(off, nn, end):
    """(end node, its neighbour, the next one, sg = -1 at x = 0 and +1 at x = L) of segment end `end`."""
    s = end // 2
    if end % 2 == 0:
        return off[s], off[s] + 1, off[s] + 2, -1.0
    last = off[s] + nn[s] - 1
    return last, last - 1, last - 2, 1.0


@njit(cache=True, error_model="numpy", inline="always")
def _invariant_and_source(A, Q, i, s, sg, ends):
    """At node i of segment s (A, Q its state): W = u + sg Phi(A), the speed u + sg c of its characteristic,
    and the rate of change of W along it: S_W = -K_R u/A - (1/rho) dp/dx|_A + sg (u + sg c) dPhi/dx|_A,
    where the x-derivatives at fixed A come from the taper (physics/wall.py's pressure_taper_slope,
    phi_taper_slope). S_W vanishes for a tapered vessel at rest."""
    law, c0 = ends.seg_law[s], ends.c0[i]
    s_i = wall_law.stretch(A, ends.invA0[i])
    sl = wall_law.stretch_power(s_i, law)
    c = wall_law.wave_speed_of_stretch(sl, c0)
    invA = 1.0 / A
    u = Q * invA
    W = u + sg * wall_law.riemann_phi_of_speed(c, c0, law)
    lam = u + sg * c
    dpdx = wall_law.pressure_taper_slope(sl, ends.f[i], law, ends.a0r[i], ends.fr[i])
    dphidx = wall_law.phi_taper_slope(c, c0, law, ends.a0r[i], ends.fr[i])
    SW = -(ends.krc[s] + ends.krs[s] * s_i * ends.sqA0[i]) * u * invA - dpdx / ends.rho + sg * lam * dphidx
    return W, lam, SW


@njit(cache=True, error_model="numpy")
def _outgoing_invariant(A, Q, ib, i1, sg, s, dt, ends):
    """The outgoing Riemann invariant at a vessel end (node ib, its neighbour i1, of segment s) at t^n + dt:
    traced back along its characteristic to the foot at t^n, where W and its source S_W are interpolated
    linearly between the end node and its neighbour: W^{n+1} = W(foot) + dt S_W(foot).

    Why linear: extrapolating W from the new interior values (2 W_1 - W_2) amplified waves trapped
    between reflecting ends by ~0.8 % per round trip, and quadratic (Beam-Warming) interpolation at the
    foot still by ~0.2 %; linear interpolation only dissipates (energy falls monotonically, see
    tests/accuracy/test_linear_waves.py). Its O(dx^2) error per step acts only while a characteristic
    crosses the last cell, so the scheme stays second order (tests/accuracy/test_convergence_order.py).
    Leaving S_W out (taper, friction) would make it first order."""
    Wb, lam, Sb = _invariant_and_source(A[ib], Q[ib], ib, s, sg, ends)
    W1, lam1, S1 = _invariant_and_source(A[i1], Q[i1], i1, s, sg, ends)
    nu = abs(lam) * dt / ends.dx[s]  # distance of the foot from the end, in cells
    Wfoot = Wb + nu * (W1 - Wb)
    Sfoot = Sb + nu * (S1 - Sb)
    return Wfoot + dt * Sfoot


@njit(cache=True, error_model="numpy", inline="always")
def _stenosis_loss(e, x, junctions, xprev, dt):
    """Young-Tsai loss on end e for the flow x through it (thesis (6.1), dq/dt by a backward difference):
    (dp, d dp / dx)."""
    a, b, c = junctions.loss_a[e], junctions.loss_b[e], junctions.loss_c[e]
    ax = abs(x)
    dp = a * x + b * x * ax + c * (x - xprev[e]) / dt
    return dp, a + 2.0 * b * ax + c / dt


@njit(cache=True, error_model="numpy", inline="always")
def _end_state(Ak, W, i, s, sg, ends):
    """At the end node i of segment s with outgoing invariant W = u + sg Phi(A): u, q = A u, dq/dA = u - sg c,
    p(A), dp/dA = rho c^2 / A and c (physics/wall.py; two square roots)."""
    law, c0 = ends.seg_law[s], ends.c0[i]
    sl = wall_law.stretch_power(wall_law.stretch(Ak, ends.invA0[i]), law)
    c2 = wall_law.wave_speed_sq_of_stretch(sl, c0)
    c = math.sqrt(c2)
    u = W - sg * wall_law.riemann_phi_of_speed(c, c0, law)
    p = wall_law.pressure_of_stretch(sl, ends.f[i], law, ends.seg_p0[s])
    return u, Ak * u, u - sg * c, p, wall_law.pressure_slope(Ak, c2, ends.rho), c


# ---- junctions ------------------------------------------------------------------------------------

@njit(cache=True, error_model="numpy", inline="always")
def _junction_invariants(A, Q, ends, jend, k0, ne, dt, sub, jbuf):
    """Each end's outgoing invariant (row JS_W of jbuf), the time over which its stenosis loss takes dq/dt (JS_DT)
    and the Newton's first iterate (JS_A, the current area). A substepped end's invariant is traced over
    its substep; a one-step end's over the step, and inside the step (theta < 1) interpolated in time
    between its value at t^n and that one."""
    for k in range(ne):
        e = jend[k0 + k]
        ib, i1, i2, sg = _end_node(ends.off, ends.nn, e)
        sgm = e // 2
        if sub.seg_fast[sgm]:
            jbuf[JS_W, k] = _outgoing_invariant(A, Q, ib, i1, sg, sgm, sub.dt_fast, ends)
            jbuf[JS_DT, k] = sub.dt_fast
        else:
            jbuf[JS_W, k] = _outgoing_invariant(A, Q, ib, i1, sg, sgm, dt, ends)
            jbuf[JS_DT, k] = dt
            if sub.theta < 1.0:
                W0, _, _ = _invariant_and_source(A[ib], Q[ib], ib, sgm, sg, ends)
                jbuf[JS_W, k] = W0 + sub.theta * (jbuf[JS_W, k] - W0)
                jbuf[JS_DT, k] = sub.theta * dt
        jbuf[JS_A, k] = A[ib]


@njit(cache=True, error_model="numpy", inline="always")
def _junction_residuals(ends, junctions, k0, ne, xprev, jbuf):
    """The residuals at the iterate jbuf[JS_A]: mass r0 = sum_k sg_k q_k and r_k = P_0 - P_k (JS_R, k >= 1),
    with the Jacobian's arrow (JS_M: d r0 / dA_k; g0 = dP_0/dA_0; JS_D: -dP_k/dA_k) and the flows
    (JS_Q). Returns (r0, its scale, the pressures' scale, g0, max |r_k|)."""
    r0 = 0.0
    qscale = 0.0
    pscale = 0.0
    P0 = 0.0
    g0 = 0.0
    rmax_p = 0.0
    for k in range(ne):
        e = junctions.jend[k0 + k]
        ib, i1, i2, sg = _end_node(ends.off, ends.nn, e)
        Ak = jbuf[JS_A, k]
        u, q, dqdA, p, dpdA, c = _end_state(Ak, jbuf[JS_W, k], ib, e // 2, sg, ends)
        x = sg * q  # flow into the node through this end
        jbuf[JS_Q, k] = q
        r0 += x
        qscale += Ak * (abs(u) + c)  # the flux scale: q = A (W - Phi) cancels to ~eps A c
        pscale = max(pscale, ends.f[ib])
        dp_loss, dloss = _stenosis_loss(e, x, junctions, xprev, jbuf[JS_DT, k])
        Pk = p - dp_loss
        dPk = dpdA - dloss * sg * dqdA
        if junctions.total_pressure:
            # p + rho u^2 / 2 is continuous: no energy is made at the node (Formaggia et al. 2003)
            Pk += 0.5 * ends.rho * u * u
            dPk += ends.rho * u * (dqdA - u) / Ak  # du/dA = (dq/dA - u) / A
        jbuf[JS_M, k] = sg * dqdA
        if k == 0:
            P0 = Pk
            g0 = dPk
        else:
            jbuf[JS_R, k] = P0 - Pk
            jbuf[JS_D, k] = -dPk
            rmax_p = max(rmax_p, abs(P0 - Pk))
    return r0, qscale, pscale, g0, rmax_p


@njit(cache=True, error_model="numpy", inline="always")
def _junction_newton_step(ne, r0, g0, jbuf):
    """One Newton step on the end areas jbuf[JS_A]. The Jacobian is arrow-shaped (mass row M, pressure rows
    g0 dA_0 + D_k dA_k), so the step costs O(ne); an area that would not be positive is halved instead."""
    sum_m_over_d = 0.0
    sum_mr_over_d = 0.0
    for k in range(1, ne):
        sum_m_over_d += jbuf[JS_M, k] / jbuf[JS_D, k]
        sum_mr_over_d += jbuf[JS_M, k] * jbuf[JS_R, k] / jbuf[JS_D, k]
    d0 = (-r0 + sum_mr_over_d) / (jbuf[JS_M, 0] - g0 * sum_m_over_d)
    for k in range(ne):
        step_k = d0 if k == 0 else (-jbuf[JS_R, k] - g0 * d0) / jbuf[JS_D, k]
        Anew = jbuf[JS_A, k] + step_k
        if not (Anew > 0.0):
            Anew = 0.5 * jbuf[JS_A, k]
        jbuf[JS_A, k] = Anew


@njit(cache=True, error_model="numpy")
def couple_junctions(An, Qn, A, Q, ends, junctions, xprev, ctl, step, jbuf, sub):
    """Solve every junction of the pass `sub` (a Substep): sum of inflows = 0 and equal node pressure
    through every end.

    Unknowns: the end areas A_k. With u_k from the outgoing invariant, the residuals are
    r_0 = sum_k sg_k q_k (mass) and r_k = P_0 - P_k, k >= 1, with P_k = p_k - dp_loss_k the node
    pressure seen through end k (a Young-Tsai stenosis loss on any end, thesis (6.3)/(6.5)). The
    Jacobian is arrow-shaped, so each Newton step costs O(number of ends).

    The one-step pass (sub.fast_pass false) solves the junctions without a substepped segment at t^{n+1}.
    The substep pass solves the others at t^n + theta dt: a substepped end's invariant is traced over its
    substep from its current state (in A); a one-step end's is interpolated in time between its value at
    t^n and the one it has at t^{n+1} (solver/substeps.py), and its state is written only at theta = 1.
    """
    jptr, jend = junctions.jptr, junctions.jend
    for jn in range(jptr.shape[0] - 1):
        if sub.jfast[jn] != sub.fast_pass:
            continue
        k0 = jptr[jn]
        ne = jptr[jn + 1] - k0
        _junction_invariants(A, Q, ends, jend, k0, ne, ctl.dt, sub, jbuf)
        converged = False
        r0 = 0.0
        for it in range(ctl.maxit):
            r0, qscale, pscale, g0, rmax_p = _junction_residuals(ends, junctions, k0, ne, xprev, jbuf)
            if abs(r0) <= ctl.tol * qscale and rmax_p <= ctl.tol * pscale:
                converged = True
                break
            _junction_newton_step(ne, r0, g0, jbuf)
        if not converged:
            _fail(ctl, JUNCTION_NEWTON, jn, step, r0)
            return
        for k in range(ne):  # the converged iterate: its flows were kept by the last evaluation
            e = jend[k0 + k]
            if sub.theta < 1.0 and not sub.seg_fast[e // 2]:
                continue  # a one-step end inside the step: its state is the one at t^{n+1}
            ib, i1, i2, sg = _end_node(ends.off, ends.nn, e)
            An[ib] = jbuf[JS_A, k]
            Qn[ib] = jbuf[JS_Q, k]
            xprev[e] = sg * jbuf[JS_Q, k]


# ---- boundaries -----------------------------------------------------------------------------------

@njit(cache=True, error_model="numpy", inline="always")
def _impedance_affine(b, code, bpar, bstate, dt, pairs):
    """An outlet's pressure as affine in its outflow x over the step, p = alpha + (beta + R1) x: for
    CODE_IMPEDANCE p = p_out + R_inf x + sum_m y_m + 2 Re sum_j y'_j with tau_m y_m' = R_m x - y_m
    (trapezoidal) and the same for the complex pairs (`_pair_affine`); bpar row: R_inf, p_out, the number
    of real terms M, their (R_m, tau_m), then the pairs (physics/boundary.py, `_ImpedanceOutlet`), read
    unless `pairs` is None (`BoundaryArrays`); zeros for a prescribed flow."""
    if code != CODE_IMPEDANCE:
        return 0.0, 0.0, 0.0
    R1 = bpar[b, 0]
    alpha = bpar[b, 1]
    beta = 0.0
    xp = bstate[b, 0]
    n_real = int(bpar[b, 2])
    for m in range(n_real):
        Rm = bpar[b, 3 + 2 * m]
        k = dt / (2.0 * bpar[b, 4 + 2 * m])
        alpha += ((1.0 - k) * bstate[b, 1 + m] + k * Rm * xp) / (1.0 + k)
        beta += k * Rm / (1.0 + k)
    if pairs is not None:
        alpha, beta = _pair_affine(b, n_real, bpar, bstate, dt, xp, alpha, beta)
    return R1, alpha, beta


@njit(cache=True, error_model="numpy", inline="always")
def _pair_term(b, n_real, j, bpar):
    """Complex-conjugate pair j of outlet b (after its n_real real terms): (R'_j, tau'_j), both complex;
    its parameters at 4 + 2 n_real + 4 j (Re R', Im R', Re tau', Im tau') and state at 1 + n_real + 2 j."""
    c = 4 + 2 * n_real + 4 * j
    return complex(bpar[b, c], bpar[b, c + 1]), complex(bpar[b, c + 2], bpar[b, c + 3])


@njit(cache=True, error_model="numpy", inline="always")
def _pair_affine(b, n_real, bpar, bstate, dt, xp, alpha, beta):
    """The pairs' part of `_impedance_affine`: tau' dy'/dt = R' x - y' is the real terms' trapezoidal step with
    complex R', tau' (one complex state y', stored as two reals), and the pair adds y' + conj(y') = 2 Re y'
    to the pressure. Returns (alpha, beta) with the pairs added; unchanged when there are none."""
    for j in range(int(bpar[b, 3 + 2 * n_real])):
        Rj, tauj = _pair_term(b, n_real, j, bpar)
        k = dt / (2.0 * tauj)
        y = complex(bstate[b, 1 + n_real + 2 * j], bstate[b, 2 + n_real + 2 * j])
        alpha += 2.0 * (((1.0 - k) * y + k * Rj * xp) / (1.0 + k)).real
        beta += 2.0 * (k * Rj / (1.0 + k)).real
    return alpha, beta


@njit(cache=True, error_model="numpy", inline="always")
def _boundary_newton(b, e, ib, s, sg, W, wave, A0_guess, ends, junctions, boundaries, xprev, bstate, ctl, dt, pairs):
    """Scalar Newton on the end area of boundary b (prescribed flow or impedance outlet), from A0_guess.
    `wave`: the prescribed inflow, or an impedance boundary's outflow pressure beyond its parameter row's
    (zero for an outlet; a pressure source's p_s(t), physics/boundary.py PressureSource).
    Returns (area, converged, last residual)."""
    code = boundaries.bcode[b]
    R1, alpha, beta = _impedance_affine(b, code, boundaries.bpar, bstate, dt, pairs)
    Ab = A0_guess
    res = 0.0
    for it in range(ctl.maxit):
        u, q, dqdA, p, dpdA, c = _end_state(Ab, W, ib, s, sg, ends)
        x = sg * q  # outflow through the boundary node
        if code == CODE_FLOW:
            res = x + wave
            dres = sg * dqdA
            scale = abs(wave) + Ab * (abs(u) + c)
        else:
            dp_loss, dloss = _stenosis_loss(e, x, junctions, xprev, dt)
            res = p - dp_loss - alpha - wave - (beta + R1) * x
            dres = dpdA - (dloss + beta + R1) * sg * dqdA
            scale = ends.f[ib]
        if abs(res) <= ctl.tol * scale:
            return Ab, True, res
        Anew = Ab - res / dres
        if not (Anew > 0.0):
            Anew = 0.5 * Ab
        Ab = Anew
    return Ab, False, res


@njit(cache=True, error_model="numpy", inline="always")
def _advance_impedance(b, bpar, bstate, dt, x, pairs):
    """An impedance outlet's relaxation terms y_m, then its pairs' y'_j, over the step with the accepted
    outflow x (trapezoidal); the pairs unless `pairs` is None."""
    xp = bstate[b, 0]
    n_real = int(bpar[b, 2])
    for m in range(n_real):
        Rm = bpar[b, 3 + 2 * m]
        k = dt / (2.0 * bpar[b, 4 + 2 * m])
        bstate[b, 1 + m] = ((1.0 - k) * bstate[b, 1 + m] + k * Rm * (xp + x)) / (1.0 + k)
    for j in range(int(bpar[b, 3 + 2 * n_real]) if pairs is not None else 0):
        Rj, tauj = _pair_term(b, n_real, j, bpar)
        k = dt / (2.0 * tauj)
        i = 1 + n_real + 2 * j
        y = ((1.0 - k) * complex(bstate[b, i], bstate[b, i + 1]) + k * Rj * (xp + x)) / (1.0 + k)
        bstate[b, i] = y.real
        bstate[b, i + 1] = y.imag
    bstate[b, 0] = x


@njit(cache=True, error_model="numpy")
def boundary_update(An, Qn, A, Q, ends, junctions, boundaries, xprev, bstate, ctl, step, bqsum, bpsum, sub, pairs):
    """Every boundary end of the pass `sub`: prescribed flow, prescribed pressure, or an impedance outlet
    (Windkessel, resistance, structured tree: physics/boundary.py) whose relaxation terms are advanced
    implicitly, over sub.dt_fast (the step, or in the substep pass, for the ends of substepped segments,
    the substep). There a prescribed waveform is interpolated to t^n + theta dt_step and the cycle sums
    (bqsum, bpsum) take a 1/m share of each substep. `pairs`: `BoundaryArrays.pairs`, an argument of its
    own so that numba compiles this function without the pairs' code when it is None."""
    dt = sub.dt_fast
    bwave = boundaries.bwave
    for b in range(boundaries.bend.shape[0]):
        if sub.bfast[b] != sub.fast_pass:
            continue
        e = boundaries.bend[b]
        ib, i1, i2, sg = _end_node(ends.off, ends.nn, e)
        s = e // 2
        W = _outgoing_invariant(A, Q, ib, i1, sg, s, dt, ends)
        code = boundaries.bcode[b]
        wave = bwave[b, step + 1]
        if sub.theta < 1.0:
            wave = bwave[b, step] + sub.theta * (wave - bwave[b, step])
        if code == CODE_PRESSURE:
            Ab = wall_law.area_from_pressure(wave, 1.0 / ends.invA0[ib], ends.f[ib], ends.seg_law[s], ends.seg_p0[s])
            if Ab <= 0.0:  # no area has this pressure under the tube law
                _fail(ctl, BOUNDARY_NEWTON, b, step, wave)
                return
        else:
            Ab, converged, res = _boundary_newton(b, e, ib, s, sg, W, wave, A[ib], ends, junctions, boundaries, xprev,
                                                  bstate, ctl, dt, pairs)
            if not converged:
                _fail(ctl, BOUNDARY_NEWTON, b, step, res)
                return
        # the end state at the accepted area (for the Newton branches, the last evaluation's)
        u, q, dqdA, p, dpdA, c = _end_state(Ab, W, ib, s, sg, ends)
        An[ib] = Ab
        Qn[ib] = q
        x = sg * q
        if code == CODE_IMPEDANCE:
            _advance_impedance(b, boundaries.bpar, bstate, dt, x, pairs)
        xprev[e] = x
        bqsum[b] += x * sub.weight
        bpsum[b] += p * sub.weight


# ---- the step loop --------------------------------------------------------------------------------

@njit(cache=True)
def max_courant(A, Q, ends, seg_dt, out_seg):
    """max over nodes of dt |u +- c| / dx (dt each segment's own step), and the segment where it occurs."""
    worst = 0.0
    for s in range(ends.off.shape[0]):
        law = ends.seg_law[s]
        for i in range(ends.off[s], ends.off[s] + ends.nn[s]):
            c = wall_law.wave_speed(A[i], 1.0 / ends.invA0[i], ends.f[i], law, ends.rho)
            lam = (abs(Q[i] / A[i]) + c) * seg_dt[s] / ends.dx[s]
            if lam > worst or not math.isfinite(lam):
                worst = lam
                out_seg[0] = s
    return worst


@njit(cache=True)
def _store_sample(A, Q, An, Qn, w, k, probes, rec):
    """Sample k of the stored series: (1 - w) (A, Q) + w (An, Qn) at every probe (if `probes`) and node."""
    if probes:
        probe_i, probe_w, probe_A, probe_Q = rec.probe_i, rec.probe_w, rec.probe_A, rec.probe_Q
        for p in range(probe_i.shape[0]):
            i = probe_i[p]
            v = probe_w[p]
            probe_A[p, k] = ((1.0 - w) * ((1.0 - v) * A[i] + v * A[i + 1])
                             + w * ((1.0 - v) * An[i] + v * An[i + 1]))
            probe_Q[p, k] = ((1.0 - w) * ((1.0 - v) * Q[i] + v * Q[i + 1])
                             + w * ((1.0 - v) * Qn[i] + v * Qn[i + 1]))
    if rec.store_fields:
        field_A, field_Q = rec.field_A, rec.field_Q
        for i in range(A.shape[0]):
            field_A[k, i] = (1.0 - w) * A[i] + w * An[i]
            field_Q[k, i] = (1.0 - w) * Q[i] + w * Qn[i]


@njit(cache=True, inline="always")
def _record_before_step(A, Q, step, ks, rec):
    """The probes at this step (with rec.probe_every_step), and a stored sample due at t = 0; returns the
    next stored sample's index."""
    if rec.probe_every_step:
        # the arrays bound once: a namedtuple's attribute read inside the loop costs a reference count
        # increment and decrement at every iteration (see JS_W)
        probe_i, probe_w, probe_A, probe_Q = rec.probe_i, rec.probe_w, rec.probe_A, rec.probe_Q
        for p in range(probe_i.shape[0]):
            i = probe_i[p]
            w = probe_w[p]
            probe_A[p, step] = (1.0 - w) * A[i] + w * A[i + 1]
            probe_Q[p, step] = (1.0 - w) * Q[i] + w * Q[i + 1]
    if step == 0 and rec.store_t.shape[0] > 0 and rec.store_t[0] <= 0.0:
        _store_sample(A, Q, A, Q, 0.0, 0, not rec.probe_every_step, rec)
        return 1
    return ks


@njit(cache=True, inline="always")
def _record_after_step(A, Q, An, Qn, step, ks, rec, dt):
    """The stored samples that fall in (t^n, t^n+1]: the state interpolated between the two steps; returns
    the next stored sample's index."""
    t_next = (step + 1) * dt
    store_t = rec.store_t
    while ks < store_t.shape[0] and store_t[ks] <= t_next + 1e-9 * dt:
        _store_sample(A, Q, An, Qn, (store_t[ks] - step * dt) / dt, ks, not rec.probe_every_step, rec)
        ks += 1
    return ks


@njit(cache=True)
def _junction_buffers(jptr):
    """Scratch for the junction Newton: rows JS_W ... JS_DT, one column per end of the largest junction."""
    ne_max = 1
    for jn in range(jptr.shape[0] - 1):
        ne_max = max(ne_max, jptr[jn + 1] - jptr[jn])
    return np.empty((7, ne_max))


@njit(cache=True)
def _node_layout(grid, subs, dt):
    """Per-node copies of the per-segment data (NodeLayout), so that the interior passes are single loops:
    each segment's step (dt, or dt / m if substepped), lam = step / dx, the law, the friction
    coefficients, and the masks of interior nodes and of half points inside a segment. The network's pass
    leaves the substepped segments out of its masks (their nodes get the harmless half-point state and no
    positivity test; that pass's values there are overwritten); their own masks are the *_f pair."""
    off, nn = grid.off, grid.nn
    NT = off[-1] + nn[-1]
    seg_dt = np.empty(off.shape[0])
    lam_n = np.empty(NT)
    sqrt_law = np.empty(NT, dtype=np.bool_)
    krc_n = np.empty(NT)
    krs_n = np.empty(NT)
    interior = np.zeros(NT, dtype=np.bool_)
    half_valid = np.zeros(NT, dtype=np.bool_)
    for s in range(off.shape[0]):
        seg_dt[s] = dt / subs.m if subs.seg_fast[s] else dt
        for i in range(off[s], off[s] + nn[s]):
            lam_n[i] = seg_dt[s] / grid.dx[s]
            sqrt_law[i] = grid.seg_law[s] > 0
            krc_n[i] = grid.krc[s]
            krs_n[i] = grid.krs[s]
            interior[i] = i > off[s] and i < off[s] + nn[s] - 1
            half_valid[i] = i < off[s] + nn[s] - 1
    interior_f = interior.copy()
    half_valid_f = half_valid.copy()
    for s in subs.fast_segs:
        for i in range(off[s], off[s] + nn[s]):
            interior[i] = False
            half_valid[i] = False
    return NodeLayout(seg_dt, lam_n, sqrt_law, krc_n, krs_n, interior, half_valid, interior_f, half_valid_f)


@njit(cache=True, inline="always")
def _ends_pass(An, Qn, A, Q, ends, junctions, boundaries, state, rec, ctl, step, jbuf, sub):
    """The junctions, then the boundaries, of the pass `sub`; false on a failure (in ctl.status)."""
    couple_junctions(An, Qn, A, Q, ends, junctions, state.xprev, ctl, step, jbuf, sub)
    if ctl.status[0] == OK:
        boundary_update(An, Qn, A, Q, ends, junctions, boundaries, state.xprev, state.bstate, ctl, step, rec.bqsum,
                        rec.bpsum, sub, boundaries.pairs)
    return ctl.status[0] == OK


@njit(cache=True, inline="always")
def _substeps(A, Q, An, Qn, Ak, Qk, ends, junctions, boundaries, state, rec, ctl, subs, lay, lw, jbuf, step):
    """The substepped segments' m substeps of their interiors, junctions and boundaries, after the
    network's pass (whose values on them are replaced); Ak, Qk hold a substep's state (the substepped
    nodes at t^n + k dt / m, the others' ends at t^n). False on a failure (in ctl.status)."""
    m = subs.m
    dt_fast = ctl.dt / m
    for i in subs.copy_nodes:
        Ak[i] = A[i]
        Qk[i] = Q[i]
    for k in range(m):
        if k > 0:
            for s in subs.fast_segs:
                for i in range(ends.off[s], ends.off[s] + ends.nn[s]):
                    Ak[i] = An[i]
                    Qk[i] = Qn[i]
        worst = lax_wendroff_segments(Ak, Qk, An, Qn, 0.5 * dt_fast, lw, lay.interior_f, lay.half_valid_f, ends.off,
                                      ends.nn, subs.fast_segs)
        if not (worst > 0.0):
            _report_bad(An, lw, ends, lay.interior_f, lay.half_valid_f, step, ctl)
            return False
        sub = Substep(True, (k + 1.0) / m, dt_fast, 1.0 / m, subs.seg_fast, subs.jfast, subs.bfast)
        if not _ends_pass(An, Qn, Ak, Qk, ends, junctions, boundaries, state, rec, ctl, step, jbuf, sub):
            return False
    return True


@njit(cache=True)
def _step_arrays(grid, lay, NT):
    """The interiors' and the ends' groups (LaxWendroffArrays, EndArrays) of `grid` and the layout."""
    lw = LaxWendroffArrays(lay.lam, lay.sqrt_law, lay.krc, lay.krs, grid.invA0, grid.bco, grid.sqA0, grid.t1, grid.t2,
                           grid.invA0h, grid.bcoh, grid.sqA0h, grid.t1h, grid.t2h, 1.0 / grid.invA0h, np.empty(NT),
                           np.empty(NT), np.empty(NT), np.empty(NT))
    ends = EndArrays(grid.rho, grid.off, grid.nn, grid.dx, grid.seg_law, grid.seg_p0, grid.krc, grid.krs, grid.invA0,
                     grid.f, grid.c0, grid.a0r, grid.fr, grid.sqA0)
    return lw, ends


@njit(cache=True)
def run_steps(grid, junctions, boundaries, state, rec, ctl, subs):
    """Advance `ctl.nsteps` steps of size `ctl.dt` from `state`, the segments `subs.seg_fast` in
    `subs.m` substeps each. Stored samples are taken at the times
    `rec.store_t` (from 0, within the cycle), interpolated linearly between the two steps around each, so
    the time step need not divide the storage interval; with `rec.probe_every_step` the probes are recorded
    at every step instead (before it), else with the stored samples. The outcome is in `ctl.status`."""
    A, Q, An, Qn = state.A, state.Q, state.An, state.Qn
    dt = ctl.dt
    NT = A.shape[0]
    jbuf = _junction_buffers(junctions.jptr)
    lay = _node_layout(grid, subs, dt)
    lw, ends = _step_arrays(grid, lay, NT)
    one_step = Substep(False, 1.0, dt, 1.0, subs.seg_fast, subs.jfast, subs.bfast)
    seg_out = np.zeros(1, dtype=np.int64)
    Ak = A.copy()  # a substep's state
    Qk = Q.copy()
    ks = 0  # the next stored sample
    for step in range(ctl.nsteps):
        ks = _record_before_step(A, Q, step, ks, rec)
        if ctl.cfl_every > 0 and step % ctl.cfl_every == 0:
            cmax = max_courant(A, Q, ends, lay.seg_dt, seg_out)
            if not (cmax <= 1.0):
                _fail(ctl, CFL_VIOLATION, seg_out[0], step, cmax)
                return
        worst = lax_wendroff_interior(A, Q, An, Qn, 0.5 * dt, lw, lay.interior, lay.half_valid, 0, NT)
        if not (worst > 0.0):
            _report_bad(An, lw, ends, lay.interior, lay.half_valid, step, ctl)
            return
        if not _ends_pass(An, Qn, A, Q, ends, junctions, boundaries, state, rec, ctl, step, jbuf, one_step):
            return
        if subs.m > 1 and not _substeps(A, Q, An, Qn, Ak, Qk, ends, junctions, boundaries, state, rec, ctl, subs, lay,
                                        lw, jbuf, step):
            return
        ks = _record_after_step(A, Q, An, Qn, step, ks, rec, dt)
        # the new state becomes the current one (swap references; no copy)
        A, An = An, A
        Q, Qn = Qn, Q
    if ctl.nsteps % 2 == 1:
        # after an odd number of swaps the caller's arrays hold the previous state: copy back
        for i in range(A.shape[0]):
            An[i] = A[i]
            Qn[i] = Q[i]
