"""Run a case to its periodic state: cycles of the compiled stepper until consecutive cycles agree."""

from __future__ import annotations

import math
import time
from collections import namedtuple

import numpy as np

from ..errors import InputError, NumericalError
from ..physics import wall as wall_law
from ..result import SimulationResult, nearest_probe
from ..units import MMHG_DYN_CM2
from .budget import check_run, step_setter
from .kernels import (BAD_AREA, CFL_VIOLATION, JUNCTION_NEWTON, OK, BoundaryArrays, Controls, GridArrays,
                      JunctionArrays, Recording, StateArrays, SubstepArrays, run_steps)
from .grid import Grid
from .slow_modes import correct_after_cycle, slow_modes
from .start import initial_state, mean_state, pressure_range
from .substeps import StepPlan, Topology, plan_steps, single_step


class Simulation:
    """A prepared run: grid, time step and initial state. Reusable: `run()` may be called again."""

    def __init__(self, case):
        self.case = case
        self.grid = Grid(case)
        s = case.solver
        g = self.grid
        T = case.period_s
        self.period_s = T
        A, Q, bstate, xprev = initial_state(g, from_rest=(s.start == "rest"), n_harmonics=s.start_harmonics)
        self.A_init, self.Q_init, self.bstate_init, self.xprev_init = A, Q, bstate, xprev
        self.slow_modes = (slow_modes(g, *mean_state(g, s.start_harmonics))
                           if s.start == "steady" and s.slow_mode_correction else None)
        cycle_states = g.cycle_states(pressure_range(g, n_harmonics=s.start_harmonics))
        # each segment's CFL bound over the start and the pressures expected in a cycle
        self.topology = Topology(g.nn - 1, tuple(g.jend[g.jptr[j]:g.jptr[j + 1]] // 2 for j in range(len(g.jptr) - 1)),
                                 g.bend // 2)
        self.segment_bounds = np.minimum.reduce([g.segment_stable_dt(A, Q)]
                                                + [g.segment_stable_dt(a, q) for a, q in cycle_states])
        dt_bound = float(self.segment_bounds.min())
        self.dt_bound = dt_bound
        # the node that sets the step, named when the step is unstable or too small for the limits
        self.step_setter = step_setter(g, [("the start state", A, Q),
                                                  ("the low pressures expected in a cycle", *cycle_states[0]),
                                                  ("the high pressures expected in a cycle", *cycle_states[1])])
        if not (math.isfinite(dt_bound) and dt_bound > 0):
            raise NumericalError(f"the start gives no finite stable step ({dt_bound!r} s): "
                                 f"{self.step_setter.describe()}; check that vessel and the boundary conditions")
        if s.dt_s is not None:
            if s.dt_s > dt_bound:
                raise InputError(
                    f"time step {s.dt_s:.4g} s is above the CFL bound (2.22) dz/max|u+-c| = {dt_bound:.4g} s "
                    f"over the pressure range expected in a cycle ({self.step_setter.describe()}); accepted: "
                    f"dt_s <= {dt_bound:.4g} or leave dt_s out",
                    source=case.source, field="solver.dt_s")
            plan = single_step(T, s.dt_s, self.topology)
        else:
            plan = self._plan(self.segment_bounds)
        self.dt_reductions = 0
        self._set_time_step(plan)

    def _plan(self, bounds) -> StepPlan:
        s = self.case.solver
        return plan_steps(bounds, self.topology, cfl=s.cfl, period_s=self.period_s, min_gain=s.subcycle_min_gain,
                          enabled=s.subcycle)

    def _set_time_step(self, plan: StepPlan) -> None:
        s, g, T = self.case.solver, self.grid, self.period_s
        # the period is a whole number of steps (dt lowered by less than one part in nsteps); stored samples
        # are interpolated between steps, so the storage interval costs no step (issue 7)
        nsteps = plan.nsteps
        self.plan = plan
        self.substep_arrays = self._substep_arrays(plan)
        n_store = max(1, int(round(T / s.store_dt_s)))
        # probes at every step for wave intensity (solver.probe_sampling = step), else with the fields
        n_probe = nsteps if s.probe_sampling == "step" else n_store
        # steps and memory against solver.max_steps_per_cycle / max_memory_gib, before any of it is allocated
        check_run(self.case, g, period_s=T, dt_s=T / nsteps, nsteps=nsteps, n_probe_samples=n_probe,
                         n_store=n_store, setter=self.step_setter)
        self.nsteps, self.n_store, self.n_probe = nsteps, n_store, n_probe
        self.store_t = np.arange(self.n_store) * (T / self.n_store)
        self.probe_every_step = s.probe_sampling == "step"
        self.dt = plan.dt_s
        # prescribed waveforms (and pressure sources' pressures) sampled at every step of the cycle (t^0 .. t^nsteps)
        t = np.arange(self.nsteps + 1) * self.dt
        nb = len(g.boundaries)
        self.bwave = np.zeros((nb, self.nsteps + 1))
        for k, b in enumerate(g.boundaries):
            if hasattr(b, "samples"):  # a prescribed waveform, or a pressure source's driving pressure
                self.bwave[k] = b.samples(t)

    def run(self, *, store_fields: bool = True, on_cycle=None) -> SimulationResult:
        """Run to the periodic state. With an automatic time step (no solver.dt_s), a CFL violation
        (the waves got faster than the start-up estimate of the cycle's pressures allowed for) lowers
        the step to `cfl` times the observed bound and starts again, at most 3 times.
        `on_cycle(cycle, dp_mmHg, dq_rel)`, if given, is called after every cycle from the second on
        with that cycle's change against the one before (progress reports; it must not raise)."""
        while True:
            try:
                return self._run(store_fields=store_fields, on_cycle=on_cycle)
            except _CflViolation as e:
                if self.case.solver.dt_s is not None or self.dt_reductions >= 3:
                    raise e.error from None
                self.dt_reductions += 1
                if not self.plan.subcycled:
                    self._set_time_step(single_step(self.period_s, self.dt * self.case.solver.cfl / e.courant,
                                                    self.topology))
                else:
                    # the start's bounds were too optimistic: every one by the factor seen where it failed
                    used = self.dt / self.plan.substeps if self.plan.fast[e.segment] else self.dt
                    self.segment_bounds = self.segment_bounds * (used / e.courant / self.segment_bounds[e.segment])
                    self._set_time_step(self._plan(self.segment_bounds))

    def _substep_arrays(self, plan: StepPlan):
        """The kernel's view of the plan: the substepped segments, the junctions and boundaries at their
        ends, and the nodes a substep reads (their own and the end nodes of every vessel at those
        junctions)."""
        g = self.grid
        fast = np.asarray(plan.fast, dtype=np.bool_)
        ends_fast = fast[g.jend // 2]
        jfast = np.array([bool(ends_fast[g.jptr[j]:g.jptr[j + 1]].any()) for j in range(len(g.jptr) - 1)],
                         dtype=np.bool_)
        bfast = fast[g.bend // 2] if len(g.bend) else np.zeros(0, dtype=np.bool_)
        fast_segs = np.flatnonzero(fast).astype(np.int64)
        nodes = [np.arange(g.off[sg], g.off[sg] + g.nn[sg]) for sg in fast_segs]
        for j in np.flatnonzero(jfast):
            for e in g.jend[g.jptr[j]:g.jptr[j + 1]]:
                ib, i1, i2 = (g.off[e // 2] + np.array([0, 1, 2]) if e % 2 == 0
                              else g.off[e // 2] + g.nn[e // 2] - 1 - np.array([0, 1, 2]))
                nodes.append(np.array([ib, i1, i2]))
        copy_nodes = np.unique(np.concatenate(nodes)).astype(np.int64) if nodes else np.zeros(0, dtype=np.int64)
        return SubstepArrays(int(plan.substeps), fast, jfast, np.asarray(bfast, dtype=np.bool_), fast_segs,
                                     copy_nodes)

    def _kernel_inputs(self, store_fields: bool) -> KernelInputs:
        """The run's arrays, grouped as the kernel takes them, from the start state (copies: `run()` may
        be called again)."""
        g, s = self.grid, self.case.solver
        A, Q = self.A_init.copy(), self.Q_init.copy()
        state = StateArrays(A, Q, A.copy(), Q.copy(), self.xprev_init.copy(), self.bstate_init.copy())
        npb, nb = len(g.probes), len(g.boundaries)
        fields = (self.n_store, g.n_nodes_total) if store_fields else (1, 1)
        probes = (npb, self.n_probe)
        rec = Recording(g.probe_i, g.probe_w, self.probe_every_step, self.store_t, np.zeros(probes),
                                np.zeros(probes), np.zeros(fields), np.zeros(fields), store_fields, np.zeros(nb),
                                np.zeros(nb))
        ctl = Controls(self.nsteps, self.dt, s.newton_tol_rel, s.newton_max_iter, s.cfl_check_every,
                               np.zeros(4, dtype=np.int64), np.zeros(1))
        grid = GridArrays(g.rho, g.off, g.nn, g.dx, g.seg_law, g.seg_p0, g.krc, g.krs, g.invA0, g.f, g.c0,
                                  g.a0r, g.fr, g.bco, g.sqA0, g.t1, g.t2, g.invA0h, g.bcoh, g.sqA0h, g.t1h, g.t2h)
        junctions = JunctionArrays(s.junction_pressure == "total", g.jptr, g.jend, g.loss_a, g.loss_b, g.loss_c)
        boundaries = BoundaryArrays(g.bend, g.bcode, g.bpar, self.bwave, True if g.has_pair_terms else None)
        return KernelInputs(grid, junctions, boundaries, state, rec, ctl, self.substep_arrays)

    def _probe_pressure(self, probe_A: np.ndarray) -> np.ndarray:
        """Pressure [dyn/cm^2] at the probes from their areas (n_probes, n_samples), the wall data
        interpolated between each probe's two nodes as the area is."""
        g = self.grid
        pi, pw, NT = g.probe_i, g.probe_w, g.n_nodes_total
        seg_of_node = np.repeat(np.arange(len(g.segments)), g.nn)
        law_p = g.seg_law[seg_of_node[pi]]
        p0_p = g.seg_p0[seg_of_node[pi]]
        A0_p = (1 - pw) * g.A0[pi] + pw * g.A0[pi + 1 if NT > 1 else pi]
        f_p = (1 - pw) * g.f[pi] + pw * g.f[np.minimum(pi + 1, NT - 1)]
        return wall_law.pressure_array(probe_A, A0_p[:, None], f_p[:, None], law_p[:, None], p0_p[:, None])

    def _cycles(self, run: KernelInputs, on_cycle) -> tuple[bool, int, list, np.ndarray]:
        """Cycles of the kernel until two consecutive ones agree at the probes (the largest pressure change
        at any probe, the largest relative change of each vessel's midpoint's mean flow) after
        solver.min_cycles, at most solver.max_cycles; the slow modes corrected after the first. Returns
        (converged, cycles, history, the last cycle's probe pressures)."""
        g, s = self.grid, self.case.solver
        vessels = self.case.network.vessels
        probe_vessel, probe_x_cm = [p.vessel for p in g.probes], [p.x_cm for p in g.probes]
        mids = [nearest_probe(probe_vessel, probe_x_cm, v.name, 0.5 * v.length_cm) for v in vessels]
        q_in_mean = sum(abs(b.mean_flow()) for b in g.boundaries if b.role == "flow") or 1.0
        rec, ctl, state = run.rec, run.ctl, run.state
        prev_p = prev_qm = None
        history = []
        for cycle in range(1, s.max_cycles + 1):
            rec.bqsum[:] = 0.0
            rec.bpsum[:] = 0.0
            run_steps(*run)
            if ctl.status[0] == CFL_VIOLATION:
                raise _CflViolation(self._numerical_error(ctl.status, ctl.fstatus, cycle), float(ctl.fstatus[0]),
                                    int(ctl.status[1]))
            if ctl.status[0] != OK:
                raise self._numerical_error(ctl.status, ctl.fstatus, cycle)
            p = self._probe_pressure(rec.probe_A)
            qm = rec.probe_Q[mids].mean(axis=1)
            if prev_p is not None:
                dp = float(np.max(np.abs(p - prev_p))) / MMHG_DYN_CM2
                scale = np.maximum(np.abs(qm), 0.01 * q_in_mean)
                dq = float(np.max(np.abs(qm - prev_qm) / scale))
                history.append((dp, dq))
                if on_cycle is not None:
                    on_cycle(cycle, dp, dq)
                if cycle >= s.min_cycles and dp <= s.tol_p_mmHg and dq <= s.tol_q_rel:
                    return True, cycle, history, p
            prev_p, prev_qm = p.copy(), qm.copy()
            if cycle == 1 and self.slow_modes is not None:
                correct_after_cycle(g, self.slow_modes, (self.A_init, self.Q_init, self.bstate_init), state.A, state.Q,
                                    state.bstate, state.xprev)
        return False, s.max_cycles, history, p

    def _run(self, *, store_fields: bool, on_cycle=None) -> SimulationResult:
        case, g = self.case, self.grid
        t0 = time.perf_counter()
        run = self._kernel_inputs(store_fields)
        converged, cycles, history, p = self._cycles(run, on_cycle)
        wall = time.perf_counter() - t0
        rec, vessels = run.rec, case.network.vessels
        bqsum, bpsum = rec.bqsum, rec.bpsum
        inflow = -sum(bqsum[k] for k, b in enumerate(g.boundaries) if bqsum[k] < 0)
        outflow = sum(bqsum[k] for k, b in enumerate(g.boundaries) if bqsum[k] > 0)
        mass_err = abs(inflow - outflow) / max(abs(inflow), 1e-300)
        node_vessel = np.repeat([seg.vessel for seg in g.segments], g.nn)
        dx_by_vessel = {v.name: float(g.dx[g.seg_of_vessel[i][0]]) for i, v in enumerate(vessels)}
        return SimulationResult(
            case=case,
            t_s=np.arange(self.nsteps) * self.dt if self.probe_every_step else self.store_t.copy(),
            field_t_s=self.store_t.copy(),
            probe_vessel=tuple(pr.vessel for pr in g.probes), probe_x_cm=np.array([pr.x_cm for pr in g.probes]),
            probe_p=p, probe_q=rec.probe_Q.copy(), probe_a=rec.probe_A.copy(),
            field_A=rec.field_A if store_fields else None, field_Q=rec.field_Q if store_fields else None,
            field_p=self._field_pressure(rec.field_A) if store_fields else None,
            node_vessel=node_vessel, node_x_cm=g.x_node.copy(),
            converged=converged, cycles=cycles, dt_s=self.dt, dx_cm=dx_by_vessel,
            n_cells=int(np.sum(g.nn - 1)), wall_time_s=wall, mass_balance_error=float(mass_err),
            boundary_mean_flow={b.node: float(bqsum[k] / self.nsteps) for k, b in enumerate(g.boundaries)},
            boundary_mean_pressure={b.node: float(bpsum[k] / self.nsteps) for k, b in enumerate(g.boundaries)},
            boundary_info={b.node: b.describe(g.boundary_ctx) for b in g.boundaries},
            history=history, dt_reductions=self.dt_reductions, cell_updates=int(cycles * self.nsteps * self.nodes_per_step),
            substeps=int(self.plan.substeps), cell_updates_per_cycle=int(self.plan.cell_updates),
            substepped_vessels=sorted({vessels[g.segments[sg].vessel].name for sg in self.substep_arrays.fast_segs}),
        )

    @property
    def nodes_per_step(self) -> int:
        """Node updates per step: a substepped segment's nodes once per substep."""
        nn, fast = self.grid.nn, self.plan.fast
        return int(nn[~fast].sum() + self.plan.substeps * nn[fast].sum())

    def _field_pressure(self, field_A):
        g = self.grid
        law = np.repeat(g.seg_law, g.nn)[None, :]
        p0 = np.repeat(g.seg_p0, g.nn)[None, :]
        return wall_law.pressure_array(field_A, g.A0[None, :], g.f[None, :], law, p0)

    def _numerical_error(self, status, fstatus, cycle) -> NumericalError:
        g = self.grid
        code, where, step = int(status[0]), int(status[1]), int(status[2])
        t = (cycle - 1) * self.period_s + (step + 1) * self.dt
        val = float(fstatus[0])
        if code == BAD_AREA:
            name = g.segment_name(where) if where >= 0 else g.vessel_name_of_node(int(status[3]))
            return NumericalError(f"the solution blew up in vessel '{name}' at t = {t:.5f} s: area or flow "
                                  f"became {val:.4g} (negative area or NaN); try a smaller time step (solver.cfl) "
                                  "or check the boundary conditions")
        if code == CFL_VIOLATION:
            return NumericalError(f"CFL bound violated in vessel '{g.segment_name(where)}' at t = {t:.5f} s: "
                                  f"Courant number {val:.3f} > 1; lower solver.dt_s or solver.cfl")
        if code == JUNCTION_NEWTON:
            ends = g.jend[g.jptr[where]:g.jptr[where + 1]]
            names = ", ".join(f"'{g.segment_name(int(e) // 2)}'" for e in ends)
            return NumericalError(f"junction Newton did not converge at node '{g.junction_names[where]}' "
                                  f"(vessels {names}) at t = {t:.5f} s (mass residual {val:.3g} ml/s)")
        b = g.boundaries[where]
        vname = g.segment_name(int(g.bend[where]) // 2)
        return NumericalError(f"boundary condition '{b.kind}' at node '{b.node}' of vessel '{vname}' did not "
                              f"converge at t = {t:.5f} s (residual {val:.3g}); the flow there may have become "
                              "supercritical or the area negative")


# The kernel's inputs for one run (solver/kernels.py run_steps, in its argument order)
KernelInputs = namedtuple("KernelInputs", "grid junctions boundaries state rec ctl substeps")


class _CflViolation(Exception):
    def __init__(self, error: NumericalError, courant: float, segment: int):
        self.error = error
        self.courant = courant
        self.segment = segment


def prepare(case) -> Simulation:
    return Simulation(case)


def simulate(case, *, store_fields: bool = True) -> SimulationResult:
    return Simulation(case).run(store_fields=store_fields)
