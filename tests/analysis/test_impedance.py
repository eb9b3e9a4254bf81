"""Outlet input impedance for the report's figure (analysis/impedance.py): a three-element Windkessel's
Z(omega) = R1 + R2 / (1 + i omega R2 C) at the harmonics of the period, an outlet shared by two scenarios
once, and only the outlets asked for."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from cow_pipeline.analysis.impedance import outlet_impedances
from cow_pipeline.case import Case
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
