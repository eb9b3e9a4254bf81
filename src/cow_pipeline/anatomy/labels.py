"""Vessel labels: the TopCoW label ids and names, the segment names the geometry stage gives, one spelling
for each label, and the inflow trunks among them.

Labels are the TopCoW names (`TOPCOW_LABELS`: BA, R-PCA, R-ICA, R-MCA, R-PComm, AComm, R-ACA, ...; a
label in pieces is still one label), the segment names the geometry stage gives (R-A1, R-A2, R-P1,
R-P2: `TOPCOW_SEGMENTS`), the territory names a whole-brain tree carries (R-ACA, L-MCA, ...,
docs/geometry.md "SWC"), or free text from a vessel table. TopCoW's own files spell the communicating
arteries `R-Pcom`, `L-Pcom` and `Acom`; `canonical_label` maps those (and other spellings of the same
artery) to the one spelling this project uses everywhere, so that a cohort never shows two.
"""

from __future__ import annotations

import re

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

# other spellings of this project's labels (case and separators aside): TopCoW's file names, the usual
# abbreviations of the literature
_SPELLINGS = {
    "RPCOM": "R-PComm", "LPCOM": "L-PComm", "RPCOMM": "R-PComm", "LPCOMM": "L-PComm",
    "RPCOA": "R-PComm", "LPCOA": "L-PComm",
    "ACOM": "AComm", "ACOMM": "AComm", "ACOA": "AComm",
    "3RDA2": "A2-3rd", "A23RD": "A2-3rd", "THIRDA2": "A2-3rd",
}
_CANONICAL = {re.sub(r"[^A-Z0-9]", "", n.upper()): n for n in TOPCOW_LABELS.values()}
_CANONICAL.update({re.sub(r"[^A-Z0-9]", "", f"{s}-{seg}"): f"{s}-{seg}" for s in "RL" for seg in ("A1", "A2", "P1", "P2")})
_CANONICAL.update(_SPELLINGS)

# inflow trunks: internal carotid (or common carotid) and vertebro-basilar labels
_ICA_LABELS = {"R-ICA", "L-ICA", "ICA", "R-CCA", "L-CCA", "CCA"}
_VB_LABELS = {"BA", "R-VA", "L-VA", "VA"}


def topcow_name(label_id: int) -> str:
    """The TopCoW name of a label id, "" for background or an id TopCoW does not use."""
    return TOPCOW_LABELS.get(int(label_id), "")


def canonical_label(label: str | None) -> str:
    """This project's spelling of a circle-of-Willis label (R-Pcom, r_pcomm, RPCoA -> R-PComm; Acom -> AComm);
    any other label as given, stripped."""
    text = (label or "").strip()
    return _CANONICAL.get(re.sub(r"[^A-Z0-9]", "", text.upper()), text)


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
