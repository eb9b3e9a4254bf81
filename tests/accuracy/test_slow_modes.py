"""The slow modes of the lumped RC network (solver/slow_modes.py) against the nonlinear solver.

Left to itself (no correction), a run from the linear periodic start approaches its periodic state with
the per-cycle change shrinking by one constant factor from the third cycle on: the slowest mode's decay
per cycle. The lumped model, built only from the grid's compliances and resistances at the mean state and
the outlets' elements, must predict that factor; and the correction it makes after the first cycle must
remove that mode: the change between the second and third cycles falls by more than ten times.
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cow_pipeline.io.openbf import load_openbf
from cow_pipeline.network import Network
from cow_pipeline.solver.periodic import Simulation
from cow_pipeline.solver.slow_modes import slow_modes
from cow_pipeline.solver.start import mean_state

OPENBF = Path(__file__).resolve().parents[1] / "data" / "openbf"


@pytest.fixture(scope="module")
def circle_of_willis():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        case = load_openbf(OPENBF / "circle_of_willis.yaml")
    vessels = tuple(replace(v, n_nodes=None) for v in case.network.vessels)
    return case.with_changes(network=Network(vessels=vessels),
                             solver=case.solver.replace(dz_cm=0.1, dt_s=None, probe_sampling="store"))


def _changes(case, *, correction, cycles):
    sim = Simulation(case.with_changes(solver=case.solver.replace(
        slow_mode_correction=correction, min_cycles=cycles, max_cycles=cycles)))
    r = sim.run(store_fields=False)
    return sim, np.array([dp for dp, _ in r.history])


def test_slowest_decay_predicted(circle_of_willis):
    sim, dp = _changes(circle_of_willis, correction=False, cycles=6)
    modes = slow_modes(sim.grid, *mean_state(sim.grid, circle_of_willis.solver.start_harmonics))
    observed = dp[2:] / dp[1:-1]  # cycles 3..6 against the one before
    print(f"predicted {modes.lam}, observed {np.round(observed, 4)}")
    assert len(modes.lam) == 1  # one mode slower than 0.05 per cycle
    assert np.ptp(observed) < 0.01  # a single geometric decay
    assert modes.lam[0] == pytest.approx(observed.mean(), rel=0.01)


def test_correction_removes_the_slow_mode(circle_of_willis):
    _, without = _changes(circle_of_willis, correction=False, cycles=3)
    _, with_correction = _changes(circle_of_willis, correction=True, cycles=3)
    print(f"change between cycles 2 and 3: {without[1]:.4f} mmHg without, {with_correction[1]:.4f} mmHg with")
    assert with_correction[1] < without[1] / 10
