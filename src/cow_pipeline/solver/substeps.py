"""Local time stepping: the network's step, and the segments that take several substeps per step.

The explicit scheme is stable while every cell's Courant number dt (|u| + c) / dx is at most 1 (thesis
(2.22)). One global step set by the smallest bound in the network makes all of its cells pay for the few
vessels that need a small one: on a whole-brain tree (BraVa BG0003, 8,000 cells) five strongly tapered
vessels of 30 cells each (0.3 mm cells, so that their area changes by at most 7 % per cell) bound the step
at 1e-5 s, a third of what the rest allows, which triples the cost of every other cell.

Here the segments whose bound b_s is below the network's step dt take m equal substeps of dt / m
(m = ceil(dt / (cfl b_min)), one m for all of them, so that two of them meeting at a junction stay in step).
The step is the one that minimises the work per cycle, counted in cell updates of the network's pass,

    nsteps(dt) * (cells_1 + E ends_1 + m(dt) * (C cells_m + E ends_m)),  nsteps = ceil(T / dt),

over the candidates dt = cfl * b_s (cells_1 and ends_1: the cells of the one-step segments and the
vessel ends of the junctions and boundaries without a substepped segment; cells_m, ends_m: the others),
and is taken only where it cuts the work of the single step cfl * b_min by at least
`subcycle_min_gain`; otherwise every segment keeps the one step, exactly as before. The weights are
measured (`benchmarks/solver_speed.py` and the calibration in its docstring): an end solved at a junction
or boundary costs E = 25 cell updates (15 on the Alastruey 2007 circle, 24 on ADAN56: the slope of the
step's time against the cells at dz 1, 0.5, 0.25 mm), and a cell of a substepped segment C = 3 (its short
loops do not vectorise as the network's one pass does: 23 against 7.4 ns on the Alastruey circle). With
them the Alastruey circle at dz 1 mm (16 of 50 segments below the step, gain 1.6 in cells alone; in time
the substeps were 10 % slower) keeps one step, and BraVa BG0003 (gain 2.8 estimated, 2.6 measured) takes
four substeps. How the substeps couple to the rest (solver/kernels.py): a junction or boundary with a
substepped vessel is solved at every substep; the vessels that take one step enter it with their outgoing
Riemann invariant interpolated linearly in time between t^n and the value at t^{n+1} they give at the end
of the step, which is exact at t^{n+1}; their own end state is written at t^{n+1} only.
tests/accuracy/test_substeps.py holds the result to a single-step run of the same grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


#: the work of solving one vessel end at a junction or boundary, in cell updates (module docstring)
END_WORK = 25.0
#: the work of a cell update of a substepped segment, in cell updates of the network's pass
SUBSTEP_CELL_WORK = 3.0


@dataclass(frozen=True)
class Topology:
    """What the plan needs of the grid: cells per segment, the segments at each junction's ends (one entry
    per end) and each boundary's segment."""

    cells: np.ndarray
    junction_segments: tuple  # of int arrays
    boundary_segments: np.ndarray

    @property
    def n_ends(self) -> int:
        return sum(len(j) for j in self.junction_segments) + len(self.boundary_segments)

    def work_per_step(self, fast: np.ndarray, m: int) -> float:
        """Work of one step with the segments `fast` in m substeps (module docstring)."""
        ends_fast = (sum(len(j) for j in self.junction_segments if fast[j].any())
                     + int(fast[self.boundary_segments].sum()))
        cells = self.cells
        one = float(cells[~fast].sum()) + END_WORK * (self.n_ends - ends_fast)
        return one + m * (SUBSTEP_CELL_WORK * float(cells[fast].sum()) + END_WORK * ends_fast)


@dataclass(frozen=True)
class StepPlan:
    """dt_s: the network's step (the period is nsteps of it); substeps: m; fast: per segment, whether it
    takes the m substeps; cell_updates: cell updates per cycle; work: the estimated work per cycle (in
    cell updates of the network's pass, module docstring)."""

    dt_s: float
    nsteps: int
    substeps: int
    fast: np.ndarray  # bool per segment
    cell_updates: int
    work: float = 0.0

    @property
    def subcycled(self) -> bool:
        return self.substeps > 1 and bool(self.fast.any())


def _as_topology(topology) -> Topology:
    """A Topology, or cells alone (a network of separate segments: no junctions, no boundaries)."""
    if isinstance(topology, Topology):
        return topology
    return Topology(np.asarray(topology, dtype=np.int64), (), np.zeros(0, dtype=np.int64))


def _plan(period_s: float, dt_target: float, topo: Topology, fast: np.ndarray, m: int) -> StepPlan:
    nsteps = max(1, int(math.ceil(period_s / dt_target - 1e-9)))
    cells = topo.cells
    if m <= 1 or not fast.any():  # every segment within the one step
        m, fast = 1, np.zeros(cells.shape, dtype=bool)
    updates = nsteps * int(cells[~fast].sum() + m * cells[fast].sum())
    return StepPlan(period_s / nsteps, nsteps, m, fast, updates, nsteps * topo.work_per_step(fast, m))


def single_step(period_s: float, dt_target: float, topology) -> StepPlan:
    """Every segment at the one step dt_target (lowered so that the period is a whole number of steps).
    `topology`: a Topology, or the cells per segment."""
    topo = _as_topology(topology)
    return _plan(period_s, dt_target, topo, np.zeros(topo.cells.shape, dtype=bool), 1)


def plan_steps(bounds_s, topology, *, cfl: float, period_s: float, min_gain: float, enabled: bool = True) -> StepPlan:
    """The step plan for segments with stable steps `bounds_s` (the CFL bound over the states the start
    expects, s) and `topology` (a Topology, or the cells per segment) (module docstring)."""
    b = np.asarray(bounds_s, dtype=float)
    topo = _as_topology(topology)
    b_min = float(b.min())
    single = single_step(period_s, cfl * b_min, topo)
    if not enabled or b.size < 2:
        return single
    best = single
    for cand in np.unique(b):
        if cand <= b_min:
            continue
        fast = b < cand
        # the substeps of the period's whole-number step dt = T / nsteps <= cfl * cand
        nsteps = max(1, int(math.ceil(period_s / (cfl * cand) - 1e-9)))
        m = int(math.ceil((period_s / nsteps) / (cfl * b_min) - 1e-9))
        plan = _plan(period_s, cfl * cand, topo, fast, m)
        if plan.work < best.work:
            best = plan
    if best.work * min_gain > single.work:
        return single
    return best
