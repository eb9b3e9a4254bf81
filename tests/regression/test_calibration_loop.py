"""The calibration's full loop (calibration.py): targets made by full simulations of the thesis's
three-daughter model at chosen outlet resistances and inflow scale are recovered, from factors 1, to
0.5 % with a handful of simulations (the linear fit, then the correction by simulations)."""

from __future__ import annotations

import numpy as np
import pytest

from cow_pipeline import calibration as cal
from cow_pipeline.solver import simulate

from ..unit.test_calibration import EACH, patient

pytestmark = pytest.mark.slow


def test_simulated_targets_are_recovered_to_half_a_percent(tmp_path):
    targets = [{"quantity": q, "vessel": v, "value": 1.0, "tolerance": tol}
               for q, v, tol in (("p_mean_mmHg", "MCA", 0.01), ("flow_share", "MCA", 1e-5),
                                 ("flow_share", "ACA", 1e-5), ("q_mean_ml_s", "ICA", 1e-4))]
    prob = cal.check_calibrate_block(patient(tmp_path, {
        "targets": targets, "parameters": EACH + [{"kind": "inflow_scale"}], "max_simulations": 6}))
    chosen = np.log([1.9, 1.6, 2.2, 1.15])
    made = cal.simulated_values(prob, simulate(cal.case_at(prob, chosen), store_fields=False))
    prob.targets = [cal.Target(**{**t.__dict__, "value": float(v)}) for t, v in zip(prob.targets, made)]
    lines = []
    out = cal.run(prob, say=lines.append)
    assert out.converged, lines
    assert out.simulations <= 4, lines
    assert np.exp(out.theta) == pytest.approx(np.exp(chosen), rel=5e-3), lines
    # the linear fit alone is already close: the simulations correct what the linear model leaves
    assert np.exp(out.linear_theta) == pytest.approx(np.exp(chosen), rel=0.1)


def test_a_systolic_target_is_met_by_the_correction(tmp_path):
    """The linear model's systolic pressure is a few tenths of a mmHg off the simulation's: the linear fit
    alone misses a 0.01 mmHg tolerance, the simulations' correction meets it and recovers the factors."""
    targets = [{"quantity": q, "vessel": v, "value": 1.0, "tolerance": tol}
               for q, v, tol in (("flow_share", "MCA", 1e-5), ("flow_share", "ACA", 1e-5), ("p_sys_mmHg", "ICA", 0.01))]
    prob = cal.check_calibrate_block(patient(tmp_path, {"targets": targets, "parameters": EACH, "max_simulations": 6}))
    chosen = np.log([1.9, 1.6, 2.2])
    made = cal.simulated_values(prob, simulate(cal.case_at(prob, chosen), store_fields=False))
    prob.targets = [cal.Target(**{**t.__dict__, "value": float(v)}) for t, v in zip(prob.targets, made)]
    lines = []
    out = cal.run(prob, say=lines.append)
    assert out.converged and 2 <= out.simulations <= 4, lines
    first = out.iterations[1]  # the simulation at the linear fit: its systolic pressure misses
    assert first["kind"] == "simulation" and not first["within_tolerance"], lines
    assert np.exp(out.theta) == pytest.approx(np.exp(chosen), rel=5e-3), lines
