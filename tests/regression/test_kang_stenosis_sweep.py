"""The thesis's MCA stenosis sweep (Kang 2023, 6.4 and figure 6.13) on the bundled three-daughter patient.

As MCA area reduction rises 0 -> 90 %: MCA pressure and flow fall, ACA and PComm flows rise; the
change is small below 50 % and large at 75 and 90 %.
"""

from __future__ import annotations

import numpy as np
import pytest

from cow_pipeline.cases import build_cases
from cow_pipeline.solver import prepare
from tests.conftest import PATIENTS


@pytest.fixture(scope="module")
def sweep():
    out = {}
    for case in build_cases(PATIENTS / "kang2023_three_daughter" / "patient.yaml"):
        if not case.scenario.startswith("mca_stenosis_"):
            continue  # the patient's compliance sweep (thesis 6.6) is not part of this test
        r = prepare(case).run(store_fields=False)
        assert r.converged, case.name
        s = int(case.scenario.split("_")[-1])
        out[s] = {v: (r.probe_p[r.midpoint(v)].mean(), r.probe_q[r.midpoint(v)].mean())
                  for v in ("ICA", "MCA", "ACA", "PComm")}
    return out


def test_scenarios_present(sweep):
    assert sorted(sweep) == [0, 25, 50, 75, 90]


def test_mca_pressure_and_flow_fall_collaterals_rise(sweep):
    levels = sorted(sweep)
    for v, sign in (("MCA", -1), ("ACA", +1), ("PComm", +1)):
        q = np.array([sweep[s][v][1] for s in levels])
        assert np.all(sign * np.diff(q) > 0), (v, q)
    p_mca = np.array([sweep[s]["MCA"][0] for s in levels])
    assert np.all(np.diff(p_mca) < 0), p_mca
    # the upstream (ICA) pressure rises with the resistance of the obstructed path
    p_ica = np.array([sweep[s]["ICA"][0] for s in levels])
    assert np.all(np.diff(p_ica) > 0), p_ica


def test_little_change_below_50_large_at_75_and_90(sweep):
    q0 = sweep[0]["MCA"][1]
    drop = {s: 1.0 - sweep[s]["MCA"][1] / q0 for s in sweep}
    assert drop[25] < 0.03 and drop[50] < 0.05  # mild stenoses are nearly negligible (thesis 6.4)
    assert drop[75] > 2 * drop[50]
    assert drop[90] > 0.25  # severe: a large fall of MCA flow
    # mass is conserved across the sweep: the ICA still delivers the prescribed inflow
    for s in sweep:
        assert sweep[s]["ICA"][1] == pytest.approx(sweep[0]["ICA"][1], rel=2e-3)
