"""Flow per territory (analysis/territories.py) on a hand-made set of outlets, every number worked out by hand
here, and the vessel -> territory rule (a network's `territory` field over the TopCoW label)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from cow_pipeline.analysis.territories import OTHER, Outlet, territory_flows
from cow_pipeline.anatomy import vessel_territories


def test_territory_flows_hand_example():
    """Two R-MCA outlets (1.0 ml/s at 80 mmHg, 0.5 ml/s at 70 mmHg), one L-ACA outlet (0.7 ml/s at 75 mmHg)
    and a cut PComm with no territory (0.3 ml/s at 60 mmHg); 2.6 ml/s flow in, so 0.1 ml/s is lost (mass
    balance 1/26)."""
    outlets = [Outlet("R-MCA", 1.0, 80.0), Outlet("R-MCA", 0.5, 70.0), Outlet("L-ACA", 0.7, 75.0),
               Outlet(None, 0.3, 60.0)]
    t = territory_flows(outlets, 2.6).set_index("territory")
    assert list(t.index) == ["R-ACA", "L-ACA", "R-MCA", "L-MCA", "R-PCA", "L-PCA", OTHER]
    assert t.loc["R-MCA", "n_outlets"] == 2 and t.loc["L-ACA", "n_outlets"] == 1 and t.loc[OTHER, "n_outlets"] == 1
    assert t.loc["R-MCA", "q_mean_ml_s"] == pytest.approx(1.5)
    assert t.loc["R-MCA", "share"] == pytest.approx(1.5 / 2.6)
    assert t.loc["L-ACA", "share"] == pytest.approx(0.7 / 2.6)
    assert t.loc[OTHER, "share"] == pytest.approx(0.3 / 2.6)
    # flow-weighted outlet pressure: (1.0 x 80 + 0.5 x 70) / 1.5
    assert t.loc["R-MCA", "p_outlet_mmHg"] == pytest.approx(115.0 / 1.5)
    assert t.loc["L-ACA", "p_outlet_mmHg"] == pytest.approx(75.0)
    # territories without outlets are listed with nothing in them
    for name in ("R-ACA", "L-MCA", "R-PCA", "L-PCA"):
        assert t.loc[name, "n_outlets"] == 0 and t.loc[name, "q_mean_ml_s"] == 0.0
        assert math.isnan(t.loc[name, "p_outlet_mmHg"])
    # mass balance: the shares add up to outflow / inflow = 2.5 / 2.6
    assert t["share"].sum() == pytest.approx(2.5 / 2.6)
    # Zarrinkoob et al. 2015 (J Cereb Blood Flow Metab 35:648): per side MCA 21 %, ACA 12 %, PCA 8 %
    assert t.loc["R-MCA", "zarrinkoob_share"] == 0.21 and t.loc["L-ACA", "zarrinkoob_share"] == 0.12
    assert t.loc["L-PCA", "zarrinkoob_share"] == 0.08 and math.isnan(t.loc[OTHER, "zarrinkoob_share"])


def test_no_other_row_when_every_outlet_has_a_territory():
    t = territory_flows([Outlet("L-PCA", 2.0)], 2.0)
    assert OTHER not in set(t["territory"]) and len(t) == 6
    assert t.set_index("territory").loc["L-PCA", "share"] == 1.0
    assert OTHER in set(territory_flows([Outlet("L-PCA", 2.0)], 2.0, with_other=True)["territory"])


def test_vessel_territory_field_wins_over_the_label():
    vessels = [SimpleNamespace(name=n, label=lab) for n, lab in (
        ("R-A1", "R-ACA"), ("R-P2", "R-PCA"), ("R-ICA", "R-ICA"), ("AComm", "AComm"), ("M2", "R-MCA"),
        ("branch", "whatever"), ("trunk", "L-MCA"))]
    network = {"vessels": [{"name": "branch", "territory": "L-PCA"}, {"name": "trunk", "territory": "trunk"},
                           {"name": "R-A1", "territory": ""}]}
    t = vessel_territories(vessels, network)
    assert t == {"R-A1": "R-ACA", "R-P2": "R-PCA", "R-ICA": None, "AComm": None, "M2": "R-MCA",
                 "branch": "L-PCA", "trunk": None}
    assert vessel_territories(vessels)["branch"] is None
