"""Flow per vascular territory: the mean outflow of each territory's outlets as a share of the total
inflow, beside Zarrinkoob et al. 2015's shares (physiology/population.py TERRITORY_SHARES: per side MCA 21 %, ACA 12 %,
PCA 8 % of the total cerebral flow).

A vessel's territory is the network's `territory` field where network.json (or a vessel table) carries
one (a whole-brain tree: the territory code of its points), else `anatomy.territory_of(label)` (TopCoW
labels: R-MCA -> R-MCA, R-A1/R-A2/R-ACA -> R-ACA, R-P1/R-P2/R-PCA -> R-PCA). The circle's own vessels
(ICA, BA, PComm, AComm) supply several territories and belong to none. An outlet belongs to the territory
of the vessel that ends at it; outlets of vessels without a territory are counted as OTHER, so that the
shares of all rows add up to the outlets' share of the inflow, 1 minus the mass-balance error.

For one scenario, with Q_in the total mean inflow (the sum of the mean inflow at every boundary where
blood enters, scenario.total_inflow_ml_s) and q_k the mean outflow at outlet k (summary.json boundaries):

    q_T = sum_{k in T} q_k,   share_T = q_T / Q_in,   p_T = sum_{k in T} q_k p_k / q_T

(p_T: the outlets' mean pressure weighted by their flow, the pressure at which the territory is fed).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Mapping

import numpy as np
import pandas as pd

from .. import anatomy
from ..physiology import population
from ..units import MMHG_DYN_CM2
from .scenario import total_inflow_ml_s

#: the row of outlets whose vessel has no territory (a circle vessel such as a cut PComm, an unlabelled one)
OTHER = "other"
TERRITORY_COLUMNS = ("scenario", "territory", "n_vessels", "n_outlets", "q_mean_ml_s", "share", "zarrinkoob_share",
                     "p_outlet_mmHg")


@dataclass(frozen=True)
class Outlet:
    territory: str | None
    q_mean_ml_s: float  # mean outflow (positive out of the network)
    p_mean_mmHg: float = float("nan")


def territory_flows(outlets: Iterable[Outlet], total_inflow_ml_s: float, *,
                    with_other: bool = False) -> pd.DataFrame:
    """One row per territory (anatomy.TERRITORIES, each even without outlets; then OTHER when some outlet
    has no territory, or `with_other`): n_outlets, q_mean_ml_s (the summed mean outflow), share (of
    total_inflow_ml_s), zarrinkoob_share (NaN for OTHER) and p_outlet_mmHg (the outlets' flow-weighted
    mean pressure)."""
    outlets = list(outlets)
    other = with_other or any(o.territory not in anatomy.TERRITORIES for o in outlets)
    names = list(anatomy.TERRITORIES) + ([OTHER] if other else [])
    rows = []
    for name in names:
        mine = [o for o in outlets if (o.territory if o.territory in anatomy.TERRITORIES else OTHER) == name]
        q = float(sum(o.q_mean_ml_s for o in mine))
        qp = [(o.q_mean_ml_s, o.p_mean_mmHg) for o in mine if np.isfinite(o.p_mean_mmHg)]
        wsum = sum(w for w, _ in qp)
        rows.append({"territory": name, "n_outlets": len(mine), "q_mean_ml_s": q,
                     "share": q / total_inflow_ml_s if total_inflow_ml_s else float("nan"),
                     "zarrinkoob_share": population.TERRITORY_SHARES.get(name, float("nan")),
                     "p_outlet_mmHg": sum(w * p for w, p in qp) / wsum if qp and wsum else float("nan")})
    return pd.DataFrame(rows)


def record_outlets(rec, territories: Mapping[str, str | None]) -> list[Outlet]:
    """The outlets of one simulation (Case.outlets: every boundary but the inlets and the closed ends) with
    their territory (the vessel ending there) and mean outflow and pressure from summary.json."""
    outlets = {b.node for b in rec.case.outlets}
    ends = {}
    for v in rec.case.network.vessels:  # a boundary node has one vessel; it may be drawn either way
        ends[v.to_node] = v.name
        ends.setdefault(v.from_node, v.name)
    out = []
    for node, q in rec.boundary_mean_flow.items():
        if node not in outlets:
            continue
        out.append(Outlet(territories.get(ends.get(node, "")), float(q),
                          float(rec.boundary_mean_pressure.get(node, float("nan"))) / MMHG_DYN_CM2))
    return out


def territory_table(rec, territories: Mapping[str, str | None]) -> pd.DataFrame:
    """territory_flows of one scenario with its name and the number of vessels of each territory (OTHER:
    the vessels without one, e.g. the circle's own)."""
    own = [territories.get(v.name) or OTHER for v in rec.case.network.vessels]
    t = territory_flows(record_outlets(rec, territories), total_inflow_ml_s(rec), with_other=OTHER in own)
    counts = pd.Series(own, dtype=object).value_counts()
    t["n_vessels"] = [int(counts.get(name, 0)) for name in t["territory"]]
    t["scenario"] = rec.scenario
    return t[list(TERRITORY_COLUMNS)]
