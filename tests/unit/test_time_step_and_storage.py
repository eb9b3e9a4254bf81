"""No step lost to the storage grid (issue 7): the time step only has to divide the period; stored samples
every store_dt_s are interpolated between the two steps around each."""

from __future__ import annotations

import numpy as np

from cow_pipeline.case import Case
from cow_pipeline.solver import prepare, simulate
from tests.conftest import tube_case


def test_a_step_of_096_ms_is_kept_with_1_ms_storage():
    d = tube_case(solver={"dz_cm": 1.0, "dt_s": 0.96e-3, "store_dt_s": 1e-3, "probe_sampling": "step",
                          "min_cycles": 1, "max_cycles": 2})
    sim = prepare(Case.from_dict(d))
    # the period (1 s) in whole steps: 1042 steps of 0.9597 ms; before, the step was cut to 0.5 ms so that
    # the 1 ms storage interval was a whole number of steps (2000 steps)
    assert sim.nsteps == 1042 and 0.959e-3 < sim.dt <= 0.96e-3
    r = sim.run(store_fields=True)
    assert np.allclose(np.diff(r.field_t_s), 1e-3) and len(r.field_t_s) == 1000
    # stored fields = the every-step probe series interpolated linearly to the stored times
    k = r.probe_index("V", 0.0)
    node = int(np.flatnonzero((r.node_vessel == 0) & (r.node_x_cm == 0.0))[0])  # the probe sits on this node
    np.testing.assert_allclose(r.field_A[:, node], np.interp(r.field_t_s, r.t_s, r.probe_a[k]), rtol=1e-12)
    np.testing.assert_allclose(r.field_Q[:, node], np.interp(r.field_t_s, r.t_s, r.probe_q[k]), rtol=1e-12,
                               atol=1e-12)


def test_default_probes_sit_on_the_storage_grid():
    r = simulate(Case.from_dict(tube_case(solver={"dz_cm": 0.5, "max_cycles": 3})), store_fields=False)
    assert len(r.t_s) == 1000 and np.allclose(np.diff(r.t_s), 1e-3)
    assert r.dt_s < 1e-3 and abs(round(1.0 / r.dt_s) - 1.0 / r.dt_s) < 1e-6  # a whole number of steps
