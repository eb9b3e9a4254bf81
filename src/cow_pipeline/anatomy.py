"""Cerebral anatomy shared by every stage: vessel labels -> territories and inflow trunks, and the
published flow shares the pipeline's defaults come from.

Labels are the TopCoW names (`TOPCOW_LABELS`: BA, R-PCA, R-ICA, R-MCA, R-PComm, AComm, R-ACA, ...; a
label in pieces is still one label), the segment names the geometry stage gives (R-A1, R-A2, R-P1,
R-P2: `TOPCOW_SEGMENTS`), the territory names a whole-brain tree carries (R-ACA, L-MCA, ...,
docs/geometry.md "SWC"), or free text from a vessel table. This module is the one home of these
tables: the label-map reader (io/labelmap.py), the geometry stage and the report import them from here.

Zarrinkoob L, Ambarki K, Wahlin A, Birgander R, Eklund A, Malm J. Blood flow distribution in cerebral
arteries. J Cereb Blood Flow Metab 2015;35:648-654: phase-contrast MRI in 49 healthy elderly subjects;
total cerebral blood flow 717 ml/min; the two ICAs carry 72 % of it and the vertebro-basilar system 28 %;
per side the MCA 21 %, the ACA 12 % and the PCA 8 %.
"""

from __future__ import annotations

#: TopCoW label ids -> names (Yang et al., arXiv:2312.17670): 1 BA, 2 R-PCA, 3 L-PCA, 4 R-ICA, 5 R-MCA,
#: 6 L-ICA, 7 L-MCA, 8 R-Pcom, 9 L-Pcom, 10 Acom, 11 R-ACA, 12 L-ACA, 15 third A2
TOPCOW_LABELS = {
    1: "BA", 2: "R-PCA", 3: "L-PCA", 4: "R-ICA", 5: "R-MCA", 6: "L-ICA", 7: "L-MCA",
    8: "R-PComm", 9: "L-PComm", 10: "AComm", 11: "R-ACA", 12: "L-ACA", 15: "A2-3rd",
}
#: label ids whose vessels are inlets of the circle of Willis (R-ICA, L-ICA, BA; each system keeps its own)
TOPCOW_INLETS = (4, 6, 1)
#: label ids of the communicating arteries, the vessels that close the loops of the circle (R-, L-PComm, AComm)
TOPCOW_COMMUNICATING = (8, 9, 10)
#: names of the communicating arteries
COMMUNICATING_NAMES = tuple(TOPCOW_LABELS[i] for i in TOPCOW_COMMUNICATING)
#: segments of the ACA and PCA labels, per side: (label, communicating artery at the segment boundary, the
#: label the first segment starts from, name before the communicating artery, name after it)
TOPCOW_SEGMENTS = tuple(seg for side in ("R", "L") for seg in (
    (f"{side}-ACA", "AComm", f"{side}-ICA", f"{side}-A1", f"{side}-A2"),
    (f"{side}-PCA", f"{side}-PComm", "BA", f"{side}-P1", f"{side}-P2")))


def topcow_name(label_id: int) -> str:
    """The TopCoW name of a label id, "" for background or an id TopCoW does not use."""
    return TOPCOW_LABELS.get(int(label_id), "")


#: the six supratentorial territories beyond the circle of Willis
TERRITORIES = ("R-ACA", "L-ACA", "R-MCA", "L-MCA", "R-PCA", "L-PCA")

#: Zarrinkoob et al. 2015: total cerebral blood flow [ml/min]
TOTAL_CEREBRAL_FLOW_ML_MIN = 717.0
#: Zarrinkoob et al. 2015: share of the total cerebral flow by inflow trunk class
INFLOW_SHARES = {"ICA": 0.72, "VB": 0.28}
#: Zarrinkoob et al. 2015: share of the total cerebral flow by territory (per side)
TERRITORY_SHARES = {"R-MCA": 0.21, "L-MCA": 0.21, "R-ACA": 0.12, "L-ACA": 0.12, "R-PCA": 0.08, "L-PCA": 0.08}

# label -> territory: the territory a vessel's blood goes to, where that is one territory; the circle's
# own vessels (ICA, BA, the communicating arteries) feed several and belong to none
_TERRITORY_OF_LABEL = {
    "R-MCA": "R-MCA", "L-MCA": "L-MCA",
    "R-ACA": "R-ACA", "L-ACA": "L-ACA", "R-A1": "R-ACA", "L-A1": "L-ACA", "R-A2": "R-ACA", "L-A2": "L-ACA",
    "R-PCA": "R-PCA", "L-PCA": "L-PCA", "R-P1": "R-PCA", "L-P1": "L-PCA", "R-P2": "R-PCA", "L-P2": "L-PCA",
}

# inflow trunks: internal carotid (or common carotid) and vertebro-basilar labels
_ICA_LABELS = {"R-ICA", "L-ICA", "ICA", "R-CCA", "L-CCA", "CCA"}
_VB_LABELS = {"BA", "R-VA", "L-VA", "VA"}


def territory_of(label: str | None) -> str | None:
    """The territory (one of TERRITORIES) a vessel with this label supplies, or None (a vessel of the
    circle itself, or a label the pipeline does not know)."""
    if not label:
        return None
    return _TERRITORY_OF_LABEL.get(label.strip())


def inflow_class(label: str | None) -> str | None:
    """'ICA' or 'VB' for a label of an inflow trunk (Zarrinkoob's two classes), else None."""
    if not label:
        return None
    lab = label.strip()
    if lab in _ICA_LABELS:
        return "ICA"
    if lab in _VB_LABELS:
        return "VB"
    return None


def side_of(label: str | None) -> str | None:
    """'R' or 'L' for a lateralised label (R-..., L-...), else None."""
    if label and len(label) > 2 and label[1] == "-" and label[0] in "RL":
        return label[0]
    return None
