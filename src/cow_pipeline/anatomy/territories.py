"""Vascular territories: which territory a vessel's blood goes to.

The six supratentorial territories beyond the circle of Willis (`TERRITORIES`: the MCA, ACA and PCA of
each side). A vessel's territory is the `territory` field of its network (network.json or a vessel
table; the geometry stage writes it for a whole-brain SWC tree from the tree's territory codes) where
that names a territory, else its label's (`territory_of`: R-MCA -> R-MCA; R-ACA, R-A1, R-A2 -> R-ACA;
R-PCA, R-P1, R-P2 -> R-PCA). The circle's own vessels (ICA, BA, PComm, AComm) feed several territories
and have none.
"""

from __future__ import annotations

from typing import Mapping

#: the six supratentorial territories beyond the circle of Willis
TERRITORIES = ("R-ACA", "L-ACA", "R-MCA", "L-MCA", "R-PCA", "L-PCA")

# label -> territory: the territory a vessel's blood goes to, where that is one territory; the circle's
# own vessels (ICA, BA, the communicating arteries) feed several and belong to none
_TERRITORY_OF_LABEL = {
    "R-MCA": "R-MCA", "L-MCA": "L-MCA",
    "R-ACA": "R-ACA", "L-ACA": "L-ACA", "R-A1": "R-ACA", "L-A1": "L-ACA", "R-A2": "R-ACA", "L-A2": "L-ACA",
    "R-PCA": "R-PCA", "L-PCA": "L-PCA", "R-P1": "R-PCA", "L-P1": "L-PCA", "R-P2": "R-PCA", "L-P2": "L-PCA",
}


def territory_of(label: str | None) -> str | None:
    """The territory (one of TERRITORIES) a vessel with this label supplies, or None (a vessel of the
    circle itself, or a label the pipeline does not know)."""
    if not label:
        return None
    return _TERRITORY_OF_LABEL.get(label.strip())


def vessel_territories(vessels, network: Mapping | None = None) -> dict[str, str | None]:
    """Vessel name -> territory (one of TERRITORIES) or None. `vessels`: objects with `name` and `label`
    (network.Vessel); `network`: a network dict (network.json) whose vessels may carry `territory`, which
    wins over the label where it names a territory."""
    given = {}
    for v in (network or {}).get("vessels", ()):
        t = v.get("territory")
        if isinstance(t, str) and t.strip():
            given[v["name"]] = t.strip()
    out = {}
    for v in vessels:
        t = given.get(v.name)
        out[v.name] = t if t in TERRITORIES else territory_of(v.label) if t is None else None
    return out
