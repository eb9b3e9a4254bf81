"""What a run will cost, estimated before the solver allocates it (issue 13: no `_ArrayMemoryError`).

The solver's large arrays are known in size before they exist:

* the grid: about `GRID_FLOATS_PER_NODE` float64 per grid node (node and half-point wall data, the
  state, the start's estimates; grid.py, start.py);
* per step of a cycle: the prescribed waveform of every boundary sampled at every step (`bwave`,
  n_boundaries x (nsteps + 1)) plus the step times and the interpolation's temporaries (about
  `STEP_TEMPORARIES` arrays of nsteps + 1);
* the probe series: area and flow at every probe and sample (every step with probe_sampling: step,
  else every store_dt_s), their pressure, the previous cycle's copy and the result's copies (about
  `PROBE_COPIES` arrays of n_probes x n_samples);
* the stored fields: area and flow at every node every store_dt_s, the pressure computed from them
  and its temporaries (about `FIELD_COPIES` arrays of n_store x n_nodes).

`check_grid` runs before the grid's arrays exist, `check_run` before the per-step, probe and field
arrays do. Beyond solver.max_steps_per_cycle or solver.max_memory_gib the case stops as bad input
naming the cause: the vessel whose cells set the step (length, radius, cell size, its stable step and
the |u| + c there), the steps and memory estimated, and the limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

FLOAT_BYTES = 8
GIB = 2.0**30
GRID_FLOATS_PER_NODE = 64  # about 40 wall/state arrays at nodes and half points, and the start's complex estimates
STEP_TEMPORARIES = 4  # the step times, np.mod of them, the interpolated samples, and a spare
PROBE_COPIES = 6  # A and Q, the pressure, the previous cycle's pressure, the result's copies of A and Q
FIELD_COPIES = 4  # A and Q, the pressure and its temporaries


@dataclass(frozen=True)
class StepSetter:
    """The grid node with the smallest stable step dx / (|u| + c) in the state that bounds the step."""

    vessel: str
    length_cm: float
    r_proximal_cm: float
    r_distal_cm: float
    dx_cm: float
    stable_dt_s: float
    u_cm_s: float
    c_cm_s: float
    state: str  # which state set it: the start, or the low/high pressures expected in a cycle

    def describe(self) -> str:
        r = (f"radius {self.r_proximal_cm:.4g} cm" if math.isclose(self.r_proximal_cm, self.r_distal_cm)
             else f"radius {self.r_proximal_cm:.4g}-{self.r_distal_cm:.4g} cm")
        return (f"vessel '{self.vessel}' (length {self.length_cm:.4g} cm, {r}, cells of {self.dx_cm:.4g} cm), whose "
                f"stable step dx/(|u| + c) is {self.stable_dt_s:.3g} s with |u| = {self.u_cm_s:.4g} cm/s and "
                f"c = {self.c_cm_s:.4g} cm/s in {self.state}")


def step_setter(grid, states) -> StepSetter:
    """The node that bounds the step over `states`, [(label, A, Q)], with its vessel's figures."""
    best = None
    for label, A, Q in states:
        dt, u, c = grid.node_stable_dt(A, Q)
        i = int(np.argmin(dt))
        if best is None or dt[i] < best[0]:
            best = (float(dt[i]), i, label, float(u[i]), float(c[i]))
    dt, i, label, u, c = best
    seg = grid.segments[int(np.searchsorted(grid.off, i, side="right") - 1)]
    v = grid.case.network.vessels[seg.vessel]
    return StepSetter(vessel=v.name, length_cm=v.length_cm, r_proximal_cm=v.r_proximal_cm, r_distal_cm=v.r_distal_cm,
                      dx_cm=float(seg.dx_cm), stable_dt_s=dt, u_cm_s=u, c_cm_s=c, state=label)


def grid_bytes(n_nodes: int) -> float:
    return float(GRID_FLOATS_PER_NODE) * FLOAT_BYTES * n_nodes


def run_bytes(*, n_nodes: int, n_boundaries: int, n_probes: int, nsteps: int, n_probe_samples: int, n_store: int,
              store_fields: bool = True) -> float:
    """Bytes of the grid and a run's arrays (module docstring)."""
    per_step = (n_boundaries + STEP_TEMPORARIES) * (nsteps + 1.0)
    probes = PROBE_COPIES * float(n_probes) * n_probe_samples
    fields = FIELD_COPIES * float(n_store) * n_nodes if store_fields else 0.0
    return grid_bytes(n_nodes) + FLOAT_BYTES * (per_step + probes + fields)


def check_grid(case, segments) -> None:
    """Before the grid's arrays: its node count against solver.max_memory_gib."""
    s = case.solver
    n = sum(seg.n for seg in segments)
    need = grid_bytes(n)
    if need > s.max_memory_gib * GIB:
        v = case.network.vessels
        per_vessel: dict[int, int] = {}
        for seg in segments:
            per_vessel[seg.vessel] = per_vessel.get(seg.vessel, 0) + seg.n
        k = max(per_vessel, key=per_vessel.get)
        raise InputError(
            f"the grid would have {n:.4g} nodes, an estimated {need / GIB:.3g} GiB before the run's own arrays, above "
            f"the limit solver.max_memory_gib = {s.max_memory_gib:g} GiB; the largest vessel grid is '{v[k].name}' "
            f"(length {v[k].length_cm:.4g} cm, {per_vessel[k]:.4g} nodes; solver.dz_cm = {s.dz_cm:g} cm); accepted: "
            "a coarser solver.dz_cm or n_nodes, or a higher solver.max_memory_gib", source=case.source,
            field="solver.max_memory_gib")


def check_run(case, grid, *, period_s: float, dt_s: float, nsteps: int, n_probe_samples: int, n_store: int,
              setter: StepSetter | None) -> None:
    """Before the per-step, probe and field arrays: steps per cycle and memory against the limits."""
    s = case.solver
    need = run_bytes(n_nodes=grid.n_nodes_total, n_boundaries=len(grid.boundaries), n_probes=len(grid.probes),
                     nsteps=nsteps, n_probe_samples=n_probe_samples, n_store=n_store)
    too_many = nsteps > s.max_steps_per_cycle
    too_big = need > s.max_memory_gib * GIB
    if not (too_many or too_big):
        return
    if s.dt_s is not None:
        step = f"the fixed time step solver.dt_s = {s.dt_s:.4g} s"
    else:
        step = f"the time step {dt_s:.3g} s (solver.cfl = {s.cfl:g} times the stable step)"
    mem = (f"an estimated {need / GIB:.3g} GiB (grid {grid.n_nodes_total} nodes, {len(grid.boundaries)} boundaries "
           f"sampled at every step, {len(grid.probes)} probes x {n_probe_samples} samples, fields {n_store} x "
           f"{grid.n_nodes_total})")
    limit = (f"solver.max_steps_per_cycle = {s.max_steps_per_cycle:.4g}" if too_many else
             f"solver.max_memory_gib = {s.max_memory_gib:g} GiB")
    cause = f"; the step is set by {setter.describe()}" if setter is not None and s.dt_s is None else ""
    raise InputError(
        f"{step} gives {nsteps:.4g} steps per {period_s:g} s cycle and {mem}, above the limit {limit}{cause}; "
        "accepted: check that vessel's length and radius and the boundary conditions (an implausible |u| in the "
        "start means an outlet takes an implausible share of the flow), a larger solver.dt_s or store_dt_s, or a "
        "higher limit", source=case.source,
        field="solver.max_steps_per_cycle" if too_many else "solver.max_memory_gib")
