"""The grid: topology resolved once, everything flattened into arrays for the compiled kernels.

A vessel becomes one or more *segments* (an interior stenosis splits it at the lesion, joined by a
two-end junction that carries the Young-Tsai loss). Each segment has n >= 5 equally spaced nodes;
nodes of all segments are concatenated, with per-node wall data (A0, f, taper coefficients) and
the same at the half points j + 1/2 (stored at index j). A segment end is `2 s + e` (e = 0 at x = 0,
e = 1 at x = L). Junctions list their ends (CSR arrays); boundaries name their end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..physics import boundary as bc
from ..physics.friction import friction_coefficients
from ..physics.stenosis import young_tsai
from ..physics import wall as wall_law
from ..physics.wall import LAW_SIGN, taper_coefficients
from .budget import check_grid

MIN_NODES = 5
# the fewest cells a vessel may have: each end extrapolates its outgoing characteristic from the two
# nearest interior nodes (kernels._end_node), so both ends need two interior nodes of their own
MIN_SHORT_CELLS = 3


@dataclass(frozen=True, kw_only=True)
class Segment:
    vessel: int  # index into case.network.vessels
    x0_cm: float  # position of its x = 0 along the vessel
    x1_cm: float
    n: int

    @property
    def dx_cm(self) -> float:
        return (self.x1_cm - self.x0_cm) / (self.n - 1)


@dataclass(frozen=True, kw_only=True)
class Probe:
    vessel: str
    x_cm: float
    index: int  # global node index i: value = (1 - w) v[i] + w v[i + 1]
    weight: float


def vessel_cells(v, settings) -> int:
    """Cells of a vessel: its own n_nodes - 1 when given (at least MIN_SHORT_CELLS: a short vessel that
    short_vessels.py gave fewer cells so it does not set the network's step), else round(L / dz), or more
    where the area changes by more than max_area_change_per_cell per cell, at least MIN_NODES - 1."""
    if v.n_nodes:
        return max(MIN_SHORT_CELLS, v.n_nodes - 1)
    dlnA = abs(2.0 * math.log(v.r_distal_cm / v.r_proximal_cm))
    return max(MIN_NODES - 1, round(v.length_cm / settings.dz_cm),
               math.ceil(dlnA / settings.max_area_change_per_cell - 1e-9))


def split_into_segments(case) -> tuple[list[Segment], list[list[int]], dict, list[list[int]]]:
    """Each vessel's segments (an interior stenosis cuts a vessel at the lesion) and its cell counts
    (dz, or enough cells that the area changes by at most max_area_change_per_cell per cell), the
    stenoses' Young-Tsai losses (6.1) per segment end, and the two-end junctions joining the pieces.

    Returns (segments, segment ids per vessel, {end: (viscous, turbulent, inertance)}, internal junctions)."""
    settings = case.solver
    blood = case.blood
    segments: list[Segment] = []
    seg_of_vessel: list[list[int]] = []
    end_losses: dict[int, tuple[float, float, float]] = {}
    internal_junctions: list[list[int]] = []
    for vi, v in enumerate(case.network.vessels):
        cuts = sorted(s.position_fraction * v.length_cm for s in v.stenoses
                      if s.at == "interior" and s.area_reduction > 0)
        bounds = [0.0] + cuts + [v.length_cm]
        n_total_cells = vessel_cells(v, settings)
        floor = min(MIN_NODES - 1, n_total_cells) if v.n_nodes else MIN_NODES - 1
        ids = []
        for a, b in zip(bounds[:-1], bounds[1:]):
            if b - a <= 0:
                raise InputError("two interior stenoses at the same position", source=case.source,
                                 field=f"vessels[{v.name}].stenoses")
            cells = max(floor, round(n_total_cells * (b - a) / v.length_cm))
            ids.append(len(segments))
            segments.append(Segment(vessel=vi, x0_cm=a, x1_cm=b, n=cells + 1))
        seg_of_vessel.append(ids)
        for a, b in zip(ids[:-1], ids[1:]):
            internal_junctions.append([2 * a + 1, 2 * b + 0])
        for s in v.stenoses:
            if s.area_reduction <= 0:
                continue  # the control case: no lesion
            if s.at == "inlet":
                end, x = 2 * ids[0] + 0, 0.0
            elif s.at == "outlet":
                end, x = 2 * ids[-1] + 1, v.length_cm
            else:
                xc = s.position_fraction * v.length_cm
                k = next(i for i, sid in enumerate(ids) if abs(segments[sid].x0_cm - xc) < 1e-12)
                end, x = 2 * ids[k] + 0, xc
            rp = float(v.r0_cm(x))
            loss = young_tsai(r_p_cm=rp, area_reduction=s.area_reduction, length_cm=s.length_fraction *
                              v.length_cm, mu_g_cm_s=blood.viscosity_g_cm_s, rho_g_cm3=blood.density_g_cm3,
                              Kt=s.Kt, Ku=s.Ku)
            a0, b0, c0 = end_losses.get(end, (0.0, 0.0, 0.0))
            end_losses[end] = (a0 + loss.viscous_dyn_s_cm5, b0 + loss.turbulent_dyn_s2_cm8,
                               c0 + loss.inertance_g_cm4)
    return segments, seg_of_vessel, end_losses, internal_junctions


@dataclass(frozen=True)
class WallArrays:
    """Wall data at a set of points: A0 [cm^2], f [dyn/cm^2], the taper source coefficients of (2.17),
    dA0/dx [cm] and df/dx [dyn/cm^3]."""

    A0: np.ndarray
    f: np.ndarray
    t1: np.ndarray
    t2: np.ndarray
    dA0: np.ndarray
    df: np.ndarray


class Grid:
    """Arrays for the kernels plus the maps back to vessels and positions. Built in stages, each a named
    builder: segments, node arrays, wall data, junctions, boundaries, probes."""

    def __init__(self, case):
        self.case = case
        self.rho = case.blood.density_g_cm3
        self.segments, self.seg_of_vessel, self.end_losses, internal_junctions = split_into_segments(case)
        check_grid(case, self.segments)  # before any array of the grid's size exists
        self._build_node_arrays()
        self._build_wall_arrays()
        self._build_junctions(internal_junctions)
        self._build_boundaries()
        self._build_probes()

    def _build_node_arrays(self) -> None:
        """Offsets, spacing, wall law, reference pressure and friction per segment; node positions."""
        case, segments, vessels = self.case, self.segments, self.case.network.vessels
        nn = np.array([s.n for s in segments], dtype=np.int64)
        off = np.zeros(len(segments), dtype=np.int64)
        off[1:] = np.cumsum(nn)[:-1]
        self.off, self.nn, self.n_nodes_total = off, nn, int(nn.sum())
        self.dx = np.array([s.dx_cm for s in segments])
        self.seg_law = np.array([LAW_SIGN[vessels[s.vessel].wall.law] for s in segments], dtype=np.int64)
        self.seg_p0 = np.array([vessels[s.vessel].p0_dyn_cm2 for s in segments])
        kr = [friction_coefficients(vessels[s.vessel].friction, case.blood.nu_cm2_s, case.period_s)
              for s in segments]
        self.krc = np.array([k[0] for k in kr])
        self.krs = np.array([k[1] for k in kr])
        x_node = np.zeros(self.n_nodes_total)  # position along the vessel
        x_half = np.zeros(self.n_nodes_total)
        for si, s in enumerate(segments):
            o = off[si]
            x_node[o:o + s.n] = np.linspace(s.x0_cm, s.x1_cm, s.n)
            x_half[o:o + s.n - 1] = 0.5 * (x_node[o:o + s.n - 1] + x_node[o + 1:o + s.n])
            x_half[o + s.n - 1] = x_node[o + s.n - 1]
        self.x_node, self.x_half = x_node, x_half

    def wall_at(self, xs: np.ndarray) -> WallArrays:
        """The wall data at positions xs (one per node, along each node's vessel)."""
        out = WallArrays(*(np.zeros(self.n_nodes_total) for _ in range(6)))
        for si, s in enumerate(self.segments):
            v = self.case.network.vessels[s.vessel]
            sl = slice(self.off[si], self.off[si] + s.n)
            r0 = v.r0_cm(xs[sl])
            dr = v.dr0_dx(xs[sl])
            out.A0[sl] = math.pi * r0**2
            out.f[sl] = v.wall.f_dyn_cm2(r0)
            out.dA0[sl] = 2.0 * math.pi * r0 * dr
            out.df[sl] = v.wall.df_dr0(r0) * dr
            out.t1[sl], out.t2[sl] = taper_coefficients(LAW_SIGN[v.wall.law], out.f[sl], out.df[sl], out.A0[sl],
                                                        out.dA0[sl], self.rho)
        return out

    def _build_wall_arrays(self) -> None:
        """A0, f and the taper coefficients at the nodes and at the half points j + 1/2 (stored at j),
        the pressure flux's coefficient of each, a check that every wall is stiff, and at the nodes c0 and
        the relative tapers A0'/A0, f'/f."""
        rho, off = self.rho, self.off
        node = self.wall_at(self.x_node)
        self.A0, self.f, self.t1, self.t2, self.dA0, self.df = (node.A0, node.f, node.t1, node.t2, node.dA0,
                                                                node.df)
        self.invA0 = 1.0 / self.A0
        self.sqA0 = np.sqrt(self.A0)
        half = self.wall_at(self.x_half)
        A0h, self.fh, self.t1h, self.t2h = half.A0, half.f, half.t1, half.t2
        # Well-balanced half points: A0 and f at i + 1/2 are the means of their two nodes, the same
        # average the Lax-Wendroff predictor takes of A. With the exact A0(x_{i+1/2}) a vessel at rest
        # gets a spurious half-step strain of (d ln A0)^2 / 8, e.g. 1.4 % and 50 mmHg on a P1 that
        # widens 40 % per cell, which drove it unstable; with the means, rest stays exactly at rest.
        for si, seg in enumerate(self.segments):
            o, n = off[si], seg.n
            A0h[o:o + n - 1] = 0.5 * (self.A0[o:o + n - 1] + self.A0[o + 1:o + n])
            self.fh[o:o + n - 1] = 0.5 * (self.f[o:o + n - 1] + self.f[o + 1:o + n])
        self.invA0h = 1.0 / A0h
        self.sqA0h = np.sqrt(A0h)
        # the tube law's per-point constants for the kernels (physics/wall.py): the pressure flux's
        # coefficient at nodes and half points, c0, and A0'/A0, f'/f for the outgoing invariants' source
        law_node = np.repeat(self.seg_law, self.nn)
        self.bco = wall_law.pressure_flux_coefficients(self.f, self.A0, law_node, rho)
        self.bcoh = wall_law.pressure_flux_coefficients(self.fh, A0h, law_node, rho)
        if not np.all(np.isfinite(self.f)) or np.any(self.f <= 0):
            bad = int(np.argmax(~(self.f > 0)))
            raise InputError(f"the wall stiffness is not positive (f = {self.f[bad]:.4g} dyn/cm^2)",
                             source=self.case.source, field=f"vessels[{self.vessel_name_of_node(bad)}].wall")
        self.c0 = wall_law.wave_speed0(self.f, rho)
        self.a0r = self.dA0 * self.invA0
        self.fr = self.df / self.f

    def _build_junctions(self, internal_junctions: list[list[int]]) -> None:
        """The segment ends meeting at each network node, and the junction table (CSR: jptr, jend) of the
        nodes where two or more ends meet plus the stenoses' internal two-end junctions, with each end's
        lesion loss."""
        vessels, segments, seg_of_vessel = self.case.network.vessels, self.segments, self.seg_of_vessel
        self.node_ends: dict[str, list[int]] = {}
        for node, ends in self.case.network.incidence().items():  # node -> [(vessel, end)]
            self.node_ends[node] = [2 * (seg_of_vessel[vi][0] if e == 0 else seg_of_vessel[vi][-1]) + e
                                    for vi, e in ends]
        junctions = [(n, es) for n, es in self.node_ends.items() if len(es) > 1]
        self.junction_names = [n for n, _ in junctions] + [
            f"{vessels[segments[j[0] // 2].vessel].name}@stenosis" for j in internal_junctions]
        all_j = [es for _, es in junctions] + internal_junctions
        self.jptr = np.zeros(len(all_j) + 1, dtype=np.int64)
        self.jptr[1:] = np.cumsum([len(es) for es in all_j])
        self.jend = np.array([e for es in all_j for e in es], dtype=np.int64)
        nseg = len(segments)
        self.loss_a = np.zeros(2 * nseg)
        self.loss_b = np.zeros(2 * nseg)
        self.loss_c = np.zeros(2 * nseg)
        for e, (a, b, c) in self.end_losses.items():
            self.loss_a[e], self.loss_b[e], self.loss_c[e] = a, b, c

    def _build_boundaries(self) -> None:
        """Each boundary's segment end, kernel code and parameter row (physics/boundary.py packs them)."""
        blood = self.case.blood
        self.boundaries = list(self.case.boundaries)
        self.bend = np.array([self.node_ends[b.node][0] for b in self.boundaries], dtype=np.int64)
        self.bcode = np.array([b.code for b in self.boundaries], dtype=np.int64)
        self.boundary_ctx = bc.BoundaryContext(rho_g_cm3=blood.density_g_cm3, mu_g_cm_s=blood.viscosity_g_cm_s,
                                               period_s=self.case.period_s)
        rows = [b.pack(self.boundary_ctx) for b in self.boundaries]
        # one table, each model's row as long as it needs (the kernel reads a row's own length from it): an
        # impedance outlet's row is R_inf, p_out, M, M (R, tau) pairs, N, N (Re R', Im R', Re tau', Im tau')
        # (physics/boundary.py, `_ImpedanceOutlet`); the zeros that pad a shorter row are never read
        self.bpar = np.zeros((len(rows), max([len(r) for r in rows] + [1])))
        for k, r in enumerate(rows):
            self.bpar[k, :len(r)] = r
        self.n_bstate = max([b.n_state(self.boundary_ctx) for b in self.boundaries] + [1])
        # whether any outlet has complex-conjugate pairs (a structured tree): the kernel is compiled without
        # the pairs' code where none has (solver/kernels.py, `BoundaryArrays.pairs`)
        self.has_pair_terms = any(len(b.pair_terms(self.boundary_ctx)[0]) > 0 for b in self.boundaries)

    def _build_probes(self) -> None:
        self.probes = self._make_probes(self.case.solver.probe_spacing_cm)
        self.probe_i = np.array([p.index for p in self.probes], dtype=np.int64)
        self.probe_w = np.array([p.weight for p in self.probes])

    # -------------------------------------------------------------------------------------------
    def end_node_index(self, end: int) -> int:
        s = end // 2
        return int(self.off[s] if end % 2 == 0 else self.off[s] + self.nn[s] - 1)

    def vessel_name_of_node(self, i: int) -> str:
        s = int(np.searchsorted(self.off, i, side="right") - 1)
        return self.case.network.vessels[self.segments[s].vessel].name

    def segment_name(self, s: int) -> str:
        seg = self.segments[s]
        v = self.case.network.vessels[seg.vessel]
        if len(self.seg_of_vessel[seg.vessel]) == 1:
            return v.name
        return f"{v.name} (x = {seg.x0_cm:.3g}-{seg.x1_cm:.3g} cm)"

    def locate(self, vessel_index: int, x_cm: float) -> tuple[int, float]:
        """(global node index i, weight w) for position x along a vessel."""
        ids = self.seg_of_vessel[vessel_index]
        for sid in ids:
            s = self.segments[sid]
            if s.x0_cm - 1e-12 <= x_cm <= s.x1_cm + 1e-12:
                xi = (x_cm - s.x0_cm) / s.dx_cm
                j = min(int(math.floor(xi)), s.n - 2)
                j = max(j, 0)
                return int(self.off[sid] + j), float(xi - j)
        raise ValueError(f"x = {x_cm} outside vessel")

    def _make_probes(self, spacing_cm: float) -> list[Probe]:
        probes = []
        for vi, v in enumerate(self.case.network.vessels):
            L = v.length_cm
            xs = {0.0, 0.25 * L, 0.5 * L, 0.75 * L, L}
            k = 1
            while k * spacing_cm < L - 1e-9:
                xs.add(k * spacing_cm)
                k += 1
            for x in sorted(xs):
                i, w = self.locate(vi, x)
                probes.append(Probe(vessel=v.name, x_cm=float(x), index=i, weight=w))
        return probes

    def cycle_states(self, ranges) -> list[tuple[np.ndarray, np.ndarray]]:
        """(A, Q) at every node in the states (p_low, q_max) and (p_high, q_max) of `ranges`."""
        states = []
        for pick in (0, 1):
            A = np.empty(self.n_nodes_total)
            Q = np.empty(self.n_nodes_total)
            for si, seg in enumerate(self.segments):
                lo_hi_q = ranges[seg.vessel]
                p = lo_hi_q[pick]
                o, n = self.off[si], self.nn[si]
                A[o:o + n] = wall_law.area_from_pressure_array(p, self.A0[o:o + n], self.f[o:o + n],
                                                               self.seg_law[si], self.seg_p0[si], min_stretch=0.3)
                Q[o:o + n] = lo_hi_q[2]
            states.append((A, Q))
        return states

    def area_at(self, p: np.ndarray) -> np.ndarray:
        """The area at every node at pressures p (one per node) [cm^2]: physics/wall.py's tube law, its
        stretch floored at 0.2 as for the start's estimates."""
        return wall_law.area_from_pressure_array(p, self.A0, self.f, np.repeat(self.seg_law, self.nn),
                                                 np.repeat(self.seg_p0, self.nn), min_stretch=0.2)

    def resistance_per_cm(self, A: np.ndarray, seg) -> np.ndarray:
        """Viscous resistance per length rho K_R(A) / A^2 [dyn s/cm^6] at areas A of segment(s) `seg` (an
        index, or one per area): the friction of the kernels' source term, K_R = krc + krs sqrt(A)."""
        return self.rho * (self.krc[seg] + self.krs[seg] * np.sqrt(A)) / A**2

    def wave_speed_at(self, A: np.ndarray) -> np.ndarray:
        """c(A) at every node [cm/s] (physics/wall.py)."""
        law = np.repeat(self.seg_law, self.nn).astype(np.int64)
        return wall_law.wave_speed_array(np.ascontiguousarray(A, dtype=float), self.A0, self.f, law, self.rho)

    def node_stable_dt(self, A: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The CFL bound (2.22) dx / (|u| + c) at every node for the state (A, Q), with |u| and c [s, cm/s]."""
        c = self.wave_speed_at(A)
        u = np.abs(Q / A)
        return np.repeat(self.dx, self.nn) / (u + c), u, c

    def segment_stable_dt(self, A: np.ndarray, Q: np.ndarray) -> np.ndarray:
        """The CFL bound (2.22) of each segment for the state (A, Q): min over its nodes."""
        return np.minimum.reduceat(self.node_stable_dt(A, Q)[0], self.off)
