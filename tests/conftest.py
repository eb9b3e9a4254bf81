"""Shared fixtures: small cases built in code, with exact or analytic answers."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PATIENTS = ROOT / "data" / "patients"


def tube_case(**over):
    """One uniform vessel, sinusoidal inflow, three-element Windkessel outlet (CGS)."""
    d = {
        "format": "cow_pipeline.case/1",
        "name": "tube",
        "vessels": [{"name": "V", "from": "a", "to": "b", "length_cm": 10.0, "r_proximal_cm": 0.3,
                     "r_distal_cm": 0.25}],
        "boundaries": [
            {"kind": "flow", "node": "a", "waveform": {"kind": "fourier", "period_s": 1.0, "a": [5.0, 2.0],
                                                       "b": [3.0]}},
            {"kind": "windkessel3", "node": "b", "R1_dyn_s_cm5": 2000.0, "R2_dyn_s_cm5": 15000.0,
             "C_cm5_dyn": 5e-5, "p_out_dyn_cm2": 6000.0},
        ],
        "solver": {"dz_cm": 0.1},
    }
    for k, v in over.items():
        d[k] = v
    return copy.deepcopy(d)


@pytest.fixture
def tube_dict():
    return tube_case()


# ---- parallel runs (pytest-xdist, `make test` runs `-n 2 --dist loadgroup`) ----------------------------
#: session fixtures several test files share, each costly (a whole workflow run, a simulated patient): the
#: files that use one run on one worker, so it is made once
SHARED_SESSION_FIXTURES = ("local_run", "results_root")


def pytest_collection_modifyitems(config, items):
    """Each test file runs on one worker (its module fixtures are made once), and the files that share a
    costly session fixture run on the same worker. Without xdist the marks do nothing."""
    for item in items:
        if item.get_closest_marker("xdist_group"):
            continue
        shared = [f for f in SHARED_SESSION_FIXTURES if f in getattr(item, "fixturenames", ())]
        item.add_marker(pytest.mark.xdist_group(shared[0] if shared else item.nodeid.split("::")[0]))
