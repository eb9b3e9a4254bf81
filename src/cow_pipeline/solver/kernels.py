"""Compiled time stepping (numba). One call advances the whole network by a cycle's worth of steps.

Each step has two phases (as openBF): (1) the vessel interiors by the two-step Lax-Wendroff scheme
(2.19)-(2.21) from the state at t^n; (2) every vessel end, from the new interior values: the
outgoing Riemann invariant is extrapolated linearly from the two nearest interior nodes, and the end's
(A, q) solve the boundary model or, at a junction, mass conservation plus pressure continuity (with
a stenosis loss on any end) by Newton with a residual test. Segments whose own CFL bound is below the
step then take their remaining substeps, their junctions and boundaries solved at each (local time
stepping, solver/substeps.py). No Python runs per time step.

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


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _flux_source(A, Q, invA0, bco, sqA0, tap1, tap2, sqrt_law, krc, krs):
    """Momentum flux F2 = q^2/A + B(A) and source S2 = -K_R q/A + taper term (pure function).

    B = bco (s^3 - 1) (sqrt law, bco = f A0 / (3 rho)) or bco (s - 1) (olufsen, bco = f A0 / rho),
    s = sqrt(A/A0): `physics.wall.pressure_flux`; the taper term is `physics.wall.taper_source`.
    Branch-free (a select on `sqrt_law`) so that loops over nodes vectorise.
    """
    s = math.sqrt(A * invA0)
    s3 = s * s * s
    sm1 = s - 1.0
    B = bco * (s3 - 1.0 if sqrt_law else sm1)
    tap = (tap1 * (s3 - 1.0) + tap2 * (-2.0 * s3 + 3.0 * s * s - 1.0)) if sqrt_law else (tap1 * sm1 - tap2 * sm1 * sm1)
    u = Q / A
    F2 = Q * u + B
    S2 = -(krc + krs * s * sqA0) * u + tap
    return F2, S2


def _lax_wendroff(A, Q, An, Qn, lam, half_dt, sqrt_law, krc, krs, invA0, bco, sqA0, t1, t2,
                          invA0h, bcoh, sqA0h, t1h, t2h, A0h, interior, half_valid, F2, S2, Ah, Qh, lo, hi):
    """Richtmyer two-step Lax-Wendroff for the interior nodes of the nodes lo..hi-1 (the whole network, or
    one substepped segment) (thesis (2.19)-(2.21), with the full-step source dt/2 (S_{m+1/2} + S_{m-1/2})
    of Olufsen 2000).

    All segments are concatenated, so each pass is one vectorisable loop over every node: node
    fluxes, half-step values (index i is the point i + 1/2), half-step fluxes, update. Half points
    that straddle two segments (`half_valid` false) are given a harmless state and never used;
    segment end nodes are overwritten by the boundary/junction phase. Per-node arrays: lam = dt/dx,
    sqrt_law (bool), krc, krs. Returns the lowest A/A0 over the half points and interior nodes
    (<= 0 or NaN means the solution broke down).
    """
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
# the same, inlined where it runs once per substepped segment (a call with these 28 arrays costs about
# a microsecond, as much as a hundred cell updates); not cached itself: it is compiled into its caller
_lax_wendroff_inline = njit(fastmath=True, error_model="numpy", inline="always")(_lax_wendroff)


@njit(cache=True, fastmath=True, error_model="numpy")
def lax_wendroff_segments(A, Q, An, Qn, lam, half_dt, sqrt_law, krc, krs, invA0, bco, sqA0, t1, t2, invA0h, bcoh,
                          sqA0h, t1h, t2h, A0h, interior, half_valid, F2, S2, Ah, Qh, segs, off, nn):
    """`lax_wendroff_interior` for each segment of `segs` (the substepped ones), in one call."""
    worst = 1.0
    for s in segs:
        worst = min(worst, _lax_wendroff_inline(A, Q, An, Qn, lam, half_dt, sqrt_law, krc, krs, invA0, bco, sqA0,
                                                t1, t2, invA0h, bcoh, sqA0h, t1h, t2h, A0h, interior, half_valid, F2,
                                                S2, Ah, Qh, off[s], off[s] + nn[s]))
    return worst


@njit(cache=True)
def _report_bad(An, Ah, invA0, invA0h, interior, half_valid, off, nn, step, status, fstatus):
    """Find the first node or half point whose area is not positive (or NaN) and record it."""
    for s in range(off.shape[0]):
        for i in range(off[s], off[s] + nn[s]):
            bad_half = half_valid[i] and not (Ah[i] * invA0h[i] > 0.0)
            bad_node = interior[i] and not (An[i] * invA0[i] > 0.0)
            if bad_half or bad_node:
                status[0] = BAD_AREA
                status[1] = s
                status[2] = step
                status[3] = i - off[s]
                fstatus[0] = Ah[i] if bad_half else An[i]
                return
    status[0] = BAD_AREA
    status[1] = 0
    status[2] = step
    fstatus[0] = math.nan


@njit(cache=True, inline="always")
def _c(A, invA0, f, law, rho):
    return wall_law.wave_speed(A, 1.0 / invA0, f, law, rho)


@njit(cache=True)
def _end_node(off, nn, end):
    s = end // 2
    if end % 2 == 0:
        return off[s], off[s] + 1, off[s] + 2, -1.0
    last = off[s] + nn[s] - 1
    return last, last - 1, last - 2, 1.0


@njit(cache=True, error_model="numpy", inline="always")
def _invariant_and_source(A, Q, invA0, f, a0r, fr, law, rho, kc, ks, sg, c0, sqA0):
    """W = u + sg Phi(A) at a node, the speed u + sg c of its characteristic, and the rate of change of W
    along it: S_W = -K_R u/A - (1/rho) dp/dx|_A + sg (u + sg c) dPhi/dx|_A, where the x-derivatives at
    fixed A come from the taper (a0r = A0'/A0, fr = f'/f). S_W vanishes for a tapered vessel at rest."""
    s = math.sqrt(A * invA0)
    sl = s if law > 0 else 1.0 / s
    c = c0 * math.sqrt(sl)  # c^2 = f s^L / (2 rho) = c0^2 s^L
    invA = 1.0 / A
    u = Q * invA
    W = u + sg * 4.0 * law * (c - c0)
    lam = u + sg * c
    dpdx = f * (law * fr * (sl - 1.0) - 0.5 * sl * a0r)
    dphidx = 4.0 * law * (c * (0.5 * fr - 0.25 * law * a0r) - c0 * 0.5 * fr)
    SW = -(kc + ks * s * sqA0) * u * invA - dpdx / rho + sg * lam * dphidx
    return W, lam, SW


@njit(cache=True, error_model="numpy")
def _outgoing_invariant(A, Q, ib, i1, i2, sg, invA0, f, a0r, fr, law, rho, kc, ks, dt, dx, c0, sqA0):
    """The outgoing Riemann invariant at a vessel end at t^{n+1}: traced back along its characteristic to
    the foot at t^n, where W and its source S_W are interpolated linearly between the end node and its
    neighbour: W^{n+1} = W(foot) + dt S_W(foot).

    Why linear: extrapolating W from the new interior values (2 W_1 - W_2) amplified waves trapped
    between reflecting ends by ~0.8 % per round trip, and quadratic (Beam-Warming) interpolation at the
    foot still by ~0.2 %; linear interpolation only dissipates (energy falls monotonically, see
    tests/accuracy/test_linear_waves.py). Its O(dx^2) error per step acts only while a characteristic
    crosses the last cell, so the scheme stays second order (tests/accuracy/test_convergence_order.py).
    Leaving S_W out (taper, friction) would make it first order."""
    Wb, lam, Sb = _invariant_and_source(A[ib], Q[ib], invA0[ib], f[ib], a0r[ib], fr[ib], law, rho, kc, ks, sg,
                                        c0[ib], sqA0[ib])
    W1, lam1, S1 = _invariant_and_source(A[i1], Q[i1], invA0[i1], f[i1], a0r[i1], fr[i1], law, rho, kc, ks, sg,
                                         c0[i1], sqA0[i1])
    nu = abs(lam) * dt / dx  # distance of the foot from the end, in cells
    Wfoot = Wb + nu * (W1 - Wb)
    Sfoot = Sb + nu * (S1 - Sb)
    return Wfoot + dt * Sfoot


@njit(cache=True, error_model="numpy", inline="always")
def _stenosis_loss(e, x, loss_a, loss_b, loss_c, xprev, dt):
    """Young-Tsai loss on end e for the flow x through it (thesis (6.1), dq/dt by a backward difference):
    (dp, d dp / dx)."""
    ax = abs(x)
    dp = loss_a[e] * x + loss_b[e] * x * ax + loss_c[e] * (x - xprev[e]) / dt
    return dp, loss_a[e] + 2.0 * loss_b[e] * ax + loss_c[e] / dt


@njit(cache=True, error_model="numpy", inline="always")
def _end_state(Ak, W, invA0, f, law, rho, sg, p0, c0):
    """At a vessel end with outgoing invariant W = u + sg Phi(A): u, q = A u, dq/dA = u - sg c,
    p(A), dp/dA = rho c^2 / A and c (two square roots; c0 = sqrt(f / (2 rho)) given)."""
    s = math.sqrt(Ak * invA0)
    sl = s if law > 0 else 1.0 / s
    c2 = c0 * c0 * sl
    c = math.sqrt(c2)
    u = W - sg * 4.0 * law * (c - c0)
    p = p0 + law * f * (sl - 1.0)
    return u, Ak * u, u - sg * c, p, rho * c2 / Ak, c


@njit(cache=True, error_model="numpy")
def couple_junctions(An, Qn, A, Q, off, nn, dx, seg_law, seg_p0, krc, krs, invA0, f, a0r, fr, c0, sqA0, rho, dt,
                     total_pressure, jptr, jend,
                     loss_a, loss_b, loss_c, xprev, tol, maxit, status, fstatus, step, Wbuf, Abuf, Dbuf, Rbuf,
                     Mbuf, Qbuf, Tbuf, sub):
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
    for jn in range(jptr.shape[0] - 1):
        if sub.jfast[jn] != sub.fast_pass:
            continue
        k0 = jptr[jn]
        ne = jptr[jn + 1] - k0
        for k in range(ne):
            e = jend[k0 + k]
            ib, i1, i2, sg = _end_node(off, nn, e)
            sgm = e // 2
            if sub.seg_fast[sgm]:
                Wbuf[k] = _outgoing_invariant(A, Q, ib, i1, i2, sg, invA0, f, a0r, fr, seg_law[sgm], rho, krc[sgm],
                                              krs[sgm], sub.dt_fast, dx[sgm], c0, sqA0)
                Tbuf[k] = sub.dt_fast
            else:
                Wbuf[k] = _outgoing_invariant(A, Q, ib, i1, i2, sg, invA0, f, a0r, fr, seg_law[sgm], rho, krc[sgm],
                                              krs[sgm], dt, dx[sgm], c0, sqA0)
                Tbuf[k] = dt
                if sub.theta < 1.0:
                    W0, _, _ = _invariant_and_source(A[ib], Q[ib], invA0[ib], f[ib], a0r[ib], fr[ib], seg_law[sgm],
                                                     rho, krc[sgm], krs[sgm], sg, c0[ib], sqA0[ib])
                    Wbuf[k] = W0 + sub.theta * (Wbuf[k] - W0)
                    Tbuf[k] = sub.theta * dt
            Abuf[k] = A[ib]
        converged = False
        r0 = 0.0
        for it in range(maxit):
            r0 = 0.0
            qscale = 0.0
            pscale = 0.0
            P0 = 0.0
            g0 = 0.0
            rmax_p = 0.0
            for k in range(ne):
                e = jend[k0 + k]
                ib, i1, i2, sg = _end_node(off, nn, e)
                s = e // 2
                Ak = Abuf[k]
                u, q, dqdA, p, dpdA, c = _end_state(Ak, Wbuf[k], invA0[ib], f[ib], seg_law[s], rho, sg, seg_p0[s],
                                                    c0[ib])
                x = sg * q  # flow into the node through this end
                Qbuf[k] = q
                r0 += x
                qscale += Ak * (abs(u) + c)  # the flux scale: q = A (W - Phi) cancels to ~eps A c
                pscale = max(pscale, f[ib])
                dp_loss, dloss = _stenosis_loss(e, x, loss_a, loss_b, loss_c, xprev, Tbuf[k])
                Pk = p - dp_loss
                dPk = dpdA - dloss * sg * dqdA
                if total_pressure:
                    # p + rho u^2 / 2 is continuous: no energy is made at the node (Formaggia et al. 2003)
                    Pk += 0.5 * rho * u * u
                    dPk += rho * u * (dqdA - u) / Ak  # du/dA = (dq/dA - u) / A
                Mbuf[k] = sg * dqdA
                if k == 0:
                    P0 = Pk
                    g0 = dPk
                else:
                    Rbuf[k] = P0 - Pk
                    Dbuf[k] = -dPk
                    rmax_p = max(rmax_p, abs(P0 - Pk))
            if abs(r0) <= tol * qscale and rmax_p <= tol * pscale:
                converged = True
                break
            sum_m_over_d = 0.0
            sum_mr_over_d = 0.0
            for k in range(1, ne):
                sum_m_over_d += Mbuf[k] / Dbuf[k]
                sum_mr_over_d += Mbuf[k] * Rbuf[k] / Dbuf[k]
            d0 = (-r0 + sum_mr_over_d) / (Mbuf[0] - g0 * sum_m_over_d)
            for k in range(ne):
                step_k = d0 if k == 0 else (-Rbuf[k] - g0 * d0) / Dbuf[k]
                Anew = Abuf[k] + step_k
                if not (Anew > 0.0):
                    Anew = 0.5 * Abuf[k]
                Abuf[k] = Anew
        if not converged:
            status[0] = JUNCTION_NEWTON
            status[1] = jn
            status[2] = step
            fstatus[0] = r0
            return
        for k in range(ne):  # the converged iterate: its flows were kept by the last evaluation
            e = jend[k0 + k]
            if sub.theta < 1.0 and not sub.seg_fast[e // 2]:
                continue  # a one-step end inside the step: its state is the one at t^{n+1}
            ib, i1, i2, sg = _end_node(off, nn, e)
            An[ib] = Abuf[k]
            Qn[ib] = Qbuf[k]
            xprev[e] = sg * Qbuf[k]


@njit(cache=True, error_model="numpy")
def boundary_update(An, Qn, A, Q, off, nn, dx, seg_law, seg_p0, krc, krs, invA0, f, a0r, fr, c0, sqA0, rho, dt,
                    bend, bcode,
                    bpar, bstate,
                    bwave, loss_a, loss_b, loss_c, xprev, tol, maxit, status, fstatus, step, bqsum, bpsum, sub):
    """Every boundary end of the pass `sub`: prescribed flow, prescribed pressure, or an impedance outlet
    (Windkessel, resistance, structured tree: physics/boundary.py) whose relaxation terms are advanced
    implicitly. In the substep pass (the ends of substepped segments) dt is the substep, a prescribed
    waveform is interpolated to t^n + theta dt_step and the cycle sums take a 1/m share of each substep."""
    for b in range(bend.shape[0]):
        if sub.bfast[b] != sub.fast_pass:
            continue
        e = bend[b]
        ib, i1, i2, sg = _end_node(off, nn, e)
        s = e // 2
        law = seg_law[s]
        W = _outgoing_invariant(A, Q, ib, i1, i2, sg, invA0, f, a0r, fr, law, rho, krc[s], krs[s], dt, dx[s], c0,
                                sqA0)
        code = bcode[b]
        wave = bwave[b, step + 1]
        if sub.theta < 1.0:
            wave = bwave[b, step] + sub.theta * (wave - bwave[b, step])
        if code == CODE_PRESSURE:
            pb = wave
            Ab = wall_law.area_from_pressure(pb, 1.0 / invA0[ib], f[ib], law, seg_p0[s])
            if Ab <= 0.0:  # no area has this pressure under the tube law
                status[0] = BOUNDARY_NEWTON
                status[1] = b
                status[2] = step
                fstatus[0] = pb
                return
        else:
            # scalar Newton on the end area
            if code == CODE_FLOW:
                alpha = 0.0
                beta = 0.0
                R1 = 0.0
            else:  # CODE_IMPEDANCE: p = p_out + R_inf x + sum_m y_m, tau_m y_m' = R_m x - y_m (trapezoidal)
                R1 = bpar[b, 0]
                alpha = bpar[b, 1]
                beta = 0.0
                xp = bstate[b, 0]
                for m in range(int(bpar[b, 2])):
                    Rm = bpar[b, 3 + 2 * m]
                    k = dt / (2.0 * bpar[b, 4 + 2 * m])
                    alpha += ((1.0 - k) * bstate[b, 1 + m] + k * Rm * xp) / (1.0 + k)
                    beta += k * Rm / (1.0 + k)
            Ab = A[ib]
            converged = False
            res = 0.0
            for it in range(maxit):
                u, q, dqdA, p, dpdA, c = _end_state(Ab, W, invA0[ib], f[ib], law, rho, sg, seg_p0[s], c0[ib])
                x = sg * q  # outflow through the boundary node
                if code == CODE_FLOW:
                    res = x + wave
                    dres = sg * dqdA
                    scale = abs(wave) + Ab * (abs(u) + c)
                else:
                    dp_loss, dloss = _stenosis_loss(e, x, loss_a, loss_b, loss_c, xprev, dt)
                    res = p - dp_loss - alpha - (beta + R1) * x
                    dres = dpdA - (dloss + beta + R1) * sg * dqdA
                    scale = f[ib]
                if abs(res) <= tol * scale:
                    converged = True
                    break
                Anew = Ab - res / dres
                if not (Anew > 0.0):
                    Anew = 0.5 * Ab
                Ab = Anew
            if not converged:
                status[0] = BOUNDARY_NEWTON
                status[1] = b
                status[2] = step
                fstatus[0] = res
                return
        # the end state at the accepted area (for the Newton branches, the last evaluation's)
        u, q, dqdA, p, dpdA, c = _end_state(Ab, W, invA0[ib], f[ib], law, rho, sg, seg_p0[s], c0[ib])
        An[ib] = Ab
        Qn[ib] = q
        x = sg * q
        if code == CODE_IMPEDANCE:
            xp = bstate[b, 0]
            for m in range(int(bpar[b, 2])):
                Rm = bpar[b, 3 + 2 * m]
                k = dt / (2.0 * bpar[b, 4 + 2 * m])
                bstate[b, 1 + m] = ((1.0 - k) * bstate[b, 1 + m] + k * Rm * (xp + x)) / (1.0 + k)
            bstate[b, 0] = x
        xprev[e] = x
        bqsum[b] += x * sub.weight
        bpsum[b] += p * sub.weight


@njit(cache=True)
def max_courant(A, Q, off, nn, dx, seg_law, invA0, f, rho, seg_dt, out_seg):
    """max over nodes of dt |u +- c| / dx (dt each segment's own step), and the segment where it occurs."""
    worst = 0.0
    for s in range(off.shape[0]):
        law = seg_law[s]
        for i in range(off[s], off[s] + nn[s]):
            lam = (abs(Q[i] / A[i]) + _c(A[i], invA0[i], f[i], law, rho)) * seg_dt[s] / dx[s]
            if lam > worst or not math.isfinite(lam):
                worst = lam
                out_seg[0] = s
    return worst


@njit(cache=True)
def _store_sample(A, Q, An, Qn, w, k, probe_i, probe_w, probes, probe_A, probe_Q, field_A, field_Q, store_fields):
    """Sample k of the stored series: (1 - w) (A, Q) + w (An, Qn) at every probe (if `probes`) and node."""
    if probes:
        for p in range(probe_i.shape[0]):
            i = probe_i[p]
            v = probe_w[p]
            probe_A[p, k] = (1.0 - w) * ((1.0 - v) * A[i] + v * A[i + 1]) + w * ((1.0 - v) * An[i] + v * An[i + 1])
            probe_Q[p, k] = (1.0 - w) * ((1.0 - v) * Q[i] + v * Q[i + 1]) + w * ((1.0 - v) * Qn[i] + v * Qn[i + 1])
    if store_fields:
        for i in range(A.shape[0]):
            field_A[k, i] = (1.0 - w) * A[i] + w * An[i]
            field_Q[k, i] = (1.0 - w) * Q[i] + w * Qn[i]


# The step's arrays, grouped by what they describe (numba takes named tuples of arrays as they are).
GridArrays = namedtuple("GridArrays", "rho off nn dx seg_law seg_p0 krc krs invA0 f dA0 df bco sqA0 t1 t2 invA0h "
                                      "bcoh sqA0h t1h t2h")
JunctionArrays = namedtuple("JunctionArrays", "total_pressure jptr jend loss_a loss_b loss_c")
BoundaryArrays = namedtuple("BoundaryArrays", "bend bcode bpar bwave")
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


@njit(cache=True)
def run_steps(grid, junctions, boundaries, state, rec, ctl, subs):
    """Advance `ctl.nsteps` steps of size `ctl.dt` from `state`, the segments `subs.seg_fast` in
    `subs.m` substeps each. Stored samples are taken at the times
    `rec.store_t` (from 0, within the cycle), interpolated linearly between the two steps around each, so
    the time step need not divide the storage interval; with `rec.probe_every_step` the probes are recorded
    at every step instead (before it), else with the stored samples. The outcome is in `ctl.status`."""
    return _run_steps(state.A, state.Q, state.An, state.Qn, ctl.nsteps, ctl.dt, grid.rho, grid.off, grid.nn, grid.dx,
                      grid.seg_law, grid.seg_p0, grid.krc, grid.krs, grid.invA0, grid.f, grid.dA0, grid.df, grid.bco,
                      grid.sqA0, grid.t1, grid.t2, grid.invA0h, grid.bcoh, grid.sqA0h, grid.t1h, grid.t2h,
                      junctions.total_pressure, junctions.jptr, junctions.jend, junctions.loss_a, junctions.loss_b,
                      junctions.loss_c, state.xprev, boundaries.bend, boundaries.bcode, boundaries.bpar, state.bstate,
                      boundaries.bwave, rec.bqsum, rec.bpsum, rec.probe_i, rec.probe_w, rec.probe_every_step,
                      rec.store_t, rec.probe_A, rec.probe_Q, rec.field_A, rec.field_Q, rec.store_fields, ctl.tol,
                      ctl.maxit, ctl.cfl_every, ctl.status, ctl.fstatus, subs)


@njit(cache=True)
def _junction_buffers(jptr):
    """Scratch for the junction Newton: one entry per end of the largest junction (W, A, D, R, M, q, dt)."""
    ne_max = 1
    for jn in range(jptr.shape[0] - 1):
        ne_max = max(ne_max, jptr[jn + 1] - jptr[jn])
    return (np.empty(ne_max), np.empty(ne_max), np.empty(ne_max), np.empty(ne_max), np.empty(ne_max),
            np.empty(ne_max), np.empty(ne_max))


@njit(cache=True)
def _node_layout(off, nn, dx, seg_law, krc, krs, subs, dt):
    """Per-node copies of the per-segment data, so that the interior passes are single loops: each
    segment's step (dt, or dt / m if substepped), lam = step / dx, the law, the friction coefficients,
    and the masks of interior nodes and of half points inside a segment. The network's pass leaves the
    substepped segments out of its masks (their nodes get the harmless half-point state and no positivity
    test; that pass's values there are overwritten); their own masks are the *_f pair."""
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
            lam_n[i] = seg_dt[s] / dx[s]
            sqrt_law[i] = seg_law[s] > 0
            krc_n[i] = krc[s]
            krs_n[i] = krs[s]
            interior[i] = i > off[s] and i < off[s] + nn[s] - 1
            half_valid[i] = i < off[s] + nn[s] - 1
    interior_f = interior.copy()
    half_valid_f = half_valid.copy()
    for s in subs.fast_segs:
        for i in range(off[s], off[s] + nn[s]):
            interior[i] = False
            half_valid[i] = False
    return seg_dt, lam_n, sqrt_law, krc_n, krs_n, interior, half_valid, interior_f, half_valid_f


@njit(cache=True)
def _run_steps(A, Q, An, Qn, nsteps, dt, rho, off, nn, dx, seg_law, seg_p0, krc, krs,
               invA0, f, dA0, df, bco, sqA0, t1, t2, invA0h, bcoh, sqA0h, t1h, t2h,
               total_pressure, jptr, jend, loss_a, loss_b, loss_c, xprev,
               bend, bcode, bpar, bstate, bwave, bqsum, bpsum,
               probe_i, probe_w, probe_every_step, store_t, probe_A, probe_Q, field_A, field_Q, store_fields,
               tol, maxit, cfl_every, status, fstatus, subs):
    """`run_steps` with the arrays unpacked (the compiled loop)."""
    Wbuf, Abuf, Dbuf, Rbuf, Mbuf, Qbuf, Tbuf = _junction_buffers(jptr)
    seg_out = np.zeros(1, dtype=np.int64)
    NT = A.shape[0]
    F2 = np.empty(NT)
    S2 = np.empty(NT)
    Ah = np.empty(NT)
    Qh = np.empty(NT)
    A0h = 1.0 / invA0h
    c0 = np.sqrt(f / (2.0 * rho))
    a0r = dA0 * invA0  # A0'/A0 and f'/f, for the outgoing invariants' taper source
    fr = df / f
    m = subs.m
    dt_fast = dt / m
    seg_dt, lam_n, sqrt_law, krc_n, krs_n, interior, half_valid, interior_f, half_valid_f = _node_layout(
        off, nn, dx, seg_law, krc, krs, subs, dt)
    one_step = Substep(False, 1.0, dt, 1.0, subs.seg_fast, subs.jfast, subs.bfast)
    Ak = A.copy()  # a substep's state: the substepped nodes at t^n + k dt / m, the others' ends at t^n
    Qk = Q.copy()
    ks = 0  # the next stored sample
    for step in range(nsteps):
        if probe_every_step:
            for p in range(probe_i.shape[0]):
                i = probe_i[p]
                w = probe_w[p]
                probe_A[p, step] = (1.0 - w) * A[i] + w * A[i + 1]
                probe_Q[p, step] = (1.0 - w) * Q[i] + w * Q[i + 1]
        if step == 0 and store_t.shape[0] > 0 and store_t[0] <= 0.0:
            _store_sample(A, Q, A, Q, 0.0, 0, probe_i, probe_w, not probe_every_step, probe_A, probe_Q, field_A,
                          field_Q, store_fields)
            ks = 1
        if cfl_every > 0 and step % cfl_every == 0:
            cmax = max_courant(A, Q, off, nn, dx, seg_law, invA0, f, rho, seg_dt, seg_out)
            if not (cmax <= 1.0):
                status[0] = CFL_VIOLATION
                status[1] = seg_out[0]
                status[2] = step
                fstatus[0] = cmax
                return
        worst = lax_wendroff_interior(A, Q, An, Qn, lam_n, 0.5 * dt, sqrt_law, krc_n, krs_n, invA0, bco, sqA0, t1,
                                      t2, invA0h, bcoh, sqA0h, t1h, t2h, A0h, interior, half_valid, F2, S2, Ah, Qh, 0,
                                      NT)
        if not (worst > 0.0):
            _report_bad(An, Ah, invA0, invA0h, interior, half_valid, off, nn, step, status, fstatus)
            return
        couple_junctions(An, Qn, A, Q, off, nn, dx, seg_law, seg_p0, krc, krs, invA0, f, a0r, fr, c0, sqA0, rho, dt,
                         total_pressure, jptr, jend,
                         loss_a, loss_b, loss_c, xprev, tol, maxit, status, fstatus, step, Wbuf, Abuf, Dbuf,
                         Rbuf, Mbuf, Qbuf, Tbuf, one_step)
        if status[0] != OK:
            return
        boundary_update(An, Qn, A, Q, off, nn, dx, seg_law, seg_p0, krc, krs, invA0, f, a0r, fr, c0, sqA0, rho, dt,
                        bend, bcode,
                        bpar, bstate,
                        bwave, loss_a, loss_b, loss_c, xprev, tol, maxit, status, fstatus, step, bqsum, bpsum,
                        one_step)
        if status[0] != OK:
            return
        if m > 1:
            # the substepped segments: m substeps of their interiors, junctions and boundaries
            for i in subs.copy_nodes:
                Ak[i] = A[i]
                Qk[i] = Q[i]
            for k in range(m):
                if k > 0:
                    for s in subs.fast_segs:
                        for i in range(off[s], off[s] + nn[s]):
                            Ak[i] = An[i]
                            Qk[i] = Qn[i]
                worst = lax_wendroff_segments(Ak, Qk, An, Qn, lam_n, 0.5 * dt_fast, sqrt_law, krc_n, krs_n, invA0, bco,
                                              sqA0, t1, t2, invA0h, bcoh, sqA0h, t1h, t2h, A0h, interior_f,
                                              half_valid_f, F2, S2, Ah, Qh, subs.fast_segs, off, nn)
                if not (worst > 0.0):
                    _report_bad(An, Ah, invA0, invA0h, interior_f, half_valid_f, off, nn, step, status, fstatus)
                    return
                sub = Substep(True, (k + 1.0) / m, dt_fast, 1.0 / m, subs.seg_fast, subs.jfast, subs.bfast)
                couple_junctions(An, Qn, Ak, Qk, off, nn, dx, seg_law, seg_p0, krc, krs, invA0, f, a0r, fr, c0, sqA0,
                                 rho, dt, total_pressure, jptr, jend, loss_a, loss_b, loss_c, xprev, tol, maxit,
                                 status, fstatus, step, Wbuf, Abuf, Dbuf, Rbuf, Mbuf, Qbuf, Tbuf, sub)
                if status[0] == OK:
                    boundary_update(An, Qn, Ak, Qk, off, nn, dx, seg_law, seg_p0, krc, krs, invA0, f, a0r, fr, c0,
                                    sqA0, rho, dt_fast, bend, bcode, bpar, bstate, bwave, loss_a, loss_b, loss_c, xprev,
                                    tol, maxit, status, fstatus, step, bqsum, bpsum, sub)
                if status[0] != OK:
                    return
        # stored samples that fall in (t^n, t^n+1]: the state interpolated between the two steps
        t_next = (step + 1) * dt
        while ks < store_t.shape[0] and store_t[ks] <= t_next + 1e-9 * dt:
            _store_sample(A, Q, An, Qn, (store_t[ks] - step * dt) / dt, ks, probe_i, probe_w, not probe_every_step,
                          probe_A, probe_Q, field_A, field_Q, store_fields)
            ks += 1
        # the new state becomes the current one (swap references; no copy)
        A, An = An, A
        Q, Qn = Qn, Q
    if nsteps % 2 == 1:
        # after an odd number of swaps the caller's arrays hold the previous state: copy back
        for i in range(A.shape[0]):
            An[i] = A[i]
            Qn[i] = Q[i]
