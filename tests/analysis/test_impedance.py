"""Outlet input impedance for the report's figure (analysis/impedance.py): a three-element Windkessel's
Z(omega) = R1 + R2 / (1 + i omega R2 C) at the harmonics of the period, an outlet shared by two scenarios
once, and only the outlets asked for."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from cow_pipeline.analysis.impedance import outlet_impedances
from cow_pipeline.case import Case
from cow_pipeline.physics.boundary import StructuredTreeOutlet
from tests.conftest import tube_case

R1, R2, C = 2000.0, 15000.0, 5e-5  # tube_case's outlet [dyn s/cm^5, cm^5/dyn]


def test_windkessel_impedance_is_the_analytic_one_at_the_harmonics():
    case = Case.from_dict(tube_case())
    records = [SimpleNamespace(case=case, scenario="a"), SimpleNamespace(case=case, scenario="b")]
    (z,) = outlet_impedances(records, n_harmonics=10)
    assert (z.scenario, z.node, z.kind, z.z_tree) == ("a", "b", "windkessel3", None)
    w = 2 * np.pi * np.arange(11) / case.period_s
    np.testing.assert_allclose(z.f_hz, w / (2 * np.pi))
    np.testing.assert_allclose(z.z_used, R1 + R2 / (1 + 1j * w * R2 * C), rtol=1e-12)
    assert outlet_impedances(records, nodes={"elsewhere"}) == []


def test_impedance_in_time_integrates_to_the_zero_frequency_impedance():
    """z(t) over the period (3.23): sum z dt = Z(0) (the DFT's mean), for the Windkessel's model as for a
    structured tree's exact Z and its fit."""
    case = Case.from_dict(tube_case())
    tree = StructuredTreeOutlet(node="b", r_root_cm=0.158, lrr=50.0, r_min_cm=0.01)
    tree_case = case.with_changes(boundaries=tuple(tree if b.node == "b" else b for b in case.boundaries))
    records = [SimpleNamespace(case=case, scenario="wk"), SimpleNamespace(case=tree_case, scenario="tree")]
    wk, tr = outlet_impedances(records)
    dt = case.period_s / wk.t_s.size
    assert np.sum(wk.zt_used) * dt == pytest.approx(R1 + R2, rel=1e-12)
    assert np.sum(tr.zt_tree) * dt == pytest.approx(tr.z_tree[0].real, rel=1e-12)
    assert np.sum(tr.zt_used) * dt == pytest.approx(tr.z_tree[0].real, rel=1e-12)
    assert 0 < tr.fit_error < 5e-3 and wk.fit_error is None
