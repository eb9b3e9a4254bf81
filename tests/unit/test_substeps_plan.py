"""The step plan of local time stepping (solver/substeps.py), against work counted by hand: a cell of a
substepped segment weighs SUBSTEP_CELL_WORK = 3, a vessel end solved at a junction or boundary
END_WORK = 25 cell updates (their measurement is in the module's docstring)."""

from __future__ import annotations

import numpy as np
import pytest

from cow_pipeline.solver.substeps import END_WORK, SUBSTEP_CELL_WORK, Topology, plan_steps, single_step


def test_weights_are_the_measured_ones():
    assert (SUBSTEP_CELL_WORK, END_WORK) == (3.0, 25.0)


def test_one_fast_segment_takes_substeps_where_that_cuts_the_work_threefold():
    # three segments of 100 cells and one of 10 stable only at a quarter of the others' step. One step:
    # T / 0.25 = 40 steps x 310 cells = 12400. Substeps: 10 steps x (300 + 4 x 3 x 10) = 4200 (gain 2.95).
    bounds, cells = [1.0, 1.0, 1.0, 0.25], [100, 100, 100, 10]
    plan = plan_steps(bounds, cells, cfl=1.0, period_s=10.0, min_gain=1.5)
    assert plan.subcycled
    assert plan.nsteps == 10 and plan.dt_s == pytest.approx(1.0)
    assert plan.substeps == 4
    assert plan.fast.tolist() == [False, False, False, True]
    assert plan.work == pytest.approx(4200.0)
    assert plan.cell_updates == 10 * (300 + 4 * 10)
    # a gain of 12400 / 4200 = 2.95 is below 3: one step for all
    single = plan_steps(bounds, cells, cfl=1.0, period_s=10.0, min_gain=3.0)
    assert not single.subcycled and single.substeps == 1
    assert single.cell_updates == 40 * 310 and single.work == pytest.approx(12400.0)


def test_the_cheapest_split_is_chosen_and_the_substep_is_within_every_bound():
    # bounds 1, 0.5, 0.1 (cfl 0.9), cells 100, 10, 10. One step: ceil(10 / 0.09) = 112 steps x 120 = 13440.
    # Split at 0.5: ceil(10 / 0.45) = 23 steps, m = ceil((10 / 23) / 0.09) = 5: 23 x (110 + 5 x 3 x 10) = 5980.
    # Split at 1: 12 steps, m = ceil((10 / 12) / 0.09) = 10: 12 x (100 + 10 x 3 x 20) = 8400.
    bounds = np.array([1.0, 0.5, 0.1])
    plan = plan_steps(bounds, [100, 10, 10], cfl=0.9, period_s=10.0, min_gain=1.5)
    assert plan.nsteps == 23 and plan.substeps == 5
    assert plan.fast.tolist() == [False, False, True]
    assert plan.work == pytest.approx(5980.0)
    assert plan.cell_updates == 23 * (110 + 5 * 10)
    dt = plan.dt_s
    assert np.all(dt / plan.substeps <= 0.9 * bounds[plan.fast] + 1e-15)
    assert np.all(dt <= 0.9 * bounds[~plan.fast] + 1e-15)


def test_the_ends_a_substep_solves_count():
    # the 10-cell segment meets each of the others at a junction of two ends (six ends, all at junctions with
    # a substepped segment); two boundaries on segment 0. One step: 40 x (310 + 25 x 8) = 20400.
    # Substeps: 10 x (300 + 25 x 2 + 4 x (3 x 10 + 25 x 6)) = 10700.
    topo = Topology(np.array([100, 100, 100, 10]), (np.array([0, 3]), np.array([1, 3]), np.array([2, 3])),
                    np.array([0, 0]))
    plan = plan_steps([1.0, 1.0, 1.0, 0.25], topo, cfl=1.0, period_s=10.0, min_gain=1.5)
    assert plan.subcycled and plan.work == pytest.approx(10700.0)
    assert single_step(10.0, 0.25, topo).work == pytest.approx(20400.0)
    # with the gain asked above 20400 / 10700 = 1.91, one step
    assert not plan_steps([1.0, 1.0, 1.0, 0.25], topo, cfl=1.0, period_s=10.0, min_gain=2.0).subcycled


def test_no_substeps_when_most_cells_are_fast_or_when_disabled():
    # the slow bound belongs to few cells: substepping the many (10 steps x (1 + 4 x 3 x 100) = 12010) is
    # dearer than one step (ceil(10 / 0.3) = 34 steps x 101 = 3434)
    plan = plan_steps([1.0, 0.3], [1, 100], cfl=1.0, period_s=10.0, min_gain=1.0)
    assert not plan.subcycled and plan.cell_updates == single_step(10.0, 0.3, [1, 100]).cell_updates == 34 * 101
    off = plan_steps([1.0, 1.0, 1.0, 0.25], [100, 100, 100, 10], cfl=1.0, period_s=10.0, min_gain=1.5,
                     enabled=False)
    assert not off.subcycled and off.nsteps == 40
