"""The circle of Willis's variant as TopCoW names it: which of its segments are there.

**Schema** (the graph classification of the TopCoW 2024 challenge, Yang et al., arXiv:2312.17670;
CoWBenchmark/TopCoW_Eval_Metrics, topcow24_eval/metrics/seg_metrics/graph_classification/
generate_edgelist.py and edge_criteria.py): two groups of 0/1 entries, in this order,

    anterior:  L-A1, Acom, 3rd-A2, R-A1
    posterior: L-Pcom, L-P1, R-P1, R-Pcom

and one variant string per group, ``Var_Ant_<a>_<b>_<c>_<d>`` and ``Var_Pos_<a>_<b>_<c>_<d>`` (their
edge_list_to_variant_str), e.g. Var_Ant_1_1_0_1 Var_Pos_1_1_1_1 for a complete circle. The entry names
keep TopCoW's spelling, so a variant.json compares key for key with TopCoW's edge-list files
(test_assets/edg_metrics/*.yml); the plain words (`CircleVariant.description`) use this project's
(AComm, PComm; anatomy/labels.py).

**On a label map** (TopCoW label ids, anatomy.TOPCOW_LABELS; `variant_of_labelmap`), TopCoW's criteria:
Acom, 3rd-A2, L-Pcom, R-Pcom are 1 iff their label occurs in the map; X-A1 is 1 iff the X-ACA label
occurs and one of its voxels touches an X-ICA voxel (same side), X-P1 iff the X-PCA label occurs and one
of its voxels touches a BA voxel, "touches" meaning within the 26-neighbourhood, after padding the map
with one background voxel as TopCoW does (a voxel on the border has the same neighbours).

**On a network** (`variant_of_network`: any vessels with name, label, from_node, to_node: the geometry
stage's vessels, a vessel table's, network.json's), the same criteria with vessel contacts for voxel
contacts: Acom, 3rd-A2, X-Pcom are 1 iff a vessel has that label (any spelling anatomy.canonical_label
knows: Acom = AComm, R-Pcom = R-PComm); X-A1 iff a vessel labelled X-ACA (or labelled or named X-A1, the
geometry stage's name of the ACA before the AComm) shares a node with a vessel labelled X-ICA; X-P1 iff
a vessel labelled X-PCA (or X-P1) shares a node with a vessel labelled BA.

**Not assessed** (None) is an entry the input cannot decide, with the reason kept in `not_assessed`:
* on a network none of whose vessels has a circle-of-Willis label (a surface or centerlines: V1, V2, ...;
  a vessel table labelled otherwise), every entry;
* on a network, the anterior group without vessels labelled both R-ICA and L-ICA (the A1s and the AComm
  connect the two carotids: a model of one carotid's bifurcation, such as the thesis's tables, says
  nothing about them), the posterior group without a BA or without any ICA (the P1s leave the basilar,
  the PComms connect the carotids to the PCAs);
* on a network whose circle vessels are labelled `UNNAMED_CIRCLE_LABEL` ("CoW": a whole-brain SWC tree
  gives its circle no segment names, geometry/swc.py), every entry the criteria would make 0: a missing
  segment cannot be told from one that is there unnamed (an entry they make 1 was seen, and is kept);
* on a label map whose ids are not TopCoW's (a binary mask, other ids; io/labelmap.py reads it as a
  mask), every entry.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from ..errors import InputError
from ..params import Param, parse_block
from .labels import TOPCOW_LABELS, TOPCOW_SEGMENTS, canonical_label

#: variant.json's format (docs/formats.md)
VARIANT_FORMAT = "cow_pipeline.variant/1"
#: TopCoW's schema, in its order (generate_edgelist.py)
ANTERIOR = ("L-A1", "Acom", "3rd-A2", "R-A1")
POSTERIOR = ("L-Pcom", "L-P1", "R-P1", "R-Pcom")
#: what a variant was read from: a label map's voxels, or a network's vessels
SOURCES = ("labelmap", "network")
#: the label a whole-brain SWC tree gives the vessels of its circle (geometry/swc.py): no segment names
UNNAMED_CIRCLE_LABEL = "CoW"

# the first segment of the ACA and PCA per side: schema entry (the segment's name) -> (its label, the
# label it starts from), from anatomy.TOPCOW_SEGMENTS (R-A1: R-ACA from R-ICA; R-P1: R-PCA from BA)
_FIRST_SEGMENTS = {first: (label, start) for label, _comm, start, first, _second in TOPCOW_SEGMENTS}
_LABEL_ID = {name: lid for lid, name in TOPCOW_LABELS.items()}
# the plain words of each entry
_WORDS = {"L-A1": "left A1", "Acom": "AComm", "3rd-A2": "third A2", "R-A1": "right A1",
          "L-Pcom": "left PComm", "L-P1": "left P1", "R-P1": "right P1", "R-Pcom": "right PComm"}
_PARTS = ((ANTERIOR, "the anterior part of the circle"), (POSTERIOR, "the posterior part of the circle"))
_CAROTIDS = ("R-ICA", "L-ICA")
# the labels that name a part of the circle: TopCoW's and the geometry stage's segment names
_CIRCLE_LABELS = set(TOPCOW_LABELS.values()) | {name for seg in TOPCOW_SEGMENTS for name in seg[3:]}
# a name numbered by the geometry stage (R-ICA-2, CoW-14): the label it is numbered in
_NUMBERED = re.compile(r"-\d+$")


@dataclass(frozen=True)
class CircleVariant:
    """Which segments of the circle of Willis are there, in TopCoW's schema.

    `anterior` (L-A1, Acom, 3rd-A2, R-A1) and `posterior` (L-Pcom, L-P1, R-P1, R-Pcom): 1 present, 0
    absent, None not assessed, in the schema's order; `source`: "labelmap" or "network" (what the
    entries were decided on); `not_assessed`: entry -> why the input could not decide it (the None
    entries, and only those)."""

    anterior: dict
    posterior: dict
    source: str
    not_assessed: dict = field(default_factory=dict)

    def __post_init__(self):
        for name, keys in (("anterior", ANTERIOR), ("posterior", POSTERIOR)):
            got = dict(getattr(self, name))
            if set(got) != set(keys) or not all(_is_entry(got[k]) for k in keys):
                raise ValueError(f"{name}: expected {', '.join(keys)}, each 0, 1 or None; got {got!r}")
            # copied (the caller's dict stays the caller's), in the schema's order, plain ints for JSON
            object.__setattr__(self, name, {k: None if got[k] is None else int(got[k]) for k in keys})
        if self.source not in SOURCES:
            raise ValueError(f"source {self.source!r}; accepted: {', '.join(SOURCES)}")
        unmatched = {k for k, v in self.entries.items() if v is None} ^ set(self.not_assessed)
        if unmatched:
            raise ValueError(f"not_assessed must give a reason for each None entry and no other; {sorted(unmatched)}")
        object.__setattr__(self, "not_assessed", {k: str(self.not_assessed[k]) for k in self.entries
                                                  if k in self.not_assessed})

    @property
    def entries(self) -> dict:
        """Both groups in one mapping, the schema's order."""
        return {**self.anterior, **self.posterior}

    @property
    def anterior_variant(self) -> str | None:
        """Var_Ant_<L-A1>_<Acom>_<3rd-A2>_<R-A1> (TopCoW's string); None when an entry is not assessed."""
        return _variant_string("Ant", self.anterior)

    @property
    def posterior_variant(self) -> str | None:
        """Var_Pos_<L-Pcom>_<L-P1>_<R-P1>_<R-Pcom> (TopCoW's string); None when an entry is not assessed."""
        return _variant_string("Pos", self.posterior)

    @property
    def description(self) -> str:
        """The variant in plain words, clauses joined by "; " ("no left A1", "fetal right PCA (no right
        P1, the right PComm present)", ...; what was not assessed and why)."""
        return "; ".join(_lead(self.entries) + _findings(self.entries) + _unassessed_clauses(self))

    @property
    def line(self) -> str:
        """One line for a log: "variant Var_Ant_0_1_0_1 Var_Pos_1_1_1_1: no left A1"."""
        codes = " ".join(s for s in (self.anterior_variant, self.posterior_variant) if s)
        text = self.description
        if codes:
            return f"variant {codes}: {text}"
        return f"variant {text}" if text.startswith("not assessed") else f"variant not assessed: {text}"

    def to_dict(self) -> dict:
        """variant.json's content (docs/formats.md): the entries, their reasons, and the derived strings
        and words (written for readers; `from_dict` recomputes them)."""
        return {"format": VARIANT_FORMAT, "source": self.source, "anterior": dict(self.anterior),
                "posterior": dict(self.posterior), "anterior_variant": self.anterior_variant,
                "posterior_variant": self.posterior_variant, "description": self.description,
                "not_assessed": dict(self.not_assessed)}

    @classmethod
    def from_dict(cls, d, *, source: str | None = None) -> CircleVariant:
        """A variant from variant.json's content (`to_dict`); InputError naming `source` and the field
        (variant.<key>, variant.anterior.<entry>, variant.not_assessed.<entry>) for anything that is not one."""
        return _from_dict(d, source=source)


def _is_entry(value) -> bool:
    """0, 1 (an int, not a bool or a float) or None."""
    if value is None:
        return True
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value in (0, 1)


def _variant_string(region: str, group: dict) -> str | None:
    values = list(group.values())
    if any(v is None for v in values):
        return None
    return f"Var_{region}_" + "_".join(str(v) for v in values)


def _lead(e: dict) -> list[str]:
    """'complete circle' (or part of it) when no assessed segment of it is missing, else nothing."""
    ring = [k for k in ANTERIOR + POSTERIOR if k != "3rd-A2"]  # a third A2 is an extra, not part of the ring
    if any(e[k] == 0 for k in ring):
        return []
    whole = [all(e[k] is not None for k in part) for part, _ in _PARTS]
    if all(whole):
        return ["complete circle"]
    if whole[0]:
        return ["complete anterior part"]
    if whole[1]:
        return ["complete posterior part"]
    if any(e[k] == 1 for k in ring):
        return ["no segment missing among those assessed"]
    return []


def _findings(e: dict) -> list[str]:
    """The absent segments (and a third A2) in plain words, the schema's order; a PCA's P1 and PComm
    together (fetal PCA: no P1, the PComm present, the PCA fed by the carotid)."""
    out = [f"no {_WORDS[k]}" for k in ("L-A1", "Acom") if e[k] == 0]
    if e["3rd-A2"] == 1:
        out.append("a third A2")
    if e["R-A1"] == 0:
        out.append("no right A1")
    for side, word in (("L", "left"), ("R", "right")):
        p1, pcom = e[f"{side}-P1"], e[f"{side}-Pcom"]
        if p1 == 0 and pcom == 1:
            out.append(f"fetal {word} PCA (no {word} P1, the {word} PComm present)")
        elif p1 == 0 and pcom == 0:
            out.append(f"{word} PCA not joined to the circle (no {word} P1, no {word} PComm)")
        elif p1 == 0:
            out.append(f"no {word} P1")
        elif pcom == 0:
            out.append(f"no {word} PComm")
    return out


def _unassessed_clauses(v: CircleVariant) -> list[str]:
    """One clause per reason: what could not be assessed, and why."""
    by_reason: dict[str, list[str]] = {}
    for k, reason in v.not_assessed.items():
        by_reason.setdefault(reason, []).append(k)
    out = []
    for reason, keys in by_reason.items():
        if len(keys) == len(ANTERIOR) + len(POSTERIOR):
            out.append(f"not assessed: {reason}")
            continue
        names = []  # the schema's order, a whole part of the circle in one word
        for k in keys:
            part, words = next((p, w) for p, w in _PARTS if k in p)
            word = words if set(part) <= set(keys) else f"the {_WORDS[k]}"
            if word not in names:
                names.append(word)
        out.append(f"{_join(names)} not assessed ({reason})")
    return out


def _join(words: list[str]) -> str:
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " and " + words[-1]


def _grouped(source: str, entries: dict, not_assessed: dict) -> CircleVariant:
    return CircleVariant(anterior={k: entries[k] for k in ANTERIOR}, posterior={k: entries[k] for k in POSTERIOR},
                         source=source, not_assessed=not_assessed)


# ---------------------------------------------------------------------------- label maps
def variant_of_labelmap(labels: np.ndarray) -> CircleVariant:
    """TopCoW's criteria on a label map (z, y, x or any 3-D order; TopCoW label ids): label presence for
    Acom, 3rd-A2 and the Pcoms, a 26-neighbourhood contact ACA-ICA (A1) and PCA-BA (P1). A map whose ids
    are not TopCoW's (a binary mask) is not assessed."""
    arr = np.asarray(labels)
    if arr.ndim != 3 or not np.issubdtype(arr.dtype, np.integer) or (arr.size and arr.min() < 0):
        raise ValueError(f"expected a 3-D array of non-negative integer labels, got {arr.ndim}-D {arr.dtype}")
    present = {int(i) for i in np.flatnonzero(np.bincount(arr.ravel())) if i}
    foreign = sorted(present - set(TOPCOW_LABELS))
    if foreign or len(present) < 2:
        why = (f"the label map's ids {foreign} are not TopCoW's" if foreign
               else f"the label map holds one label only ({sorted(present)}), a mask")
        reason = f"{why}, so no label names a segment"
        return _grouped("labelmap", dict.fromkeys(ANTERIOR + POSTERIOR), dict.fromkeys(ANTERIOR + POSTERIOR, reason))
    padded = np.pad(arr, 1)  # as TopCoW: a voxel on the border gets its 26 neighbours (background beyond)
    entries = {}
    for k in ANTERIOR + POSTERIOR:
        if k in _FIRST_SEGMENTS:
            seg, start = (_LABEL_ID[n] for n in _FIRST_SEGMENTS[k])
            entries[k] = int(seg in present and _touches(padded, seg, start))
        else:
            entries[k] = int(_LABEL_ID[canonical_label(k)] in present)
    return _grouped("labelmap", entries, {})


def _touches(padded: np.ndarray, a: int, b: int) -> bool:
    """Whether a voxel of label a has a voxel of label b among its 26 neighbours. The dilation runs on
    the bounding box of label a grown by one voxel (the padding keeps it inside the array)."""
    where = np.nonzero(padded == a)
    if not where[0].size:
        return False
    box = tuple(slice(int(w.min()) - 1, int(w.max()) + 2) for w in where)
    grown = ndimage.binary_dilation(padded[box] == a, structure=np.ones((3, 3, 3), bool))
    return bool((padded[box][grown] == b).any())


# ---------------------------------------------------------------------------- networks
def variant_of_network(vessels) -> CircleVariant:
    """The criteria on a network's vessels (objects with name, label, from_node, to_node: network.Vessel,
    io.vessel_table.VesselSpec, the geometry stage's MeasuredVessel): a label's presence, a node shared
    with the segment's parent; None where the network cannot decide (module docstring)."""
    vessels = list(vessels)
    labels = [canonical_label(v.label) for v in vessels]
    names = [canonical_label(_NUMBERED.sub("", str(v.name or ""))) for v in vessels]
    ends = [{v.from_node, v.to_node} for v in vessels]
    have = set(labels)

    def nodes_of(wanted: set, by_name: bool = False) -> set:
        return {n for lab, nm, e in zip(labels, names, ends) if lab in wanted or (by_name and nm in wanted)
                for n in e}

    entries = {}
    for k in ANTERIOR + POSTERIOR:
        if k in _FIRST_SEGMENTS:
            seg, start = _FIRST_SEGMENTS[k]
            entries[k] = int(bool(nodes_of({seg, k}, by_name=True) & nodes_of({start})))
        else:
            entries[k] = int(canonical_label(k) in have)
    reasons = _network_gaps(have)
    if UNNAMED_CIRCLE_LABEL in have:
        unnamed = (f"the circle's vessels are labelled {UNNAMED_CIRCLE_LABEL}, as a whole-brain tree labels them, "
                   "without segment names, so a missing segment cannot be told from one that is there unnamed")
        reasons = {**{k: unnamed for k, v in entries.items() if v == 0}, **reasons}
    entries.update(dict.fromkeys(reasons))
    return _grouped("network", entries, {k: reasons[k] for k in entries if k in reasons})


def _network_gaps(have: set) -> dict[str, str]:
    """entry -> reason for the groups the network's labels cannot decide: every entry when no vessel has a
    circle-of-Willis label; the anterior part without both carotids; the posterior part without the
    basilar or without a carotid."""
    if not have & _CIRCLE_LABELS:
        return dict.fromkeys(ANTERIOR + POSTERIOR, "no vessel carries a circle-of-Willis label (TopCoW's names: "
                                                   "R-ICA, BA, AComm, R-PComm, ...), so no segment can be named")
    reasons = {}
    missing = [lab for lab in _CAROTIDS if lab not in have]
    if missing:
        reasons.update(dict.fromkeys(ANTERIOR, f"the network has no vessel labelled {' or '.join(missing)}, and "
                                               "the A1s and the AComm connect the two carotids"))
    missing_pos = ([] if "BA" in have else ["BA"]) + ([] if have & set(_CAROTIDS) else ["R-ICA or L-ICA"])
    if missing_pos:
        reasons.update(dict.fromkeys(POSTERIOR, f"the network has no vessel labelled {', nor '.join(missing_pos)}, "
                                                "and the P1s leave the basilar while the PComms connect the "
                                                "carotids to the PCAs"))
    return reasons


# ---------------------------------------------------------------------------- variant.json
_ENTRY_DOC = "1 present, 0 absent, null not assessed (TopCoW's graph-classification entry)"
#: the keys of variant.json (docs/formats.md); the strings and words are derived, recomputed on reading
VARIANT_SPEC = (
    Param(name="format", unit="-", kind=str, doc=f"'{VARIANT_FORMAT}'"),
    Param(name="source", unit="-", kind=str, choices=SOURCES,
          doc="what the entries were decided on: the label map's voxels or the network's vessels"),
    Param(name="anterior", unit="-", kind=dict, doc=f"{', '.join(ANTERIOR)}: {_ENTRY_DOC}"),
    Param(name="posterior", unit="-", kind=dict, doc=f"{', '.join(POSTERIOR)}: {_ENTRY_DOC}"),
    Param(name="not_assessed", unit="-", kind=dict, default=None,
          doc="entry -> why it could not be assessed, for every null entry"),
    Param(name="anterior_variant", unit="-", kind=str, default=None, doc="Var_Ant_... or null (derived)"),
    Param(name="posterior_variant", unit="-", kind=str, default=None, doc="Var_Pos_... or null (derived)"),
    Param(name="description", unit="-", kind=str, default=None, doc="the variant in plain words (derived)"),
)
_GROUP_SPECS = {group: tuple(Param(name=k, unit="-", kind=int, choices=(0, 1), default=None, doc=_ENTRY_DOC)
                             for k in keys) for group, keys in (("anterior", ANTERIOR), ("posterior", POSTERIOR))}


def _from_dict(d, *, source: str | None) -> CircleVariant:
    """CircleVariant.from_dict: every key checked against VARIANT_SPEC, every entry against the schema."""
    v = parse_block("variant", VARIANT_SPEC, d, source=source)
    if v["format"] != VARIANT_FORMAT:
        raise InputError(f"got {v['format']!r}; accepted: {VARIANT_FORMAT!r}", source=source, field="variant.format")
    groups = {}
    for group, spec in _GROUP_SPECS.items():
        block = f"variant.{group}"
        raw = v[group]
        missing = [p.name for p in spec if p.name not in raw]
        if missing:
            raise InputError(f"missing entry {missing[0]!r}; the schema's entries: {', '.join(p.name for p in spec)}",
                             source=source, field=f"{block}.{missing[0]}")
        groups[group] = parse_block(block, spec, raw, source=source)
    reasons = v["not_assessed"] or {}
    entries = {**groups["anterior"], **groups["posterior"]}
    for k, reason in reasons.items():
        if entries.get(k, 0) is not None or not isinstance(reason, str) or not reason:
            raise InputError(f"got {reason!r}; accepted: a reason (text) for an entry that is null",
                             source=source, field=f"variant.not_assessed.{k}")
    for k, value in entries.items():
        if value is None and k not in reasons:
            raise InputError(f"entry {k} is null (not assessed) without a reason", source=source,
                             field=f"variant.not_assessed.{k}")
    out = CircleVariant(anterior=groups["anterior"], posterior=groups["posterior"], source=v["source"],
                        not_assessed=reasons)
    for key in ("anterior_variant", "posterior_variant"):  # derived: a file that disagrees with its entries
        if v[key] is not None and v[key] != getattr(out, key):
            raise InputError(f"got {v[key]!r}, but the entries give {getattr(out, key)!r}", source=source,
                             field=f"variant.{key}")
    return out
