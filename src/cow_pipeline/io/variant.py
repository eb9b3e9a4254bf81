"""The circle of Willis's variant of a patient: `results/<patient>/geometry/variant.json`, written by the
geometry stage where it classifies the circle (from the label map, or from the network), read by the
cohort report.

Format `cow_pipeline.variant/1` (the TopCoW graph classification, CoWBenchmark/TopCoW_Eval_Metrics
`generate_edgelist`: each of the anterior and posterior parts' four vessels present, 1, or absent, 0, and
the variant strings made of them):

    {"format": "cow_pipeline.variant/1", "source": "labelmap" | "network",
     "anterior": {"L-A1": 0 | 1 | null, "Acom": ..., "3rd-A2": ..., "R-A1": ...},
     "posterior": {"L-Pcom": ..., "L-P1": ..., "R-P1": ..., "R-Pcom": ...},
     "anterior_variant": "Var_Ant_0_1_0_1" | null, "posterior_variant": "Var_Pos_1_1_1_1" | null,
     "description": "no left A1"}

null: not known (the label map does not show that part). Fields may be added.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from .jsonfile import read_json

VARIANT_FORMAT = "cow_pipeline.variant/1"
SOURCES = ("labelmap", "network")
#: the vessels of each part, in the order of the variant string's digits
PARTS = {"anterior": ("L-A1", "Acom", "3rd-A2", "R-A1"), "posterior": ("L-Pcom", "L-P1", "R-P1", "R-Pcom")}
_PATTERNS = {"anterior_variant": re.compile(r"Var_Ant(_[01]){4}"),
             "posterior_variant": re.compile(r"Var_Pos(_[01]){4}")}


@dataclass(frozen=True)
class Variant:
    source: str
    anterior: dict  # vessel -> 0, 1 or None
    posterior: dict
    anterior_variant: str | None
    posterior_variant: str | None
    description: str


def read_variant(path) -> Variant | None:
    """The variant of variant.json at `path`; None where there is no such file; InputError naming the file
    and the field when it is malformed."""
    path = Path(path)
    if not path.is_file():
        return None
    d = read_json(path)
    src = str(path)
    if not isinstance(d, dict):
        raise InputError("must be a JSON object", source=src)
    if d.get("format") != VARIANT_FORMAT:
        raise InputError(f"{d.get('format')!r}; accepted: {VARIANT_FORMAT!r}", source=src, field="format")
    if d.get("source") not in SOURCES:
        raise InputError(f"{d.get('source')!r}; accepted: {', '.join(SOURCES)}", source=src, field="source")
    parts = {part: _part(d.get(part), part, names, src) for part, names in PARTS.items()}
    strings = {}
    for key, pattern in _PATTERNS.items():
        value = d.get(key)
        if value is not None and not (isinstance(value, str) and pattern.fullmatch(value)):
            raise InputError(f"{value!r}; accepted: null or a string like {pattern.pattern}", source=src, field=key)
        strings[key] = value
    description = d.get("description")
    if description is not None and not isinstance(description, str):
        raise InputError(f"{description!r}; accepted: a text or null", source=src, field="description")
    return Variant(source=d["source"], anterior=parts["anterior"], posterior=parts["posterior"],
                   description=description or "", **strings)


def _part(value, part: str, names: tuple, src: str) -> dict:
    """One part's vessels, each 0, 1 or None."""
    if not isinstance(value, dict):
        raise InputError(f"must be an object with {', '.join(names)}", source=src, field=part)
    out = {}
    for name in names:
        if name not in value:
            raise InputError("missing; accepted: 0, 1 or null", source=src, field=f"{part}.{name}")
        v = value[name]
        if v not in (0, 1, None) or isinstance(v, bool) or isinstance(v, float):
            raise InputError(f"{v!r}; accepted: 0, 1 or null", source=src, field=f"{part}.{name}")
        out[name] = v
    return out
