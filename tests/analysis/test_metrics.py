"""Haemodynamic metrics against hand-computed values (issue 6)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cow_pipeline.analysis.metrics import along_vessel_extremes, flow_metrics, pressure_metrics
from cow_pipeline.analysis.scenario import scenario_metrics
from tests.unit.test_vtk_files import synthetic_result

N = 20000
T = 1.0
t = np.arange(N) * (T / N)


def test_sinusoidal_flow_with_reverse_phase():
    # q = 2 + 3 sin(2 pi t): reverses where sin < -2/3
    q = 2.0 + 3.0 * np.sin(2 * np.pi * t)
    m = flow_metrics(t, q, total_inflow_ml_s=8.0)
    a = math.asin(2.0 / 3.0)
    assert m["q_mean_ml_s"] == pytest.approx(2.0, abs=1e-9)
    assert m["q_max_ml_s"] == pytest.approx(5.0, rel=1e-6)
    assert m["q_min_ml_s"] == pytest.approx(-1.0, rel=1e-6)
    assert m["pulsatility_index"] == pytest.approx(6.0 / 2.0, rel=1e-6)
    assert m["resistance_index"] == pytest.approx(6.0 / 5.0, rel=1e-6)
    assert m["flow_share"] == pytest.approx(0.25, rel=1e-9)
    assert m["reverse_fraction"] == pytest.approx((math.pi - 2 * a) / (2 * math.pi), abs=2.0 / N)
    assert m["reverse_volume_ml"] == pytest.approx((6 * math.cos(a) - 2 * (math.pi - 2 * a)) / (2 * math.pi),
                                                   rel=1e-3)


def test_flow_against_the_drawn_direction_is_measured_in_its_own_direction():
    # a collateral drawn the other way: q = -(2 + 3 sin) gives the same indices, negative mean and share
    q = -(2.0 + 3.0 * np.sin(2 * np.pi * t))
    m = flow_metrics(t, q, total_inflow_ml_s=8.0)
    assert m["q_mean_ml_s"] == pytest.approx(-2.0, abs=1e-9)
    assert m["pulsatility_index"] == pytest.approx(3.0, rel=1e-6)
    assert m["resistance_index"] == pytest.approx(1.2, rel=1e-6)
    assert m["flow_share"] == pytest.approx(-0.25, rel=1e-9)
    assert m["reverse_fraction"] == pytest.approx((math.pi - 2 * math.asin(2 / 3)) / (2 * math.pi), abs=2.0 / N)


def test_forward_only_flow_has_no_reverse_phase():
    q = 4.0 + 1.0 * np.cos(2 * np.pi * t)
    m = flow_metrics(t, q)
    assert m["reverse_fraction"] == 0.0 and m["reverse_volume_ml"] == 0.0
    assert m["pulsatility_index"] == pytest.approx(0.5, rel=1e-6)
    assert m["resistance_index"] == pytest.approx(2.0 / 5.0, rel=1e-6)
    assert math.isnan(m["flow_share"])  # no inflow given


def test_pressure_of_a_sinusoid():
    p = (80.0 + 20.0 * np.sin(2 * np.pi * t)) * 1333.22
    m = pressure_metrics(p)
    assert m["p_mean_mmHg"] == pytest.approx(80.0, abs=1e-9)
    assert m["p_sys_mmHg"] == pytest.approx(100.0, rel=1e-6)
    assert m["p_dia_mmHg"] == pytest.approx(60.0, rel=1e-6)


def test_along_vessel_extremes_are_over_every_probe_and_time():
    """Three probes; the lowest pressure (-5 mmHg) is at the second probe's t = 0.75, the fastest speed at the
    third probe: |q| / A = 6 / 0.02 = 300 cm/s, with a reverse flow (the speed is unsigned)."""
    p = np.vstack([80.0 + 10.0 * np.sin(2 * np.pi * t), 5.0 + 10.0 * np.sin(2 * np.pi * t),
                   60.0 + 0.0 * t]) * 1333.22
    q = np.vstack([2.0 + 0.0 * t, 1.0 + 0.0 * t, -6.0 * np.cos(np.pi * t) ** 2])
    a = np.vstack([0.04 + 0.0 * t, 0.04 + 0.0 * t, 0.02 + 0.0 * t])
    m = along_vessel_extremes(p, q, a)
    assert m["p_lowest_mmHg"] == pytest.approx(-5.0, rel=1e-6)
    assert m["u_peak_cm_s"] == pytest.approx(300.0, rel=1e-12)


def test_a_scenario_table_has_the_extremes_along_each_vessel():
    """The synthetic result of tests/unit/test_vtk_files.py: p = 80 + x + 10 sin(2 pi t) mmHg on a 10 cm
    vessel, q = 5 + 2 cos(2 pi t) ml/s, A = 0.25 cm^2: lowest 70 mmHg (x = 0, t = 0.75 s), against 75 at
    the midpoint; peak speed 7 / 0.25 = 28 cm/s."""
    row = scenario_metrics(synthetic_result())[0]
    assert row["p_lowest_mmHg"] == pytest.approx(70.0, rel=1e-12)
    assert row["p_dia_mmHg"] == pytest.approx(75.0, rel=1e-12)
    assert row["u_peak_cm_s"] == pytest.approx(28.0, rel=1e-12)
